"""Hostile input (issue 15): every case gives exit 2 and one line naming the problem.

Each row of ``CASES`` is one defect a probe found (a segfault, garbage accepted with exit 0,
a traceback, a setting that should be refused, corrupt weights, lost output, a misleading
message); each failed before its fix. ``docs/reliability.md`` is this table as run:
``python benchmarks/reliability_table.py`` regenerates it, and ``test_reliability_doc_is_current``
fails when a case's exit code or message no longer matches the page.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

import hostile_files as hf
from riga.cli import main

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "reliability.md"
TINY = ROOT / "tests" / "fixtures" / "train-tiny.yaml"
WEIGHTS = ROOT / "src" / "riga" / "weights"
RESULTS: dict[str, dict] = {}  # case id -> what ran (for the doc check and the generator)


@dataclass(frozen=True)
class Case:
    id: str
    group: str
    what: str  # the input, as the doc's table says it
    argv: Callable[[Path], list[str]]  # given a scratch folder
    message: str  # regex the single stderr line must match
    code: int = 2
    shell: str | None = None  # run in a subprocess with this shell suffix (">&-", ">/dev/full")


def _cloud(d: Path, name: str = "c.npy", points: np.ndarray = hf.CLOUD) -> str:
    p = d / name
    if not p.exists():
        np.save(p, points)
    return str(p)


def _reg(*extra):
    return lambda d: ["register", _cloud(d), _cloud(d), *extra]


def _reg_file(make, *extra):
    return lambda d: ["register", str(make(d)), _cloud(d), *extra]


def _yaml(text: str, *extra):
    def argv(d: Path):
        p = d / "train.yaml"
        p.write_text(text)
        return ["train", "--config", str(p), "--out", str(d / "run"), *extra]
    return argv


def _labels_yaml(labels: str):
    """A training YAML of data kind real-views whose labels file holds ``labels``."""
    def argv(d: Path):
        (d / "labels.json").write_text(labels)
        return _yaml(f"base: object\ndata:\n  kind: real-views\n  options: {{labels: {d / 'labels.json'}}}\n")(d)
    return argv


def _train(*extra):
    return lambda d: ["train", "--config", str(TINY), "--out", str(d / "run"), *extra]


def _truncated_state(d: Path) -> list[str]:
    import torch

    ck = d / "run" / "checkpoints" / "step-000002"
    ck.mkdir(parents=True, exist_ok=True)
    torch.save({"format": "riga-train-state-1", "optimizer": {"w": torch.zeros(1000)}, "step": 2}, ck / "state.pt")
    raw = (ck / "state.pt").read_bytes()
    (ck / "state.pt").write_bytes(raw[: len(raw) // 2])
    (ck / "model.safetensors").write_bytes((WEIGHTS / "riga-object.safetensors").read_bytes())
    return ["train", "--config", str(TINY), "--out", str(d / "run"), "--resume"]


def _benchmark(d: Path, est_value: str | None = None) -> tuple[str, str]:
    """A one-scene benchmark folder (gt.log, gt.info) and an est.log (a matrix entry replaced)."""
    gt, est = d / "gt" / "scene", d / "est" / "scene"
    gt.mkdir(parents=True, exist_ok=True)
    est.mkdir(parents=True, exist_ok=True)
    eye4 = "\n".join(" ".join("1" if i == j else "0" for j in range(4)) for i in range(4))
    eye6 = "\n".join(" ".join("1" if i == j else "0" for j in range(6)) for i in range(6))
    (gt / "gt.log").write_text(f"0 2 3\n{eye4}\n0 1 3\n{eye4}\n")
    (gt / "gt.info").write_text(f"0 2 3\n{eye6}\n0 1 3\n{eye6}\n")
    m = eye4.replace("1", est_value, 1) if est_value else eye4
    (est / "est.log").write_text(f"0 2 3\n{m}\n")
    return str(d / "gt"), str(d / "est")


def _evaluate(est_value=None, *extra):
    def argv(d: Path):
        g, e = _benchmark(d, est_value)
        return ["evaluate", "--gt", g, "--est", e, *extra]
    return argv


def _flipped_weights(d: Path) -> list[str]:
    p = d / "copy.safetensors"
    raw = bytearray((WEIGHTS / "riga-indoor.safetensors").read_bytes())
    raw[-100] ^= 0xFF  # a byte inside the last tensor
    p.write_bytes(bytes(raw))
    return ["register", _cloud(d), _cloud(d), "--weights", str(p)]


def _pth(obj_factory, name):
    def make(d: Path) -> Path:
        import torch

        p = d / name
        torch.save(obj_factory(), p)
        return p
    return make


class Custom:  # a class that a .pth must never make riga import
    pass


def _symlink_loop(d: Path) -> Path:
    p = d / "loop.ply"
    if not p.is_symlink():
        p.symlink_to(p.name)
    return p


def _nan_rows(d: Path) -> Path:
    p = d / "nan.xyz"
    p.write_text("0 0 0\n1 0 0\nnan 0 0\n0 nan 0\n0 0 inf\n")
    return p


CASES = [
    # 1. a segfault
    Case("pcd-bc-points-x3", "segfault", "binary_compressed PCD whose POINTS is 3x its data",
         _reg_file(hf.pcd_bc_points_x3), r"could not read source .*the file is truncated", shell=""),
    # 2. garbage coordinates accepted with exit 0
    Case("ply-ascii-text-row", "garbage", "ascii PLY with one text row among 5,000 points",
         _reg_file(hf.ply_ascii_text_row), r"could not read source .*corrupt PLY data .*malformed input"),
    Case("ply-long-header-truncated", "garbage", "PLY with a header over 64 KiB and truncated data",
         _reg_file(hf.ply_long_header_truncated), r"could not read source .*the file is truncated"),
    Case("pcd-bc-points-tenth", "garbage", "binary_compressed PCD whose POINTS is a tenth of its data",
         _reg_file(hf.pcd_bc_points_tenth), r"could not read source .*holds more data than its header declares"),
    Case("pcd-ascii-text-row", "garbage", "ascii PCD with a text row",
         _reg_file(hf.pcd_ascii_text_row), r"could not read source .*ascii PCD row is not 3 numbers"),
    Case("ply-fewer-declared", "garbage", "PLY whose header declares 4,000 of its 5,000 vertices",
         _reg_file(hf.ply_fewer_declared), r"could not read source .*data follow the elements its header declares"),
    # 3. tracebacks
    Case("seed-negative", "traceback", "`--seed -1`", _reg("--seed", "-1"), r"--seed must be in \[0, 2\*\*32\)"),
    Case("seed-2**32", "traceback", "`--seed 4294967296`", _reg("--seed", str(2**32)), r"--seed must be in \[0, 2\*\*32\)"),
    Case("coordinates-1e300", "traceback", "finite coordinates near 1e300",
         lambda d: ["register", _cloud(d, "big.npy", hf.CLOUD * 1e300), _cloud(d), "--weights", "none"],
         r"source: coordinates reach 1e\+300; riga supports"),
    Case("out-transform-unwritable", "traceback", "`--out-transform` into a folder riga cannot write",
         _reg("--out-transform", "/proc/riga-T.txt"), r"--out-transform: cannot write into /proc"),
    Case("out-transform-directory", "traceback", "`--out-transform` onto a directory",
         lambda d: _reg("--out-transform", str(d))(d), r"--out-transform: .* is a directory, not a file"),
    Case("save-descriptors-directory", "traceback", "`--save-descriptors` onto a directory",
         lambda d: _reg("--save-descriptors", str(d))(d), r"--save-descriptors: .* is a directory, not a file"),
    Case("json-full-device", "traceback", "`--json` into a full device (`>/dev/full`)",
         lambda d: ["register", _cloud(d, "s.npy", hf.CLOUD[:3000] * 0.5), _cloud(d, "s.npy"), "--preset", "object",
                    "--weights", "none", "--json", "--quiet"],
         r"could not write the output: No space left on device", shell=">/dev/full"),
    Case("visualize-out-is-file", "traceback", "`riga visualize --out` onto an existing file",
         lambda d: ["visualize", _cloud(d), _cloud(d), "--register", "--out", _cloud(d)],
         r"--out: .* exists and is not a folder"),
    Case("evaluate-nan", "traceback", "`riga evaluate` with NaN in est.log", _evaluate("nan"),
         r"est.log, record at line 1 \(pair 0 2\): the matrix holds NaN or inf"),
    Case("evaluate-inf", "traceback", "`riga evaluate` with inf in est.log", _evaluate("inf"),
         r"est.log, record at line 1 \(pair 0 2\): the matrix holds NaN or inf"),
    Case("train-lr-nan", "traceback", "`riga train` with `learning_rate: .nan`",
         _yaml("base: object\ntraining:\n  learning_rate: .nan\n"), r"training.learning_rate must be a finite number"),
    Case("train-out-unwritable", "traceback", "`riga train` with an unwritable out_dir",
         lambda d: ["train", "--config", str(TINY), "--out", "/proc/riga-run"], r"cannot write into /proc"),
    Case("train-cuda-absent", "traceback", "`riga train --device cuda` without a GPU", _train("--device", "cuda"),
         r"no CUDA GPU is available on this machine"),
    Case("train-device-unknown", "traceback", "`riga train --device tpu0`", _train("--device", "tpu0"),
         r"unknown device 'tpu0'"),
    Case("train-resume-truncated", "traceback", "`riga train --resume` from a truncated state.pt", _truncated_state,
         r"cannot resume from .*state.pt: the file is corrupt or truncated"),
    # 4. settings that should be refused
    Case("train-empty-yaml", "refused", "`riga train` with an empty YAML", _yaml(""),
         r"training config .* is empty: give 'base: <preset>'"),
    Case("train-epochs-negative", "refused", "`epochs: -3`", _yaml("base: object\ntraining:\n  epochs: -3\n"),
         r"training.epochs must be >= 1, got -3"),
    Case("train-batch-size-0", "refused", "`batch_size: 0`", _yaml("base: object\ntraining:\n  batch_size: 0\n"),
         r"training.batch_size must be >= 1, got 0"),
    Case("train-max-steps-negative", "refused", "`--max-steps -1`", _train("--max-steps", "-1"),
         r"max_steps .* must be >= 1, got -1"),
    Case("train-pairs-0", "refused", "`train_pairs: 0`", _yaml("base: object\ndata:\n  train_pairs: 0\n"),
         r"data.train_pairs must be >= 1, got 0"),
    Case("train-base-loop", "refused", "a training YAML whose base is itself",
         _yaml("base: train.yaml\n"), r"training configs build on each other in a loop: .*train.yaml"),
    Case("train-base-missing", "refused", "`base: nowhere.yaml`",
         _yaml("base: nowhere.yaml\n"), r"training config .*train.yaml has base .*nowhere.yaml, which does not exist"),
    Case("train-labels-not-rigid", "refused", "a real-views labels file whose transform is scaled by 2",
         _labels_yaml('{"pairs": [{"source": "a.pcd", "target": "b.pcd", "transform": '
                      '[[2, 0, 0, 0], [0, 2, 0, 0], [0, 0, 2, 0], [0, 0, 0, 1]]}]}'),
         r"real-views: pair 0 of .*labels.json \(a.pcd -> b.pcd\): transform is not a 4x4 rigid motion"),
    Case("train-labels-truncated", "refused", "a truncated real-views labels file",
         _labels_yaml('{"pairs": [{"source": "a.pcd", '), r"real-views: cannot read the labels file .*labels.json"),
    Case("register-restarts-0", "refused", "`riga register --restarts 0`", _reg("--restarts", "0"),
         r"--restarts must be an integer in \[1, 64\], got 0"),
    Case("evaluate-rmse-negative", "refused", "`riga evaluate --rmse-threshold -1`",
         _evaluate(None, "--rmse-threshold", "-1"), r"--rmse-threshold must be in \(0, 100\], got -1"),
    Case("evaluate-rmse-nan", "refused", "`riga evaluate --rmse-threshold nan`",
         _evaluate(None, "--rmse-threshold", "nan"), r"--rmse-threshold must be a finite number in \(0, 100\], got nan"),
    # 5. weights
    Case("weights-flipped-bytes", "weights", "a copy of the shipped weights with one tensor byte flipped",
         _flipped_weights, r"is corrupt: its tensors differ from the checksum saved with them"),
    Case("weights-object-as-indoor", "weights", "object weights under `--preset indoor`",
         _reg("--weights", str(WEIGHTS / "riga-object.safetensors")),
         r"\(preset 'object'\) do not fit configuration 'indoor': normal_orientation"),
    # 6. output silently lost
    Case("stdout-closed", "lost output", "`riga register` with stdout closed (`>&-`)", _reg(),
         r"standard output is closed: the transform would be lost", shell=">&-"),
    # 7. messages that mislead
    Case("pth-sparse", "messages", "a sparse tensor in a .pth",
         _reg_file(_pth(lambda: __import__("torch").eye(3).to_sparse(), "sparse.pth")),
         r"holds a sparse tensor .*expected a dense \(N, 3\)"),
    Case("pth-dict", "messages", "a dict in a .pth", _reg_file(_pth(lambda: {"points": 1}, "dict.pth")),
         r"holds an object of type dict, expected an \(N, 3\) array"),
    Case("pth-custom-class", "messages", "a custom class in a .pth (never `weights_only=False`)",
         _reg_file(_pth(Custom, "custom.pth")), r"refers to .*Custom, which riga does not load"),
    Case("sparse-metric-cloud", "messages", "a 64-point cloud in metres",
         lambda d: ["register", _cloud(d, "c64.npy", hf.CLOUD[:64]), _cloud(d, "c64.npy"), "--weights", "none"],
         r"source: too sparse for this preset: 64 points"),
    Case("symlink-loop", "messages", "a symlink loop", _reg_file(_symlink_loop),
         r"source \(.*loop.ply\): symbolic link loop"),
    Case("tsne-points-negative", "messages", "`riga visualize --tsne-points -5`",
         lambda d: ["visualize", _cloud(d), _cloud(d), "--register", "--out", str(d / "v"), "--tsne-points", "-5"],
         r"--tsne-points must be an integer in \[1, 100000\], got -5"),
    Case("two-points-after-nan", "messages", "2 points left after NaN removal", _reg_file(_nan_rows),
         r"source has only 2 points; at least 16 are needed"),
]


def _clean(text: str, d: Path) -> str:
    return text.replace(str(d), "<tmp>").replace(str(ROOT), "<riga>")


def _run(case: Case, d: Path, capsys) -> tuple[int, list[str]]:
    argv = case.argv(d)
    if case.shell is not None:
        import shlex

        cmd = " ".join(shlex.quote(a) for a in [sys.executable, "-m", "riga.cli", *argv]) + " " + case.shell
        env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "RIGA_THREADS": "1"}
        proc = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, timeout=300, env=env)
        return proc.returncode, proc.stderr.splitlines()
    saved = warnings.showwarning, list(warnings.filters)
    try:
        code = main(argv)
    finally:
        warnings.showwarning, warnings.filters[:] = saved[0], saved[1]
    return code, capsys.readouterr().err.splitlines()


# the cases that run a whole registration (4-11 s each on a loaded 2-core machine): pytest -m "not slow" skips them
SLOW_CASES = {"pcd-bc-points-x3", "json-full-device", "stdout-closed"}


@pytest.mark.parametrize("case", [pytest.param(c, marks=pytest.mark.slow) if c.id in SLOW_CASES else c for c in CASES],
                         ids=[c.id for c in CASES])
def test_hostile_case(case, tmp_path, capsys):
    t = time.perf_counter()
    code, err = _run(case, tmp_path, capsys)
    lines = [ln for ln in err if not ln.startswith("riga: warning:")]
    assert code == case.code, err
    assert len(lines) == 1 and "Traceback" not in "\n".join(err), err
    assert lines[0].startswith("riga: error: ") and re.search(case.message, lines[0]), lines[0]
    RESULTS[case.id] = {"id": case.id, "group": case.group, "input": case.what, "code": code,
                        "message": _clean(lines[0], tmp_path), "seconds": round(time.perf_counter() - t, 2)}
    out = os.environ.get("RIGA_RELIABILITY_JSON")
    if out:
        with open(out, "a", encoding="utf-8") as fh:
            fh.write(json.dumps(RESULTS[case.id]) + "\n")


@pytest.mark.parametrize("delay", [0.4, 0.7, 1.0])
def test_ctrl_c_in_the_first_second(tmp_path, delay):
    """SIGINT while the imports still run: exit 130 and one line, never a traceback."""
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "RIGA_THREADS": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "riga.cli", "register", _cloud(tmp_path), _cloud(tmp_path)],
                            stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # as from a terminal
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and err.strip().splitlines()[-1] == "riga: interrupted", err
    RESULTS[f"ctrl-c-{delay}"] = {"id": f"ctrl-c-{delay}s", "group": "traceback",
                                  "input": f"Ctrl-C {delay} s after start (imports running)", "code": 130,
                                  "message": "riga: interrupted"}
    out = os.environ.get("RIGA_RELIABILITY_JSON")
    if out:
        with open(out, "a", encoding="utf-8") as fh:
            fh.write(json.dumps(RESULTS[f"ctrl-c-{delay}"]) + "\n")


API_CASES = [
    ("seed='x'", dict(seed="x"), r"seed must be an integer in \[0, 2\*\*32\), got 'x'"),
    ("seed=-1", dict(seed=-1), r"seed must be in \[0, 2\*\*32\)"),
    ("seed=1.5", dict(seed=1.5), r"seed must be an integer"),
    ("voxel_size='abc'", dict(voxel_size="abc"), r"voxel_size must be a number, got 'abc'"),
    ("source_sensor='abc'", dict(source_sensor="abc"), r"source_sensor must be 3 numbers"),
    ("weights=5", dict(weights=5), r"weights must be 'default', None or a .safetensors path, got 5"),
    ("icp='no'", dict(icp="no"), r"icp must be True, False or None, got 'no'"),
    ("estimator='foo'", dict(estimator="foo"), r"unknown estimator 'foo'"),
]


@pytest.mark.parametrize("what,kwargs,message", API_CASES, ids=[c[0] for c in API_CASES])
def test_python_api_validates_at_the_door(what, kwargs, message):
    import riga

    with pytest.raises(riga.RigaError, match=message) as info:
        riga.register(hf.CLOUD[:500], hf.CLOUD[:500], preset="object", **{"weights": None, **kwargs})
    RESULTS[f"api-{what}"] = {"id": f"api-{what}", "group": "python api", "input": f"`riga.register(..., {what})`",
                              "code": "RigaError", "message": _clean(str(info.value), ROOT)}
    out = os.environ.get("RIGA_RELIABILITY_JSON")
    if out:
        with open(out, "a", encoding="utf-8") as fh:
            fh.write(json.dumps(RESULTS[f"api-{what}"]) + "\n")


def test_reliability_doc_is_current():
    """Every case run in this session appears in docs/reliability.md with its code and message."""
    text = DOC.read_text(encoding="utf-8")
    stale = [r["id"] for r in RESULTS.values()
             if f"| {r['code']} | {r['message'].replace('|', '/')} |" not in text]
    assert not stale, f"docs/reliability.md is stale for {stale}: run python benchmarks/reliability_table.py"
