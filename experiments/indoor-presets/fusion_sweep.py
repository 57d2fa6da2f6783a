"""FPFH fused with RIGA's descriptors, then mutual matches and SC², on validation pairs.

    .venv/bin/python experiments/indoor-presets/fusion_sweep.py experiments/tuning-sets/validate-real-posed.yaml \
        src/riga/weights/riga-indoor.safetensors --pairs 90 --weights-fused 0 0.5 1 2

Each point of the prepared clouds gets f = [FPFH / ‖FPFH‖, λ · r / ‖r‖], where r is RIGA's
node descriptor d̂ interpolated at the point (``--riga node``, the coarse level's global
descriptor) or the fine level's point descriptor (``--riga point``). λ = 0 is FPFH alone on
RIGA's prepared clouds. Mutual nearest neighbours in f, then the SC² consensus at 0.1 m, then
(``--icp``) the preset's ICP. Prints, per λ, the mean match count, the pooled inlier ratio
(ground-truth residual < ``run.ir_threshold``) and RR (RMSE < ``run.rr_threshold``), with and
without ICP. Validation pairs of the config's ``data:`` section only (never 3dmatch/).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings

import numpy as np
import torch

from riga.errors import InputError, RigaError
from riga.evaluation.metrics import rmse_rms
from riga.geometry.fpfh import fpfh_features, most_distinctive
from riga.registration.estimators import refine_icp
from riga.registration.fusion import fused_features, mutual_nearest, point_node_descriptors
from riga.pipeline import Registrator
from riga.registration.sc2 import sc2_consensus
from riga.training.config import load_train_config
from riga.training.datasets import add_held_out_arguments, held_out_pairs, held_out_sets


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_held_out_arguments(ap)
    ap.add_argument("--weights-fused", type=float, nargs="+", default=[0.0, 0.5, 1.0, 2.0])
    ap.add_argument("--riga", choices=["node", "point"], default="node")
    ap.add_argument("--threshold", type=float, default=0.1, help="SC² inlier threshold (m)")
    ap.add_argument("--draws", type=int, nargs="+", default=[0], help="sampling draws (Registrator seeds)")
    ap.add_argument("--icp", action="store_true", help="also score with the preset's ICP")
    ap.add_argument("--max-points", type=int, default=10000,
                    help="points per cloud that take part in the matching (a random subset, the same for "
                         "every λ; features are computed on all points); 0: all")
    ap.add_argument("--one-way", type=int, default=0, metavar="K",
                    help="instead of mutual matches: each source point's nearest target, the K with the "
                         "largest Lowe ratio")
    ap.add_argument("--union-fpfh", action="store_true",
                    help="add FPFH's own mutual matches (λ = 0) to each λ's, without repeats")
    ap.add_argument("--json", default=None)
    ap.add_argument("--set", action="append", default=[])
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    torch.set_num_threads(1)
    try:
        bad = [f"{k} must be >= 0, got {v}" for k, v in (("--weights-fused", min(args.weights_fused)),
                                                          ("--max-points", args.max_points), ("--one-way", args.one_way)) if v < 0]
        if bad:
            raise InputError("; ".join(bad))
        setup = load_train_config(args.config, args.set)
        _, val = held_out_sets(setup.data, args.first + args.pairs, args.val_overlap)
        reg = Registrator(setup.config, weights=args.weights)
    except (RigaError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    rr_thr, ir_thr = setup.run.rr_threshold, setup.run.ir_threshold
    voxel = setup.config.sampling.voxel_size
    lams = args.weights_fused
    rows = {lam: {"n": [], "inl": [], "ok": [], "ok_icp": []} for lam in lams}
    t_start = time.perf_counter()
    done = 0
    for i, pair in held_out_pairs(val, args.first, args.pairs):
        for draw in args.draws:  # each draw is one more registration of the pair
            sp, tp = reg._prepare_both(pair.source, pair.target, False, draw)
            sf, tf = sp.frame.to(reg.device, reg.dtype), tp.frame.to(reg.device, reg.dtype)
            with torch.no_grad():
                ds, dt = reg.model.describe(sf, tf)
            feats = []
            for prep, fr, d in ((sp, sf, ds), (tp, tf, dt)):
                fp = torch.as_tensor(fpfh_features(prep.points, prep.normals, voxel))
                r = (point_node_descriptors(d.node_proj, fr.interp_index, fr.interp_distance) if args.riga == "node"
                     else d.point_proj)
                keep = torch.arange(len(fp))
                if 0 < args.max_points < len(fp):
                    gen = torch.Generator().manual_seed(1000 * draw + i)
                    keep = torch.sort(torch.randperm(len(fp), generator=gen)[:args.max_points]).values
                feats.append((fp[keep], r[keep], keep.numpy()))
            R, t = pair.transform[:3, :3], pair.transform[:3, 3]
            for lam in lams:
                si, ti, ratio = mutual_nearest(fused_features(*feats[0][:2], lam), fused_features(*feats[1][:2], lam),
                                               mutual=args.one_way == 0)
                si, ti, _ = most_distinctive(si.numpy(), ti.numpy(), ratio.numpy(), args.one_way or None)
                if args.union_fpfh and lam > 0:
                    s0, t0, _ = mutual_nearest(fused_features(*feats[0][:2], 0.0), fused_features(*feats[1][:2], 0.0))
                    both = np.unique(np.stack([np.concatenate([si, s0.numpy()]), np.concatenate([ti, t0.numpy()])], 1),
                                     axis=0)
                    si, ti = both[:, 0], both[:, 1]
                si, ti = feats[0][2][si], feats[1][2][ti]
                a, b = sp.points[si], tp.points[ti]
                res = np.linalg.norm(a @ R.T + t - b, axis=1)
                rows[lam]["n"].append(len(si))
                rows[lam]["inl"].append(int((res < ir_thr).sum()))
                T = np.eye(4)
                if len(si) >= 3:
                    try:
                        T = sc2_consensus(a, b, inlier_threshold=args.threshold, seed=draw).transformation
                    except RigaError:
                        pass
                rows[lam]["ok"].append(bool(rmse_rms(pair.source.points, pair.transform, T) < rr_thr))
                if args.icp:
                    Ti = refine_icp(sp.points, tp.points, tp.normals, T, reg.icp_thresholds,
                                    coarse_points=reg.config.estimator.icp.coarse_points)
                    rows[lam]["ok_icp"].append(bool(rmse_rms(pair.source.points, pair.transform, Ti) < rr_thr))
            done += 1
            el = time.perf_counter() - t_start
            total = len(args.draws) * args.pairs
            summary = " ".join(f"λ{lam}:{sum(rows[lam]['ok'])}" for lam in lams)
            print(f"[{done}/{total}] {el:.0f}s  RR so far {summary}", file=sys.stderr, flush=True)
    print(f"{args.config}  riga={args.riga}  one-way={args.one_way}  union-fpfh={args.union_fpfh}  pairs={args.pairs} draws={args.draws} overlap={args.val_overlap}")
    print("| λ | matches | IR | RR (SC²) | RR (SC² + ICP) |")
    print("|---:|---:|---:|---:|---:|")
    out = {}
    for lam in lams:
        r = rows[lam]
        n, inl = np.sum(r["n"]), np.sum(r["inl"])
        ir = inl / max(n, 1)
        icp = f"{np.mean(r['ok_icp']):.1%} ({sum(r['ok_icp'])})" if r["ok_icp"] else "-"
        print(f"| {lam:g} | {np.mean(r['n']):.0f} | {ir:.1%} | {np.mean(r['ok']):.1%} ({sum(r['ok'])}) | {icp} |")
        out[str(lam)] = {k: [int(x) for x in v] for k, v in r.items()}
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"args": vars(args), "rows": out}, f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
