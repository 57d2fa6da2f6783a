"""How well a result's own numbers tell a right pose from a wrong one, on held-out *synthetic* pairs.

    .venv/bin/python scripts/success_indicator.py configs/train-indoor-cpu.yaml W.safetensors --pairs 24

Registers ``--pairs`` validation pairs of the config's ``data:`` section in the config's
overlap range and ``--pairs`` more at 10-30 % overlap (3DLoMatch's range) with the config's
preset; a pose is *right* when the RMSE over the source points is below ``run.rr_threshold``.
Prints, for each candidate indicator (``num_inliers``, ``inlier_ratio``, fitness at 5 and
2.5 cm), the AUC of right against wrong, and the confusion counts of ``num_inliers >= k``.
This is how the ``indoor`` preset's ``estimator.min_inliers`` was chosen; no real scan is
involved.
"""

from __future__ import annotations

import argparse
import sys
import warnings


import numpy as np
import torch
from scipy.spatial import cKDTree

from riga.evaluation.metrics import ranking_auc, rmse_rms
from riga.registration.pipeline import Registrator
from riga.training.config import load_train_config
from riga.training.datasets import build_datasets


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("weights")
    ap.add_argument("--pairs", type=int, default=24, help="pairs per overlap range")
    ap.add_argument("--min-inliers", type=int, nargs="+", default=[10, 15, 20, 30])
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    torch.set_num_threads(1)
    rows = []
    for overlap in (None, [0.1, 0.3]):
        setup = load_train_config(args.config)
        setup.data.val_pairs = args.pairs
        if overlap is not None:
            setup.data.with_val_overlap(overlap)
        _, val = build_datasets(setup.data)
        reg = Registrator(setup.config, weights=args.weights)
        for i in range(args.pairs):
            pair = val[i]
            reg.seed = i
            res = reg.register(pair.source, pair.target)
            T = res.transformation
            right = rmse_rms(pair.source.points, pair.transform, T) < setup.run.rr_threshold
            sp, tp = res.prepared
            d, _ = cKDTree(tp.points).query(sp.points @ T[:3, :3].T + T[:3, 3], k=1)
            rows.append((right, res.num_inliers, res.inlier_ratio, float((d < 0.05).mean()), float((d < 0.025).mean())))
            print(f"{'low overlap ' if overlap else ''}pair {i + 1}/{args.pairs}: right={right} "
                  f"inliers={res.num_inliers}", file=sys.stderr, flush=True)
    a = np.asarray(rows, dtype=float)
    right = a[:, 0] > 0
    print(f"{right.sum()} right and {(~right).sum()} wrong poses of {len(a)} pairs\n")
    print("| indicator | AUC | right: min / median | wrong: median / max |\n|---|---:|---:|---:|")
    for j, name in enumerate(("num_inliers", "inlier_ratio", "fitness at 5 cm", "fitness at 2.5 cm"), 1):
        s = a[:, j]
        r = f"{s[right].min():.3g} / {np.median(s[right]):.3g}" if right.any() else "–"
        w = f"{np.median(s[~right]):.3g} / {s[~right].max():.3g}" if (~right).any() else "–"
        print(f"| {name} | {ranking_auc(s[right], s[~right]):.3f} | {r} | {w} |")
    print("\n| success = num_inliers >= | right flagged | wrong flagged |\n|---:|---:|---:|")
    for k in args.min_inliers:
        f = a[:, 1] >= k
        print(f"| {k} | {np.sum(f & right)} of {right.sum()} | {np.sum(f & ~right)} of {(~right).sum()} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
