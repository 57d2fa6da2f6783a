"""``riga benchmark``: its flags, turned into :class:`~riga.evaluation.suites.BenchmarkOptions`
for :func:`~riga.evaluation.suites.run_suite`.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import fields

from riga.evaluation.methods import METHODS
from riga.evaluation.suites import BenchmarkOptions, DEFAULT_SAMPLES, SUITES, run_suite
from riga.evaluation.tables import jsonable


# --------------------------------------------------------------------------- CLI glue


def _samples_arg(text: str) -> int | None:
    """One ``--samples`` value: a positive count, or ``none`` (no sweep)."""
    if text.strip().lower() == "none":
        return None
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of samples or 'none', got {text!r}") from None


def add_benchmark_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The ``riga benchmark`` options."""
    p = parser
    p.add_argument("--suite", choices=SUITES, default="real-scans", help="which table(s) (default: real-scans)")
    p.add_argument("--preset", default=None,
                   help="RIGA preset or YAML (default: indoor; object for --suite objects and shapes; outdoor for kitti)")
    p.add_argument("--weights", default="default",
                   help="a .safetensors file; 'default' = shipped for the preset; 'none' = untrained")
    p.add_argument("--methods", nargs="+", default=list(METHODS), choices=METHODS, metavar="METHOD",
                   help=f"methods to run (default: all of {', '.join(METHODS)})")
    p.add_argument("--limit", type=int, default=None, metavar="N",
                   help="at most N pairs (real scans: N ground-truth pairs, alternating 3DMatch/3DLoMatch; "
                        "objects: N meshes/shapes per setting)")
    p.add_argument("--out", default="runs/benchmark", metavar="DIR", help="output folder (default runs/benchmark)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--quiet", action="store_true", help="no progress bar, no warnings")
    p.add_argument("--json", action="store_true", help="also print the JSON to stdout")
    p.add_argument("--data-root", default=None, metavar="DIR",
                   help="real-data folder (default $RIGA_DATA or ../shared/data)")
    p.add_argument("--motions", type=int, default=1, metavar="K", help="random motions per real pair (default 1)")
    p.add_argument("--include-raw", action="store_true", help="also the raw-dense pairs of pairs.json")
    p.add_argument("--samples", nargs="*", type=_samples_arg, default=list(DEFAULT_SAMPLES), metavar="N",
                   help="#samples sweep for RIGA (default 5000 2500 1000 500 250; '--samples none' or "
                        "'--samples' alone skips it)")
    p.add_argument("--ir-threshold", type=float, default=0.1, metavar="M", help="IR threshold, metres (0.1)")
    p.add_argument("--fmr-threshold", type=float, default=0.05, help="FMR inlier-ratio threshold (0.05)")
    p.add_argument("--baseline-voxel", type=float, default=None, metavar="M",
                   help="voxel of FPFH/ICP (default: the preset's, 0.05 for objects, 0.3 for KITTI)")
    p.add_argument("--pairs-per-mesh", type=int, default=1, metavar="N", help="objects, shapes: pairs per mesh (1)")
    p.add_argument("--meshes", nargs="+", default=None, metavar="FILE", help="objects: mesh files to use")
    p.add_argument("--modelnet-root", default=None, metavar="DIR", help="objects: ModelNet40 HDF5 folder")
    p.add_argument("--ir-threshold-objects", type=float, default=0.02, help=argparse.SUPPRESS)
    p.add_argument("--rmse-threshold-objects", type=float, default=0.02, help=argparse.SUPPRESS)
    p.add_argument("--no-warmup", action="store_true", help="runtime: no untimed warm-up run")
    p.add_argument("--checkpoints", nargs="+", default=None, metavar="FILE", help="ablations: weights files")
    p.add_argument("--root", default=None, metavar="DIR", help="threedmatch/kitti: data-set folder")
    p.add_argument("--benchmark", choices=("3DMatch", "3DLoMatch"), default="3DMatch")
    p.add_argument("--rotated", action="store_true", help="threedmatch: the rotated benchmark")
    p.add_argument("--metadata", default=None, metavar="PKL", help="threedmatch: metadata pickle")
    p.add_argument("--gt", default=None, metavar="DIR", help="threedmatch: benchmark folder with gt.log/gt.info")
    p.add_argument("--sequences", nargs="+", type=int, default=None, help="kitti: sequences (default 8 9 10)")
    p.add_argument("--ir-threshold-kitti", type=float, default=0.6, help=argparse.SUPPRESS)
    p.add_argument("--shape-sets", nargs="+", default=["held-out"], metavar="SET",
                   help="shapes: held-out (meshes no training run read; scripts/fetch-held-out-meshes.sh) "
                        "and/or shared (the training meshes under $RIGA_DATA/objects)")
    p.add_argument("--seeds", nargs="+", type=int, default=None, metavar="S", help="shapes: seeds (default 0 1 2)")
    p.add_argument("--shapes-root", default=None, metavar="DIR",
                   help="shapes: folder of the held-out meshes (default $RIGA_HELD_OUT_MESHES or data/held-out-meshes/cgal)")
    return p


def run_benchmark(args: argparse.Namespace) -> int:
    """``riga benchmark``: the flags as :class:`BenchmarkOptions`, one :func:`run_suite`, its Markdown printed."""
    from riga.model.weights import parse_weights

    names = {f.name for f in fields(BenchmarkOptions)}
    opts = BenchmarkOptions(**{k: v for k, v in vars(args).items() if k in names})
    opts.weights = parse_weights(opts.weights)
    opts.samples = [n for n in opts.samples if n is not None]  # '--samples none': no sweep
    text, payload = run_suite(opts)
    sys.stdout.write(text)
    if opts.json:
        sys.stdout.write(json.dumps(jsonable(payload), indent=2, allow_nan=False) + "\n")
    sys.stdout.flush()
    return 0
