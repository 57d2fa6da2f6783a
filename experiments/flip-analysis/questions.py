"""The issue's three questions, per failing pair, from the cache collect.py wrote.

    .venv/bin/python experiments/flip-analysis/questions.py objects [--all]
    .venv/bin/python experiments/flip-analysis/questions.py lidar [--all]

Q1, support: correspondences within the estimator's inlier threshold τ of the true pose and of
the chosen pose; node pairs whose two node points lie within one node spacing under each
pose; node pairs with at least one inlier correspondence (what grouped SC² counts first).
Q2, is the truth among the hypotheses: every SC² seed hypothesis (sc2_hypotheses, refined as
SC² refines its winner; SC² on the same correspondences and groups as the preset's when the
preset runs RANSAC) and every node-pair pose (local_hypotheses); the one nearest the truth
(smallest RRE among those within the success rule's translation, else smallest RRE), its
errors and whether it is a success.
Q3, is it thrown away: that hypothesis's rank in the estimator's own order (0 = chosen).
Prints a markdown table; --all also prints the succeeding pairs.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402

from riga.geometry.overlap import correspondence_inliers  # noqa: E402
from riga.geometry.se3 import transform_points  # noqa: E402
from riga.model.config import RigaConfig  # noqa: E402
from riga.registration.estimators import local_hypotheses, refine_icp  # noqa: E402
from riga.registration.verify import sc2_hypotheses  # noqa: E402


LIMIT = 30  # hypotheses refined by ICP per estimator, best first


def load(kind: str) -> list[dict]:
    d = common.CACHE / ("objects" if kind == "objects" else "lidar")
    return [dict(np.load(f, allow_pickle=False)) for f in sorted(d.glob("*.npz"))]


def nearest(T_gt, poses, kind):
    """(rank, rre, rte) of the pose nearest the truth: smallest RRE among those that pass the
    translation rule, else the smallest RRE overall."""
    if len(poses) == 0:
        return -1, float("nan"), float("nan")
    e = np.array([common.errors(T_gt, T) for T in poses])
    ok = e[:, 1] < (2.0 if kind == "lidar" else 0.1)
    pool = np.flatnonzero(ok) if ok.any() else np.arange(len(e))
    i = int(pool[np.argmin(e[pool, 0])])
    return i, float(e[i, 0]), float(e[i, 1])


def refined_success(rec: dict, cfg: RigaConfig, kind: str, poses, limit: int = 50) -> list[bool]:
    """Whether the preset's ICP (its thresholds and iterations, on 2000 evenly spaced source
    points as Icp refines its candidates) takes each of the first ``limit`` poses to a success."""
    e = cfg.estimator
    sp, tp, tn = rec["src_points"], rec["tgt_points"], rec["tgt_normals"]
    rows = np.unique(np.linspace(0, len(sp) - 1, min(len(sp), 2000)).round().astype(np.int64))
    thr = e.icp_thresholds(cfg.sampling.voxel_size)
    out = []
    for T in list(poses)[:limit]:
        Ti = refine_icp(sp[rows], tp, tn, T, thr, e.icp_iterations)
        out.append(common.success(kind, *common.errors(rec["T_gt"], Ti)))
    return out


def first_true(flags: list[bool]) -> int:
    return flags.index(True) if any(flags) else -1


def analyse(rec: dict, cfg: RigaConfig, kind: str) -> dict:
    e = cfg.estimator
    tau = e.inlier_threshold
    T_gt, T_est = rec["T_gt"], rec["T_est"]
    cs, ct, groups, conf = rec["corr_src"], rec["corr_tgt"], rec["groups"], rec["confidence"]
    rre, rte = common.errors(T_gt, T_est)
    out = dict(name=str(rec["name"]), rre=rre, rte=rte, ok=common.success(kind, rre, rte), C=len(cs),
               P=len(rec["node_src"]))
    # Q1
    ns, nt = rec["node_src"], rec["node_tgt"]
    uniq = np.unique(ns, axis=0)
    spacing = float(np.median(cKDTree(uniq).query(uniq, k=2)[0][:, 1]))
    for tag, T in (("gt", T_gt), ("est", T_est)):
        inl = correspondence_inliers(T, cs, ct, tau)
        out[f"corr_{tag}"] = int(inl.sum())
        out[f"node_{tag}"] = int((np.linalg.norm(transform_points(T, ns) - nt, axis=1) < spacing).sum())
        out[f"group_{tag}"] = int(len(np.unique(groups[inl])))
    out["node_spacing"] = spacing
    # Q2 / Q3: SC²'s seeds, in SC²'s order
    th = e.sc2_threshold or tau
    hy = sc2_hypotheses(cs, ct, conf, inlier_threshold=th, num_seeds=e.sc2_seeds, k1=e.sc2_k1, k2=e.sc2_k2,
                        max_correspondences=e.sc2_max_correspondences, refine_iterations=e.lgr_refine_iterations,
                        groups=groups if (e.sc2_distinct_groups or e.method != "sc2") else None, top=10**6, distinct=0)
    r, a, b = nearest(T_gt, hy.transformations, kind)
    icp_ok = refined_success(rec, cfg, kind, hy.transformations, limit=LIMIT)
    out.update(sc2_n=len(hy.transformations), sc2_rank=r, sc2_rre=a, sc2_rte=b, sc2_ok=common.success(kind, a, b),
               sc2_top_rre=common.errors(T_gt, hy.transformations[0])[0], sc2_icp_true=int(sum(icp_ok)),
               sc2_icp_rank=first_true(icp_ok))
    # node-pair poses, by their inliers (the order Icp's icp_hypotheses takes the best of)
    loc = local_hypotheses(cs, ct, groups, conf, e.lgr_inlier_threshold if e.method == "ransac" else tau, top=10**6,
                           min_correspondences=e.lgr_min_correspondences)
    r, a, b = nearest(T_gt, loc, kind)
    icp_ok = refined_success(rec, cfg, kind, loc, limit=LIMIT)
    out.update(loc_n=len(loc), loc_rank=r, loc_rre=a, loc_rte=b, loc_ok=common.success(kind, a, b),
               loc_icp_true=int(sum(icp_ok)), loc_icp_rank=first_true(icp_ok))
    return out


def table(rows: list[dict], kind: str) -> str:
    head = ("| pair | RRE ° | RTE | corr. inliers true / chosen | node pairs true / chosen | node pairs w/ inlier "
            "true / chosen | SC² hyps | nearest SC² hyp: RRE °, RTE, rank | top-30 SC² hyps true after ICP (first rank) "
            "| node-pair hyps | nearest node-pair hyp: RRE °, RTE, rank | top-30 node-pair hyps true after ICP "
            "(first rank) |")
    lines = [head, "|" + "---|" * 12]
    for o in rows:
        lines.append(
            f"| {o['name']} | {o['rre']:.1f} | {o['rte']:.2f} | {o['corr_gt']} / {o['corr_est']} | "
            f"{o['node_gt']} / {o['node_est']} | {o['group_gt']} / {o['group_est']} | {o['sc2_n']} | "
            f"{o['sc2_rre']:.1f}, {o['sc2_rte']:.2f}, {o['sc2_rank']} | {o['sc2_icp_true']} ({o['sc2_icp_rank']}) | "
            f"{o['loc_n']} | {o['loc_rre']:.1f}, {o['loc_rte']:.2f}, {o['loc_rank']} | "
            f"{o['loc_icp_true']} ({o['loc_icp_rank']}) |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("kind", choices=["objects", "lidar"])
    ap.add_argument("--all", action="store_true")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    recs = load(a.kind)
    cfg = RigaConfig.preset(str(recs[0]["preset"]))
    rows = [analyse(r, cfg, a.kind) for r in recs]
    fail = [o for o in rows if not o["ok"]]
    print(f"{len(rows)} pairs, {len(fail)} fail\n")
    print(table(fail, a.kind))
    good = [o for o in rows if o["ok"]]
    if a.all:
        print("\nsucceeding pairs\n")
        print(table(good, a.kind))
    for name, sel in (("failing", fail), ("succeeding", good)):
        if not sel:
            continue
        n = len(sel)
        more = sum(o["corr_est"] >= o["corr_gt"] for o in sel)
        print(f"\n{name} ({n}): chosen pose has >= the true pose's correspondence inliers on {more}; "
              f"node pairs (spacing rule) chosen >= true on {sum(o['node_est'] >= o['node_gt'] for o in sel)}; "
              f"grouped count chosen >= true on {sum(o['group_est'] >= o['group_gt'] for o in sel)}; "
              f"an SC² hypothesis that ICP takes to the truth on {sum(o['sc2_icp_true'] > 0 for o in sel)} "
              f"(at rank 0 on {sum(o['sc2_icp_rank'] == 0 for o in sel)}, within the top 5 on "
              f"{sum(0 <= o['sc2_icp_rank'] < 5 for o in sel)}); a node-pair hypothesis that does on "
              f"{sum(o['loc_icp_true'] > 0 for o in sel)} (within the top 5 on "
              f"{sum(0 <= o['loc_icp_rank'] < 5 for o in sel)})")
    if a.json:
        a.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
