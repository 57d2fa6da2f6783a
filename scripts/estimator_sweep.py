"""Registration recall of weights on held-out *synthetic* pairs, for several pose-estimation settings.

    .venv/bin/python scripts/estimator_sweep.py configs/train-indoor-cpu.yaml W.safetensors --pairs 16

Validation pairs of the training config's ``data:`` section (never real evaluation data),
each registered with the config's preset and the given weights; RR = RMSE over the source
points < ``--rr`` (default: the config's ``run.rr_threshold``). The settings are the
RANSAC inlier threshold, ICP after RANSAC (one schedule or several: ``--icp-scales 1 4,2,1``
runs ICP at 1x the threshold, and coarse to fine at 4x, 2x, 1x), and the number of node pairs
at test time, and the number of node-pair poses ICP refines besides RANSAC's
(``--icp-hypotheses 0 5``). ``--val-overlap 0.1 0.3`` draws the validation pairs in that overlap range
(3DLoMatch's) instead of the config's. This is how the presets' estimator settings were
chosen (README, "CPU presets").
"""

from __future__ import annotations

import argparse
import itertools
import sys
import warnings

from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from node_hit_rate import with_val_overlap  # noqa: E402

from riga.evaluation.metrics import rmse_rms  # noqa: E402
from riga.registration.pipeline import Registrator  # noqa: E402
from riga.training.trainer import build_datasets, load_train_config  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("weights")
    ap.add_argument("--pairs", type=int, default=16)
    ap.add_argument("--thresholds", type=float, nargs="+", default=None,
                    help="RANSAC inlier thresholds (default: 1x and 2x the preset's)")
    ap.add_argument("--node-pairs", type=int, nargs="+", default=None,
                    help="test-time node pairs (default: the preset's and twice that)")
    ap.add_argument("--ransac-iterations", type=int, nargs="+", default=None,
                    help="RANSAC iteration caps to compare (default: the preset's)")
    ap.add_argument("--num-nodes", type=int, nargs="+", default=None,
                    help="nodes per cloud at test time (default: the preset's)")
    ap.add_argument("--icp-scales", nargs="+", default=None, metavar="S[,S...]",
                    help="ICP schedules to compare, each a comma list of threshold multipliers "
                         "(default: the preset's)")
    ap.add_argument("--icp-hypotheses", type=int, nargs="+", default=None,
                    help="node-pair poses also refined by ICP, best kept (default: the preset's)")
    ap.add_argument("--estimators", nargs="+", default=["ransac"], choices=["ransac", "lgr", "svd"],
                    help="pose estimators before ICP (default: ransac)")
    ap.add_argument("--first", type=int, default=0,
                    help="index of the first validation pair (pairs --first .. --first+--pairs-1)")
    ap.add_argument("--val-overlap", type=float, nargs=2, default=None, metavar=("LO", "HI"))
    ap.add_argument("--rr", type=float, default=None)
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    torch.set_num_threads(1)
    setup = load_train_config(args.config)
    setup.data.val_pairs = max(int(setup.data.val_pairs or 0), args.first + args.pairs)
    if args.val_overlap is not None:
        with_val_overlap(setup.data, args.val_overlap)
    _, val = build_datasets(setup.data)
    cfg = setup.config
    thresholds = args.thresholds or [cfg.estimator.inlier_threshold, 2 * cfg.estimator.inlier_threshold]
    node_pairs = args.node_pairs or [cfg.matching.num_node_pairs, 2 * cfg.matching.num_node_pairs]
    rr_thr = args.rr if args.rr is not None else setup.run.rr_threshold
    schedules = ([tuple(float(x) for x in a.split(",")) for a in args.icp_scales] if args.icp_scales
                 else [tuple(cfg.estimator.icp_scales)])
    hyps = args.icp_hypotheses if args.icp_hypotheses is not None else [cfg.estimator.icp_hypotheses]
    icps = [None] + [(sc, h) for sc in schedules for h in hyps]  # None: no ICP
    iters = args.ransac_iterations or [cfg.estimator.ransac_iterations]
    rows = {}
    nodes = args.num_nodes or [cfg.sampling.num_nodes]
    for nn, k in itertools.product(nodes, node_pairs):
        c = cfg.replace(matching={"num_node_pairs": k}, sampling={"num_nodes": nn})
        regs = {(thr, it, sc): Registrator(c.replace(estimator={
                    "inlier_threshold": thr, "ransac_iterations": it, "icp_scales": list(sc[0] if sc else (1.0,)),
                    "icp_hypotheses": sc[1] if sc else 0}), weights=args.weights)
                for thr in thresholds for it in iters for sc in icps}
        for i in range(args.first, args.first + args.pairs):
            pair = val[i]
            described = None  # one description per pair; every setting re-estimates from it
            for est, thr, it, sc in itertools.product(args.estimators, thresholds, iters, icps):
                reg = regs[(thr, it, sc)]
                reg.seed = i  # seeds FPS, support subsets and RANSAC per pair
                if described is None:
                    described = reg.register(pair.source, pair.target, icp=False)
                res = reg.reestimate(described, est, icp=sc is not None)
                err = rmse_rms(pair.source.points, pair.transform, res.transformation)
                rows.setdefault((est, nn, k, thr, it, sc), []).append(err)
            print(f"nodes {nn}, node pairs {k}: pair {i + 1 - args.first}/{args.pairs} done", file=sys.stderr,
                  flush=True)
    ov = f", overlap {args.val_overlap[0]:g}-{args.val_overlap[1]:g}" if args.val_overlap else ""
    ov += f", from pair {args.first}" if args.first else ""
    print(f"| estimator | nodes | node pairs | RANSAC threshold | RANSAC iterations | ICP (threshold multipliers) | "
          f"ICP hypotheses | RR (%) | median RMSE |  ({args.pairs} pairs{ov}, RR: RMSE < {rr_thr})")
    print("|---|---:|---:|---:|---:|---|---:|---:|---:|")
    for (est, nn, k, thr, it, sc), errs in rows.items():
        e = np.asarray(errs)
        name = "no" if sc is None else ", ".join(f"{x:g}" for x in sc[0])
        h = "–" if sc is None else str(sc[1])
        print(f"| {est} | {nn} | {k} | {thr:g} | {it} | {name} | {h} | {100 * np.mean(e < rr_thr):.1f} | "
              f"{np.median(e):.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
