"""Where the inlier ratio is lost: node pairs against the fine level, on real pairs.

    .venv/bin/python experiments/tools/where_ir_is_lost.py W.safetensors --pairs real-posed   # train-real: free for tuning
    .venv/bin/python experiments/tools/where_ir_is_lost.py W.safetensors --pairs real-scans   # 3dmatch/: evaluation only

``--preset`` (default ``indoor``) gives the network and matching settings; W must fit it
(``default``: the shipped file). For each pair the preset's own top-K node pairs and
coarse-to-fine correspondences are scored against the ground truth:

* *node-pair precision*: share of the K node pairs whose vicinities overlap at all
  (:func:`lab.fine_level.ir_breakdown`);
* *fine precision*: share of the correspondences of those overlapping node pairs that lie
  within ``--tau`` of the truth (what the fine level makes of a right node pair);
* *IR*: share of all correspondences within ``--tau`` (the benchmark's IR);
* *IR, top quarter / half by confidence*: does the fine level's confidence rank correct
  correspondences first?

``real-scans`` is the benchmark's rotated set (the 10 voxelised pairs of pairs.json x
``--motions`` random rigid motions, ``--seed``); never tune on it. ``real-posed`` is the
posed Kinect frames of train-real (``lab.posed_frames``, 30 pairs from ``--first``).
"""

from __future__ import annotations

import sys as _sys
from pathlib import Path as _Path

_sys.path.insert(0, str(_Path(__file__).resolve().parents[1]))  # experiments/: the lab package

import argparse
import sys
import warnings

import numpy as np

from lab.fine_level import ir_breakdown
from riga.pipeline import Registrator


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("weights", help="a weights file for --preset, or 'default'")
    ap.add_argument("--preset", default="indoor")
    ap.add_argument("--pairs", choices=("real-posed", "real-scans"), default="real-posed")
    ap.add_argument("--count", type=int, default=30, help="real-posed: pairs")
    ap.add_argument("--first", type=int, default=0, help="real-posed: first pair index")
    ap.add_argument("--motions", type=int, default=3, help="real-scans: motions per pair")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--tau", type=float, default=0.1, help="inlier distance (metres)")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    reg = Registrator(args.preset, weights=args.weights, seed=args.seed)
    if args.pairs == "real-posed":
        from lab.posed_frames import PosedFramePairs

        source = PosedFramePairs(n=args.first + args.count, seed=args.seed)
        jobs = [("real-posed", source[i]) for i in range(args.first, args.first + args.count)]
    else:
        from riga.evaluation.suites import real_scan_jobs
        from riga.paths import data_root

        jobs = [(j.benchmark, j.pair) for j in real_scan_jobs(data_root(), motions=args.motions, seed=args.seed,
                                                                original=False)]
    rows: dict[str, list] = {}
    for n, (group, pair) in enumerate(jobs, 1):
        rows.setdefault(group, []).append(ir_breakdown(reg, pair, args.tau))
        print(f"\r{n}/{len(jobs)} pairs", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    print(f"weights `{args.weights}`, preset `{args.preset}`, {args.pairs}, tau {args.tau:g} m\n")
    print("| pairs | n | node-pair precision | fine precision | IR | correspondences | IR top 25 % | IR top 50 % |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for group, v in rows.items():
        m = np.nanmean(np.asarray(v, float), 0)
        print(f"| {group} | {len(v)} | {m[0]:.3f} | {m[1]:.3f} | {m[2]:.3f} | {m[3]:.0f} | {m[4]:.3f} | {m[5]:.3f} |")
    return 0


if __name__ == "__main__":
    from riga.errors import exit_on_error

    sys.exit(exit_on_error(main))
