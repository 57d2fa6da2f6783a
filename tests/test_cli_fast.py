"""A command line that answers at once: ``riga --help``, each command's ``--help`` and every
argument error import neither torch nor Open3D nor NumPy, and a bad number is one line.

Timing ``riga --help`` in a test would be flaky on a loaded machine; what makes it slow is
importing torch (about 1.5 s of the old 1.8 s), so the test asserts what was imported.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("torch", "open3d", "numpy", "scipy", "matplotlib", "plotly", "sklearn", "ray")
PROBE = """
import json, sys
from riga.cli import main
code = main(sys.argv[1:])
print(json.dumps({"code": code, "heavy": sorted(m for m in %r if m in sys.modules)}))
""" % (HEAVY,)


def _probe(*argv: str) -> tuple[int, list[str], str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    p = subprocess.run([sys.executable, "-c", PROBE, *argv], capture_output=True, text=True, env=env, timeout=120)
    out = json.loads(p.stdout.strip().splitlines()[-1])
    return out["code"], out["heavy"], p.stderr


HELP = [[], ["register"], ["demo"], ["evaluate"], ["benchmark"], ["batch"], ["map"], ["visualize"], ["train"]]


@pytest.mark.parametrize("command", HELP, ids=lambda c: " ".join(c) or "riga")
def test_help_imports_nothing_heavy(command):
    code, heavy, err = _probe(*command, "--help")
    assert code == 0, err
    assert heavy == [], f"riga {' '.join(command)} --help imported {heavy}"


# (argv, the one line it must print): every number an option takes is finite and bounded
BAD = [
    (["register", "a", "b", "--restarts", "1000000000"], "--restarts must be an integer in [1, 64], got 1000000000"),
    (["register", "a", "b", "--restarts", "0"], "--restarts must be an integer in [1, 64], got 0"),
    (["register", "a", "b", "--voxel-size", "nan"], "--voxel-size must be a finite number in [0, 10000], got nan"),
    (["register", "a", "b", "--voxel-size", "-1"], "--voxel-size must be in [0, 10000], got -1"),
    (["register", "a", "b", "--seed", "-1"], "--seed must be in [0, 2**32) = [0, 4294967295], got -1"),
    (["register", "a", "b", "--seed", "1.5"], "--seed must be an integer in [0, 2**32), got '1.5'"),
    (["register", "a", "b", "--source-sensor", "0", "inf", "0"], "--source-sensor must be a finite number"),
    (["register", "a", "b", "--estimator", "foo"], "--estimator: invalid choice: 'foo'"),
    (["demo", "--seed", "-5"], "--seed must be in [0, 2**32) = [0, 4294967295], got -5"),
    (["batch", "p", "--out", "o", "--workers", "0"], "--workers must be an integer in [1, 256], got 0"),
    (["batch", "p", "--out", "o", "--threads", "100000"], "--threads must be an integer in [1, 256], got 100000"),
    (["batch", "p", "--out", "o", "--limit", "0"], "--limit must be an integer in [1, 1000000000], got 0"),
    (["map", "a", "b", "--out", "o", "--map-voxel", "0"], "--map-voxel must be in (0, 1000], got 0"),
    (["map", "a", "b", "--out", "o", "--map-voxel", "-1"], "--map-voxel must be in (0, 1000], got -1"),
    (["map", "a", "b", "--out", "o", "--map-voxel", "nan"], "--map-voxel must be a finite number in (0, 1000], got nan"),
    (["map", "a", "b", "--out", "o", "--map-voxel", "inf"], "--map-voxel must be a finite number in (0, 1000], got inf"),
    (["map", "a", "b", "--out", "o", "--map-voxel", "1e9"], "--map-voxel must be in (0, 1000], got 1e+09"),
    (["evaluate", "--gt", "g", "--est", "e", "--rmse-threshold", "1e308"],
     "--rmse-threshold must be in (0, 100], got 1e+308"),
    (["benchmark", "--ir-threshold", "-1"], "--ir-threshold must be in (0, 100], got -1"),
    (["benchmark", "--fmr-threshold", "nan"], "--fmr-threshold must be a finite number in (0, 1), got nan"),
    (["benchmark", "--fmr-threshold", "1"], "--fmr-threshold must be in (0, 1), got 1"),
    (["benchmark", "--motions", "-1"], "--motions must be an integer in [0, 1000], got -1"),
    (["benchmark", "--samples", "0"], "expected a number of samples in [1, 1000000] or 'none', got '0'"),
    (["visualize", "a", "b", "--register", "--out", "o", "--tsne-points", "-5"],
     "--tsne-points must be an integer in [1, 100000], got -5"),
    (["visualize", "a", "b", "--register", "--out", "o", "--view-points", "0"],
     "--view-points must be an integer in [1, 10000000], got 0"),
    (["visualize", "a", "b", "--register", "--out", "o", "--size", "1x1"],
     "image size 1x1 out of range (16..20000 pixels per side)"),
]


@pytest.mark.parametrize("argv,line", BAD, ids=[" ".join(a[:1] + a[-2:]) for a, _ in BAD])
def test_bad_numbers_are_one_line_before_any_import(argv, line):
    code, heavy, err = _probe(*argv)
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("riga: error: "), err
    assert line in lines[0], lines[0]
    assert heavy == [], f"riga {' '.join(argv)} imported {heavy} before refusing it"


def test_the_parsers_name_lists_are_the_modules_own():
    """The torch-free parsers repeat a few names; these must stay the modules' own."""
    from riga.argtypes import ESTIMATOR_NAMES, preset_names
    from riga.batch import options as batch_options
    from riga.batch.executors import METHODS as BATCH_METHODS
    from riga.evaluation import options as ev
    from riga.evaluation.evaluate import PROTOCOLS
    from riga.evaluation.methods import METHODS
    from riga.evaluation.shape_sets import SHAPE_SETS
    from riga.evaluation.suites import DEFAULT_SAMPLES, LIDAR_GAPS, LIDAR_METHODS, SUITES
    from riga.config import available_presets
    from riga.registration.estimators import ESTIMATORS
    from riga.viz import options as vo
    from riga.viz.html import VIEW_POINTS
    from riga.viz.render import DEFAULT_SIZE
    from riga.viz.tsne import TSNE_POINTS

    assert ESTIMATOR_NAMES == tuple(sorted(ESTIMATORS))
    assert preset_names() == available_presets()
    assert ev.PROTOCOL_NAMES == tuple(sorted(PROTOCOLS))
    assert ev.METHOD_NAMES == METHODS and ev.SUITE_NAMES == SUITES and ev.DEFAULT_SAMPLES == DEFAULT_SAMPLES
    assert ev.LIDAR_METHOD_NAMES == LIDAR_METHODS and ev.LIDAR_GAPS == LIDAR_GAPS
    assert ev.SHAPE_SET_NAMES == SHAPE_SETS
    assert batch_options.METHODS == BATCH_METHODS
    assert (vo.DEFAULT_SIZE, vo.TSNE_POINTS, vo.VIEW_POINTS) == (DEFAULT_SIZE, TSNE_POINTS, VIEW_POINTS)


def test_every_number_option_states_its_bounds_in_help():
    """Each option that takes a number says its range in --help (or is hidden)."""
    import argparse

    from riga.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    missing, seen = [], 0
    for name, sp in sub.choices.items():
        if name == "train":  # riga.training.trainer: not a torch-free parser yet (see above)
            continue
        for a in sp._actions:
            typ = getattr(a.type, "__name__", "")
            if typ in ("integer", "number", "seed", "coordinate") and a.help != argparse.SUPPRESS:
                seen += 1
                if not a.help or not any(b in a.help for b in ("[", "(")):
                    missing.append(f"riga {name} {a.option_strings}")
    assert seen >= 30 and not missing, (seen, missing)  # every bounded option of the seven commands
