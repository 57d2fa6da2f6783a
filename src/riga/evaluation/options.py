"""The flags of ``riga evaluate`` and ``riga benchmark`` (standard library only: the parser
never imports torch; tests/test_cli_fast.py holds the name lists equal to the modules')."""

from __future__ import annotations

import argparse

from riga.argtypes import bounds, count, real, seed

PROTOCOL_NAMES = ("geotransformer", "official", "predator")  # riga.evaluation.evaluate.PROTOCOLS
METHOD_NAMES = ("riga-ransac", "riga-lgr", "riga-svd", "riga-sc2", "fpfh-ransac", "fpfh-ransac-icp", "fpfh-sc2",
                "icp")  # riga.evaluation.methods.METHODS
SUITE_NAMES = ("real-scans", "objects", "shapes", "runtime", "ablations", "threedmatch", "kitti",
               "lidar")  # evaluation.suites.SUITES
LIDAR_METHOD_NAMES = ("riga", "fpfh-ransac", "fpfh-sc2", "kiss-matcher")  # evaluation.suites.LIDAR_METHODS
LIDAR_GAPS = (2, 4, 8, 12, 24, 32, 40, 48)  # evaluation.suites.LIDAR_GAPS: scans apart
MAX_SHIFT = 1000.0  # metres: a scan's random motion beyond a city block says nothing more
SHAPE_SET_NAMES = ("held-out", "shared")  # riga.evaluation.shape_sets.SHAPE_SETS
DEFAULT_SAMPLES = (5000, 2500, 1000, 500, 250)  # riga.evaluation.suites.DEFAULT_SAMPLES
MAX_THRESHOLD = 100.0  # metres: a residual threshold beyond a building's size scores nothing
MAX_SAMPLES = 10**6


def add_evaluate_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """``--gt BENCHMARK_DIR --est EST_DIR [--json] [--protocol NAME] [--exclusive]
    [--drop-first | --keep-first] [--rmse-threshold M]``."""
    parser.add_argument("--gt", required=True, metavar="BENCHMARK_DIR",
                        help="benchmark folder with <scene>/gt.log and gt.info (e.g. benchmarks/3DMatch)")
    parser.add_argument("--est", required=True, metavar="EST_DIR", help="folder with <scene>/est.log")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.add_argument("--protocol", choices=PROTOCOL_NAMES, default="predator",
                        help="named protocol (default predator: <= 0.2^2, drops gt.log index 0)")
    parser.add_argument("--exclusive", action="store_true",
                        help="success if RMSE^2 < thr^2 (GeoTransformer) instead of <=")
    g = parser.add_mutually_exclusive_group()
    g.add_argument("--drop-first", dest="drop_first", action="store_const", const=True, default=None,
                   help="drop the gt.log pair at index 0 of each scene (Predator quirk; on in predator)")
    g.add_argument("--keep-first", dest="drop_first", action="store_const", const=False,
                   help="keep the gt.log pair at index 0 (official toolbox)")
    parser.add_argument("--rmse-threshold", type=real(0.0, MAX_THRESHOLD, lo_open=True), default=None, metavar="M",
                        help=f"RMSE threshold in metres, in {bounds(0.0, MAX_THRESHOLD, lo_open=True)} (default 0.2)")
    return parser


def _samples_arg(text: str) -> int | None:
    """One ``--samples`` value: a count in [1, 10**6], or ``none`` (no sweep)."""
    if text.strip().lower() == "none":
        return None
    try:
        return count(1, MAX_SAMPLES)(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"expected a number of samples in [1, {MAX_SAMPLES}] or 'none', "
                                         f"got {text!r}") from None


