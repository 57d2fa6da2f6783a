"""Why far BALM pairs fail: the correspondences each source gives, and which hypotheses hold the truth.

    OMP_NUM_THREADS=1 nice -n 5 .venv/bin/python experiments/lidar/diagnose.py --gaps 24 32 40 48 --seeds 0 1 2

Per pair (the suite's pairs, preset ``outdoor`` or --preset): the overlap under the truth (share
of prepared source points within τ of the target), RIGA's correspondences and how many are
true (within τ = 0.6 m under the truth), how many node pairs hold a true one, how many of the
correspondences lie on the dominant plane (floor or ceiling, RANSAC plane of each cloud at
0.15 m) and how many of the true ones do; the same for FPFH's mutual matches at the preset's
voxel; then whether the preset's pose, grouped SC²'s winner, SC² on the FPFH matches and SC²
on both are right (RRE < 5°, RTE < 2 m); which of the verifier's candidates are right, and where
the right poses rank among all node-pair poses. Writes a JSON per run with --json.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402

from riga.geometry.fpfh import fpfh_correspondences  # noqa: E402
from riga.geometry.overlap import correspondence_inliers, overlap_ratio  # noqa: E402
from riga.pipeline import Registrator  # noqa: E402
from riga.registration.sc2 import sc2_consensus  # noqa: E402


def plane_mask(points: np.ndarray, dist: float = 0.15) -> np.ndarray:
    """(N,) bool: the points of the largest RANSAC plane."""
    import open3d as o3d

    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    o3d.utility.random.seed(0)
    _, idx = pc.segment_plane(dist, 3, 1000)
    m = np.zeros(len(points), dtype=bool)
    m[np.asarray(idx, dtype=np.int64)] = True
    return m


def diagnose(reg: Registrator, pair) -> dict:
    stage, _ = reg.pose_stage()
    mp = reg.match_pair(pair.source, pair.target)
    sets = stage.sets(mp, lambda m: None)
    prob = sets[0].problem
    res = stage(mp)
    T = pair.transform
    tau = reg.config.estimator.inlier_threshold
    sp, tp = mp.source_frame, mp.target_frame
    inl = correspondence_inliers(T, prob.src, prob.tgt, tau)
    ps, pt = plane_mask(sp.points), plane_mask(tp.points)
    # rows of the prepared clouds of each correspondence (the problem holds points)
    from scipy.spatial import cKDTree

    rs = cKDTree(sp.points).query(prob.src)[1]
    rt = cKDTree(tp.points).query(prob.tgt)[1]
    on_plane = ps[rs] | pt[rt]
    groups = prob.group_ids()
    fs, ft, ratio = fpfh_correspondences(sp.points, sp.normals, tp.points, tp.normals, reg.config.sampling.voxel_size)
    finl = correspondence_inliers(T, sp.points[fs], tp.points[ft], tau)
    fplane = ps[fs] | pt[ft]
    seed = reg.seed
    sc2_riga = sc2_consensus(prob.src, prob.tgt, prob.confidence, inlier_threshold=tau, seed=seed,
                             groups=groups).transformation
    sc2_fpfh = sc2_consensus(sp.points[fs], tp.points[ft], ratio, inlier_threshold=tau, seed=seed).transformation \
        if len(fs) >= 3 else np.eye(4)
    both_s = np.concatenate([prob.src, sp.points[fs]])
    both_t = np.concatenate([prob.tgt, tp.points[ft]])
    both_c = np.concatenate([prob.confidence, ratio])
    both_g = np.concatenate([groups, groups.max() + 1 + np.arange(len(fs))])
    sc2_both = sc2_consensus(both_s, both_t, both_c, inlier_threshold=tau, seed=seed, groups=both_g).transformation
    # the verifier's candidates (pose, SC²'s top, the node pairs' top): which are right; and the
    # rank of the first right pose among ALL node-pair poses (does a longer list hold the truth?)
    from riga.registration.estimators import local_hypotheses

    vstage = stage.policy
    while vstage is not None and not hasattr(vstage, "candidates"):
        vstage = getattr(vstage, "inner", None)
    cands = vstage.candidates(res.transformation, prob) if vstage is not None else []
    right = [k for k, C in enumerate(cands) if common.ok(T, C)]
    lgr = reg.config.estimator.lgr
    allnp = local_hypotheses(prob.src, prob.tgt, groups, prob.confidence, lgr.inlier_threshold, 10**6,
                             lgr.min_correspondences)
    np_right = [k for k, C in enumerate(allnp) if common.ok(T, C)]
    P = common.balm().poses
    i, j = pair.meta["i"], pair.meta["j"]
    dist = float(np.linalg.norm(P[i][:3, 3] - P[j][:3, 3]))
    view = float(np.degrees(np.arccos(np.clip(P[i][:3, 0] @ P[j][:3, 0], -1, 1))))  # Livox looks along x
    return {
        "pair": pair.name, "gap": pair.meta["gap"], "distance_m": dist, "view_deg": view,
        "overlap": overlap_ratio(sp.points, tp.points, T, tau),
        "plane_share_src": float(ps.mean()), "plane_share_tgt": float(pt.mean()),
        "riga_corr": int(len(inl)), "riga_true": int(inl.sum()), "riga_true_pairs": int(len(np.unique(groups[inl]))),
        "riga_pairs": int(len(np.unique(groups))), "riga_on_plane": int(on_plane.sum()),
        "riga_true_on_plane": int((on_plane & inl).sum()),
        "fpfh_corr": int(len(finl)), "fpfh_true": int(finl.sum()), "fpfh_on_plane": int(fplane.sum()),
        "fpfh_true_on_plane": int((fplane & finl).sum()),
        "preset_ok": common.ok(T, res.transformation), "preset_err": common.errors(T, res.transformation),
        "sc2_riga_ok": common.ok(T, sc2_riga), "sc2_fpfh_ok": common.ok(T, sc2_fpfh), "sc2_both_ok": common.ok(T, sc2_both),
        "verification": res.info.get("verification", {}).get("index"),
        "candidates": len(cands), "right_candidates": right, "node_pair_poses": len(allnp),
        "right_node_pair_ranks": np_right,
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--gaps", type=int, nargs="+", default=list(common.FAR_GAPS))
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--per-gap", type=int, default=3)
    ap.add_argument("--preset", default="outdoor")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    torch.set_num_threads(1)
    warnings.simplefilter("ignore")
    reg = Registrator(a.preset, seed=0)
    rows = []
    for p in common.balm_pairs(a.gaps, a.seeds, a.per_gap):
        d = diagnose(reg, p)
        rows.append(d)
        print(f"{d['pair']:34s} gap {d['gap']:2d} {d['distance_m']:5.1f} m {d['view_deg']:5.1f}° ov {d['overlap']:.2f} "
              f"plane {d['plane_share_src']:.2f}/{d['plane_share_tgt']:.2f} | riga {d['riga_true']:3d}/{d['riga_corr']:3d} "
              f"np {d['riga_true_pairs']:3d}/{d['riga_pairs']:3d} plane {d['riga_true_on_plane']:3d}/{d['riga_on_plane']:3d} | "
              f"fpfh {d['fpfh_true']:3d}/{d['fpfh_corr']:4d} plane {d['fpfh_true_on_plane']:3d}/{d['fpfh_on_plane']:4d} | "
              f"preset {'ok ' if d['preset_ok'] else 'BAD'} sc2 riga/fpfh/both "
              f"{int(d['sc2_riga_ok'])}{int(d['sc2_fpfh_ok'])}{int(d['sc2_both_ok'])} v {d['verification']} | right "
              f"candidates {d['right_candidates']} of {d['candidates']}, right node-pair poses at ranks "
              f"{d['right_node_pair_ranks'][:5]} of {d['node_pair_poses']}", flush=True)
    for k in ("preset_ok", "sc2_riga_ok", "sc2_fpfh_ok", "sc2_both_ok"):
        print(k, sum(r[k] for r in rows), "/", len(rows))
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
