"""Registration recall of weights on held-out *synthetic* pairs, for several pose-estimation settings.

    .venv/bin/python scripts/estimator_sweep.py configs/train-indoor-cpu.yaml W.safetensors --pairs 16

Validation pairs of the training config's ``data:`` section (never real evaluation data),
each registered with the config's preset and the given weights; RR = RMSE over the source
points < ``--rr`` (default: the config's ``run.rr_threshold``). The settings are the
RANSAC inlier threshold, ICP after RANSAC, and the number of node pairs at test time. This
is how the presets' estimator settings were chosen (README, "CPU presets").
"""

from __future__ import annotations

import argparse
import itertools
import sys
import warnings

import numpy as np
import torch

from riga.evaluation.metrics import rmse_rms
from riga.registration.pipeline import Registrator
from riga.training.trainer import build_datasets, load_train_config


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("weights")
    ap.add_argument("--pairs", type=int, default=16)
    ap.add_argument("--thresholds", type=float, nargs="+", default=None,
                    help="RANSAC inlier thresholds (default: 1x and 2x the preset's)")
    ap.add_argument("--node-pairs", type=int, nargs="+", default=None,
                    help="test-time node pairs (default: the preset's and twice that)")
    ap.add_argument("--rr", type=float, default=None)
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    torch.set_num_threads(1)
    setup = load_train_config(args.config)
    setup.data.val_pairs = max(int(setup.data.val_pairs or 0), args.pairs)
    _, val = build_datasets(setup.data)
    cfg = setup.config
    thresholds = args.thresholds or [cfg.estimator.inlier_threshold, 2 * cfg.estimator.inlier_threshold]
    node_pairs = args.node_pairs or [cfg.matching.num_node_pairs, 2 * cfg.matching.num_node_pairs]
    rr_thr = args.rr if args.rr is not None else setup.run.rr_threshold
    rows = {}
    for k in node_pairs:
        c = cfg.replace(matching={"num_node_pairs": k})
        regs = {thr: Registrator(c.replace(estimator={"inlier_threshold": thr}), weights=args.weights)
                for thr in thresholds}
        for i in range(args.pairs):
            pair = val[i]
            described = None  # one description per pair; every setting re-estimates from it
            for thr, icp in itertools.product(thresholds, (False, True)):
                reg = regs[thr]
                reg.seed = i  # seeds FPS, support subsets and RANSAC per pair
                if described is None:
                    described = reg.register(pair.source, pair.target, icp=False)
                res = reg.reestimate(described, "ransac", icp=icp)
                err = rmse_rms(pair.source.points, pair.transform, res.transformation)
                rows.setdefault((k, thr, icp), []).append(err)
            print(f"node pairs {k}: pair {i + 1}/{args.pairs} done", file=sys.stderr, flush=True)
    print(f"| node pairs | RANSAC threshold | ICP | RR (%) | median RMSE |  ({args.pairs} pairs, RR: RMSE < {rr_thr})")
    print("|---:|---:|---|---:|---:|")
    for (k, thr, icp), errs in rows.items():
        e = np.asarray(errs)
        print(f"| {k} | {thr:g} | {'yes' if icp else 'no'} | {100 * np.mean(e < rr_thr):.1f} | {np.median(e):.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