def add_benchmark_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The ``riga benchmark`` options."""
    p = parser
    thr = real(0.0, MAX_THRESHOLD, lo_open=True)
    thr_text = bounds(0.0, MAX_THRESHOLD, lo_open=True)
    p.add_argument("--suite", choices=SUITE_NAMES, default="real-scans", help="which table(s) (default: real-scans)")
    p.add_argument("--preset", default=None,
                   help="RIGA preset or YAML (default: indoor; object for --suite objects and shapes; outdoor for kitti)")
    p.add_argument("--weights", default="default",
                   help="a .safetensors file; 'default' = shipped for the preset; 'none' = untrained")
    lidar_only = tuple(m for m in LIDAR_METHOD_NAMES if m not in METHOD_NAMES)
    p.add_argument("--methods", nargs="+", default=None, choices=METHOD_NAMES + lidar_only, metavar="METHOD",
                   help=f"methods to run (default: all of {', '.join(METHOD_NAMES)}; --suite lidar: "
                        f"{', '.join(LIDAR_METHOD_NAMES)}; {' and '.join(lidar_only)} only there)")
    p.add_argument("--limit", type=count(1, 10**9), default=None, metavar="N",
                   help="at most N pairs, N in [1, 10**9] (real scans: N ground-truth pairs, alternating "
                        "3DMatch/3DLoMatch; objects: N meshes/shapes per setting)")
    p.add_argument("--out", default="runs/benchmark", metavar="DIR", help="output folder (default runs/benchmark)")
    p.add_argument("--seed", type=seed, default=0, help="in [0, 2**32) (default 0)")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no warnings")
    p.add_argument("--json", action="store_true", help="also print the JSON to stdout")
    p.add_argument("--data-root", default=None, metavar="DIR",
                   help="real-data folder (default $RIGA_DATA or ../shared/data)")
    p.add_argument("--motions", type=count(0, 1000), default=1, metavar="K",
                   help="random motions per real pair, in [0, 1000] (default 1)")
    p.add_argument("--include-raw", action="store_true", help="also the raw-dense pairs of pairs.json")
    p.add_argument("--samples", nargs="*", type=_samples_arg, default=list(DEFAULT_SAMPLES), metavar="N",
                   help=f"#samples sweep for RIGA, each in [1, {MAX_SAMPLES}] (default 5000 2500 1000 500 250; "
                        "'--samples none' or '--samples' alone skips it)")
    p.add_argument("--ir-threshold", type=thr, default=0.1, metavar="M",
                   help=f"IR threshold, metres, in {thr_text} (0.1)")
    p.add_argument("--fmr-threshold", type=real(0.0, 1.0, lo_open=True, hi_open=True), default=0.05,
                   help="FMR inlier-ratio threshold, in (0, 1) (0.05)")
    p.add_argument("--baseline-voxel", type=real(0.0, 1e4, lo_open=True), default=None, metavar="M",
                   help="voxel of FPFH/ICP, in (0, 1e4] (default: the preset's, 0.05 for objects, 0.3 for KITTI)")
    p.add_argument("--pairs-per-mesh", type=count(1, 1000), default=1, metavar="N",
                   help="objects, shapes: pairs per mesh, in [1, 1000] (1)")
    p.add_argument("--meshes", nargs="+", default=None, metavar="FILE", help="objects: mesh files to use")
    p.add_argument("--modelnet-root", default=None, metavar="DIR", help="objects: ModelNet40 HDF5 folder")
    p.add_argument("--ir-threshold-objects", type=thr, default=0.02, help=argparse.SUPPRESS)
    p.add_argument("--rmse-threshold-objects", type=thr, default=0.02, help=argparse.SUPPRESS)
    p.add_argument("--no-warmup", action="store_true", help="runtime: no untimed warm-up run")
    p.add_argument("--checkpoints", nargs="+", default=None, metavar="FILE", help="ablations: weights files")
    p.add_argument("--root", default=None, metavar="DIR",
                   help="threedmatch/kitti: data-set folder; lidar: a posed LiDAR sequence (default the BALM hall "
                        "under the data root)")
    p.add_argument("--benchmark", choices=("3DMatch", "3DLoMatch"), default="3DMatch")
    p.add_argument("--rotated", action="store_true", help="threedmatch: the rotated benchmark")
    p.add_argument("--metadata", default=None, metavar="PKL", help="threedmatch: metadata pickle")
    p.add_argument("--gt", default=None, metavar="DIR", help="threedmatch: benchmark folder with gt.log/gt.info")
    p.add_argument("--sequences", nargs="+", type=count(0, 99), default=None,
                   help="kitti: sequences, each in [0, 99] (default 8 9 10)")
    p.add_argument("--ir-threshold-kitti", type=thr, default=0.6, help=argparse.SUPPRESS)
    p.add_argument("--gaps", nargs="+", type=count(1, 10**6), default=list(LIDAR_GAPS), metavar="G",
                   help=f"lidar: scans apart, each in [1, 10**6] (default {' '.join(map(str, LIDAR_GAPS))})")
    p.add_argument("--per-gap", type=count(1, 10**4), default=3, metavar="N",
                   help="lidar: pairs per gap, in [1, 10**4] (default 3)")
    p.add_argument("--motion-seeds", nargs="+", type=seed, default=[0, 1, 2], metavar="S",
                   help="lidar: one random motion of every scan per seed, each in [0, 2**32) (default 0 1 2)")
    p.add_argument("--max-shift", type=real(0.0, MAX_SHIFT), default=5.0, metavar="M",
                   help=f"lidar: largest translation of a scan's random motion, metres, in {bounds(0.0, MAX_SHIFT)} "
                        "(default 5)")
    p.add_argument("--shape-sets", nargs="+", choices=SHAPE_SET_NAMES, default=["held-out"], metavar="SET",
                   help="shapes: held-out (meshes no training run read; the optional lab step "
                        "scripts/fetch-held-out-meshes.sh) and/or shared (the training meshes under $RIGA_DATA/objects)")
    p.add_argument("--seeds", nargs="+", type=seed, default=None, metavar="S",
                   help="shapes: seeds, each in [0, 2**32) (default 0 1 2)")
    p.add_argument("--shapes-root", default=None, metavar="DIR",
                   help="shapes: folder of the held-out meshes (default $RIGA_HELD_OUT_MESHES or data/held-out-meshes/cgal)")
    return p
