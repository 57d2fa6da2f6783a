"""How well a result's own numbers tell a right pose from a wrong one, on held-out *synthetic* pairs.

    .venv/bin/python experiments/indoor-presets/success_indicator.py experiments/indoor-training/train-indoor-cpu.yaml W.safetensors --pairs 24

Registers validation pairs ``--first`` .. ``--first + --pairs - 1`` of the config's ``data:``
section in the config's overlap range and (unless ``--no-low-overlap``) as many more at 10-30 %
overlap (3DLoMatch's range) with the config's preset; a pose is *right* when the RMSE over the
source points is below ``run.rr_threshold``. Prints, for each candidate indicator
(``num_inliers``, ``inlier_ratio``, the fitness at the preset's inlier threshold τ and at τ/2),
the AUC of right against wrong, and the confusion counts of ``num_inliers >= k`` and of
``fitness >= f``. This is how the presets' ``estimator.min_inliers`` was chosen; no real scan
is involved.
"""

from __future__ import annotations

import argparse
import sys
import warnings

import numpy as np
import torch

from riga.evaluation.metrics import ranking_auc, rmse_rms
from riga.geometry.overlap import overlap_ratio
from riga.pipeline import Registrator
from riga.training.config import load_train_config
from riga.training.datasets import held_out_sets


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("weights")
    ap.add_argument("--pairs", type=int, default=24, help="pairs per overlap range")
    ap.add_argument("--first", type=int, default=0, help="index of the first validation pair")
    ap.add_argument("--no-low-overlap", action="store_true", help="skip the 10-30 %% overlap pairs (objects)")
    ap.add_argument("--min-inliers", type=int, nargs="+", default=[10, 15, 20, 30])
    ap.add_argument("--min-fitness", type=float, nargs="+", default=[0.2, 0.3, 0.4, 0.5, 0.6])
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    torch.set_num_threads(1)
    rows = []
    for overlap in (None,) if args.no_low_overlap else (None, (0.1, 0.3)):
        setup = load_train_config(args.config)
        _, val = held_out_sets(setup.data, args.first + args.pairs, overlap)
        reg = Registrator(setup.config, weights=args.weights)
        tau = setup.config.estimator.inlier_threshold
        for i in range(args.first, args.first + args.pairs):
            pair = val[i]
            reg.seed = i
            res = reg.register(pair.source, pair.target)
            T = res.transformation
            right = rmse_rms(pair.source.points, pair.transform, T) < setup.run.rr_threshold
            sp, tp = res.prepared
            rows.append((right, res.num_inliers, res.inlier_ratio, overlap_ratio(sp.points, tp.points, T, tau),
                         overlap_ratio(sp.points, tp.points, T, tau / 2)))
            print(f"{'low overlap ' if overlap else ''}pair {i + 1 - args.first}/{args.pairs}: right={right} "
                  f"inliers={res.num_inliers} fitness={rows[-1][3]:.3f}", file=sys.stderr, flush=True)
    a = np.asarray(rows, dtype=float)
    right = a[:, 0] > 0
    print(f"{right.sum()} right and {(~right).sum()} wrong poses of {len(a)} pairs\n")
    print("| indicator | AUC | right: min / median | wrong: median / max |\n|---|---:|---:|---:|")
    for j, name in enumerate(("num_inliers", "inlier_ratio", f"fitness at τ = {tau:g}", "fitness at τ/2"), 1):
        s = a[:, j]
        r = f"{s[right].min():.3g} / {np.median(s[right]):.3g}" if right.any() else "–"
        w = f"{np.median(s[~right]):.3g} / {s[~right].max():.3g}" if (~right).any() else "–"
        print(f"| {name} | {ranking_auc(s[right], s[~right]):.3f} | {r} | {w} |")
    print("\n| success = num_inliers >= | right flagged | wrong flagged |\n|---:|---:|---:|")
    for k in args.min_inliers:
        f = a[:, 1] >= k
        print(f"| {k} | {np.sum(f & right)} of {right.sum()} | {np.sum(f & ~right)} of {(~right).sum()} |")
    print("\n| success = fitness at τ >= | right flagged | wrong flagged |\n|---:|---:|---:|")
    for k in args.min_fitness:
        f = a[:, 3] >= k
        print(f"| {k:g} | {np.sum(f & right)} of {right.sum()} | {np.sum(f & ~right)} of {(~right).sum()} |")
    return 0


if __name__ == "__main__":
    from riga.errors import exit_on_error

    sys.exit(exit_on_error(main))
