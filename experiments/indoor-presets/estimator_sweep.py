"""Registration recall of weights on held-out *synthetic* pairs, for several pose-estimation settings.

    .venv/bin/python experiments/indoor-presets/estimator_sweep.py experiments/indoor-training/train-indoor-cpu.yaml W.safetensors --pairs 16

Validation pairs of the training config's ``data:`` section (never real evaluation data),
each registered with the config's preset and the given weights; RR = RMSE over the source
points < ``--rr`` (default: the config's ``run.rr_threshold``). The settings are the
RANSAC inlier threshold, ICP after RANSAC (one schedule or several: ``--icp-scales 1 4,2,1``
runs ICP at 1x the threshold, and coarse to fine at 4x, 2x, 1x), and the number of node pairs
at test time, and the number of node-pair poses ICP refines besides RANSAC's
(``--icp-hypotheses 0 5``), and FPFH matches added to RIGA's (``--fpfh-matches 0 1500``). ``--val-overlap 0.1 0.3`` draws the validation pairs in that overlap range
(3DLoMatch's) instead of the config's. This is how the presets' estimator settings were
chosen (docs/presets.md).
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import warnings
from pathlib import Path

import numpy as np
import torch

from riga.errors import InputError
from riga.evaluation.metrics import rmse_rms
from riga.pipeline import Registrator
from riga.registration.policies import restart_seed
from riga.training.config import load_train_config
from riga.training.datasets import held_out_pairs, held_out_sets


def _auc(pos: np.ndarray, neg: np.ndarray) -> float:
    """P(a right pose's score > a wrong one's), ties half; NaN if either is empty."""
    if len(pos) == 0 or len(neg) == 0:
        return float("nan")
    return float(np.mean((pos[:, None] > neg[None]) + 0.5 * (pos[:, None] == neg[None])))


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
    ap.add_argument("--estimators", nargs="+", default=["ransac"], choices=["ransac", "lgr", "svd", "sc2", "sc2-groups"],
                    help="pose estimators before ICP (default: ransac); sc2-groups: sc2 with "
                         "estimator.sc2.distinct_groups")
    ap.add_argument("--matches-per-row", type=int, nargs="+", default=None,
                    help="matching.matches_per_row settings (0: mutual maxima; default: the preset's)")
    ap.add_argument("--fpfh-matches", type=int, nargs="+", default=None,
                    help="policies.fpfh_matches.count settings (0: RIGA's correspondences only; default: the preset's)")
    ap.add_argument("--first", type=int, default=0,
                    help="index of the first validation pair (pairs --first .. --first+--pairs-1)")
    ap.add_argument("--val-overlap", type=float, nargs=2, default=None, metavar=("LO", "HI"))
    ap.add_argument("--sampling-draw", type=int, nargs="+", default=[0], metavar="K",
                    help="pair i is sampled with the seed restart K of policies.restarts would use "
                         "(riga.registration.policies.restart_seed(i, K); 0: seed i, as before); several K "
                         "register every pair once per draw and pool them in RR and IR")
    ap.add_argument("--rr", type=float, default=None)
    ap.add_argument("--sc2-max-correspondences", type=int, default=None,
                    help="estimator.sc2.max_correspondences (default: the preset's)")
    ap.add_argument("--json", default=None, help="also write every pair's RMSE and num_inliers here")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="override the config, e.g. network.neighborhood_nodes=32 for weights with Ψn")
    args = ap.parse_args(argv)
    if min(args.sampling_draw) < 0:
        ap.error("--sampling-draw must be >= 0")
    warnings.simplefilter("ignore")
    torch.set_num_threads(1)
    setup = load_train_config(args.config, args.set)
    try:
        _, val = held_out_sets(setup.data, args.first + args.pairs, args.val_overlap)
    except InputError as e:
        raise SystemExit(str(e)) from None
    cfg = setup.config
    if args.sc2_max_correspondences is not None:
        cfg = cfg.replace(estimator={"sc2_max_correspondences": args.sc2_max_correspondences})
    thresholds = args.thresholds or [cfg.estimator.inlier_threshold, 2 * cfg.estimator.inlier_threshold]
    node_pairs = args.node_pairs or [cfg.matching.num_node_pairs, 2 * cfg.matching.num_node_pairs]
    rr_thr = args.rr if args.rr is not None else setup.run.rr_threshold
    schedules = ([tuple(float(x) for x in a.split(",")) for a in args.icp_scales] if args.icp_scales
                 else [tuple(cfg.estimator.icp.scales)])
    hyps = args.icp_hypotheses if args.icp_hypotheses is not None else [cfg.estimator.icp.hypotheses]
    icps = [None] + [(sc, h) for sc in schedules for h in hyps]  # None: no ICP
    iters = args.ransac_iterations or [cfg.estimator.ransac.iterations]
    rows = {}
    nodes = args.num_nodes or [cfg.sampling.num_nodes]
    mprs = args.matches_per_row if args.matches_per_row is not None else [cfg.matching.matches_per_row]
    fpfhs = args.fpfh_matches if args.fpfh_matches is not None else [cfg.policies.fpfh_matches.count]
    counts = {}
    groupings = (False, True) if "sc2-groups" in args.estimators else (False,)
    for nn, k, mpr, fm in itertools.product(nodes, node_pairs, mprs, fpfhs):
        c = cfg.replace(matching={"num_node_pairs": k, "matches_per_row": mpr, "fpfh_matches": fm},
                        sampling={"num_nodes": nn})
        regs = {(thr, it, sc, g): Registrator(c.replace(estimator={
                    "inlier_threshold": thr, "ransac_iterations": it, "icp_scales": list(sc[0] if sc else (1.0,)),
                    "icp_hypotheses": sc[1] if sc else 0, "sc2_distinct_groups": g}), weights=args.weights)
                for thr in thresholds for it in iters for sc in icps for g in groupings}
        for i, pair in held_out_pairs(val, args.first, args.pairs):
            for draw in args.sampling_draw:  # each draw is one more registration of the pair
                described = None  # one description per pair and draw; every setting re-estimates from it
                for est, thr, it, sc in itertools.product(args.estimators, thresholds, iters, icps):
                    reg = regs[(thr, it, sc, est == "sc2-groups")]
                    reg.seed = restart_seed(i, draw)  # seeds FPS, support subsets and RANSAC per pair
                    if described is None:
                        described = reg.register(pair.source, pair.target, icp=False)
                        # correspondence count and IR (0.1 m) under the true pose
                        gt_in = np.linalg.norm(described.source_points @ pair.transform[:3, :3].T + pair.transform[:3, 3]
                                               - described.target_points, axis=1) < 0.1
                        counts.setdefault((nn, k, mpr, fm), []).append((len(gt_in), float(gt_in.mean()) if len(gt_in) else 0.0))
                    res = reg.reestimate(described, "sc2" if est == "sc2-groups" else est, icp=sc is not None)
                    err = rmse_rms(pair.source.points, pair.transform, res.transformation)
                    rows.setdefault((est, nn, k, mpr, fm, thr, it, sc), []).append((err, res.num_inliers))
            print(f"nodes {nn}, node pairs {k}, FPFH matches {fm}: pair {i + 1 - args.first}/{args.pairs} done", file=sys.stderr,
                  flush=True)
    ov = f", overlap {args.val_overlap[0]:g}-{args.val_overlap[1]:g}" if args.val_overlap else ""
    ov += f", from pair {args.first}" if args.first else ""
    ov += f", sampling draws {' '.join(map(str, args.sampling_draw))} pooled" if args.sampling_draw != [0] else ""
    print(f"| estimator | nodes | node pairs | matches per row | FPFH matches | mean correspondences | IR (%) | RANSAC threshold | "
          f"RANSAC iterations | ICP (threshold multipliers) | ICP hypotheses | RR (%) | median RMSE | AUC num_inliers |  "
          f"({args.pairs} pairs{ov}, RR: RMSE < {rr_thr})")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|")
    dump = []
    for (est, nn, k, mpr, fm, thr, it, sc), errs in rows.items():
        e, ni = np.asarray(errs, dtype=np.float64).T
        right = e < rr_thr
        auc = _auc(ni[right], ni[~right])
        dump.append({"estimator": est, "nodes": nn, "node_pairs": k, "matches_per_row": mpr, "fpfh_matches": fm, "threshold": thr,
                     "icp": None if sc is None else list(sc[0]), "icp_hypotheses": None if sc is None else sc[1],
                     "rmse": e.tolist(), "num_inliers": ni.tolist()})
        name = "no" if sc is None else ", ".join(f"{x:g}" for x in sc[0])
        h = "–" if sc is None else str(sc[1])
        cnt = np.asarray(counts[(nn, k, mpr, fm)])
        print(f"| {est} | {nn} | {k} | {mpr} | {fm} | {cnt[:, 0].mean():.0f} | {100 * cnt[:, 1].mean():.1f} | {thr:g} | {it} | "
              f"{name} | {h} | {100 * np.mean(e < rr_thr):.1f} | {np.median(e):.3f} | {auc:.2f} |")
    if args.json:
        Path(args.json).write_text(json.dumps({"rr_threshold": rr_thr, "first": args.first,
                                               "sampling_draws": args.sampling_draw, "rows": dump}, indent=1))
    return 0


if __name__ == "__main__":
    from riga.errors import exit_on_error

    sys.exit(exit_on_error(main))
