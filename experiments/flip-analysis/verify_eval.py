"""Registration with and without the verification stage, emulated on the cached pairs.

    OMP_NUM_THREADS=1 nice -n 5 .venv/bin/python experiments/flip-analysis/verify_eval.py objects
    OMP_NUM_THREADS=1 nice -n 5 .venv/bin/python experiments/flip-analysis/verify_eval.py lidar

Candidates per pair, in this order: the preset's pose (0), SC²'s best distinct seed
hypotheses (sc2_hypotheses, top --sc2-top; the preset's own estimator for objects, SC² on
the same correspondences and node-pair groups for the RANSAC LiDAR preset), the best
--local-top node-pair poses (local_hypotheses), then the three flips of the preset's pose.
Every score of every candidate comes from one score_candidates call with the true pose
appended as an oracle candidate, so the table can say where each score ranks the truth;
the selection itself never sees the oracle. Threshold τ = the preset's inlier threshold.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402
from questions import load  # noqa: E402

from riga.model.config import RigaConfig  # noqa: E402
from riga.registration.estimators import local_hypotheses  # noqa: E402
from riga.registration.verify import (SCORES, HypothesisScore, VerifyOptions, flip_candidates,  # noqa: E402
                                      rank_value, sc2_hypotheses, score_candidates)


def candidates(rec: dict, cfg: RigaConfig, sc2_top: int, local_top: int, flips=(180.0,),
               search: int = 9) -> tuple[list, list[str]]:
    e = cfg.estimator
    cs, ct, g, conf = rec["corr_src"], rec["corr_tgt"], rec["groups"], rec["confidence"]
    T0 = rec["T_est"]
    out, tags = [T0], ["preset"]
    if sc2_top > 0:
        hy = sc2_hypotheses(cs, ct, conf, inlier_threshold=e.sc2_threshold or e.inlier_threshold,
                            num_seeds=e.sc2_seeds, k1=e.sc2_k1, k2=e.sc2_k2,
                            max_correspondences=e.sc2_max_correspondences,
                            refine_iterations=e.lgr_refine_iterations, groups=g, top=sc2_top)
        out += list(hy.transformations)
        tags += [f"sc2-{i}" for i in range(len(hy.transformations))]
    if local_top > 0:
        loc = local_hypotheses(cs, ct, g, conf, e.lgr_inlier_threshold, local_top, e.lgr_min_correspondences)
        out += loc
        tags += [f"local-{i}" for i in range(len(loc))]
    if flips:
        out += flip_candidates(T0, rec["src_points"], rec["tgt_points"], 2.0 * e.inlier_threshold, search,
                               angles_deg=flips)
        tags += [f"flip-{k}-{a:g}" for k in range(3) for a in flips]
    return out, tags


def choose(scores: list[HypothesisScore], score: str, margin: float, w: float) -> int:
    v = [rank_value(s, score, w) for s in scores]
    best = min(range(len(scores)), key=lambda i: (-v[i], scores[i].rmse, i))
    return 0 if best != 0 and v[best] <= v[0] + margin else best


def evaluate(rec: dict, cfg: RigaConfig, kind: str, opts: VerifyOptions, args) -> dict:
    t0 = time.perf_counter()
    cands, tags = candidates(rec, cfg, args.sc2_top, args.local_top, tuple(args.flip_angles), opts.flip_search)
    t_cand = time.perf_counter() - t0
    t0 = time.perf_counter()
    sc = score_candidates(cands + [rec["T_gt"]], rec["src_points"], rec["src_normals"], rec["src_sensor"],
                          rec["tgt_points"], rec["tgt_normals"], rec["tgt_sensor"], opts)
    # the candidates' time plus the scoring's, the oracle's share of the scoring left out
    seconds = t_cand + (time.perf_counter() - t0) * len(cands) / (len(cands) + 1)
    real, oracle = sc[:-1], sc[-1]
    rre, rte = common.errors(rec["T_gt"], rec["T_est"])
    out = dict(name=str(rec["name"]), rre=rre, rte=rte, ok=common.success(kind, rre, rte), seconds=seconds,
               n=len(cands), tags=tags,
               cand=[dict(zip(("rre", "rte"), common.errors(rec["T_gt"], s.transformation))) | dict(
                   fitness=s.fitness, rmse=s.rmse, normals=s.normal_agreement, free=s.free_space) for s in sc])
    for score in SCORES:
        k = choose(real, score, opts.keep_margin, opts.free_space_weight)
        T = rec["T_est"] if k == 0 else real[k].transformation
        a, b = common.errors(rec["T_gt"], T)
        v = np.array([rank_value(s, score, opts.free_space_weight) for s in sc])
        out[score] = dict(index=k, tag=tags[k], rre=a, rte=b, ok=common.success(kind, a, b),
                          oracle_rank=int((v[:-1] > v[-1]).sum()),  # candidates scored above the truth
                          true_rank=min([int((v[:-1] > v[i]).sum()) for i in range(len(real))
                                         if common.success(kind, *common.errors(rec["T_gt"], real[i].transformation))]
                                        or [-1]))
    out["any_true"] = any(common.success(kind, c["rre"], c["rte"]) for c in out["cand"][:-1])
    out["oracle"] = dict(fitness=oracle.fitness, normals=oracle.normal_agreement, free=oracle.free_space)
    return out


def summary(rows: list[dict], kind: str) -> str:
    n = len(rows)
    fail = [r for r in rows if not r["ok"]]
    good = [r for r in rows if r["ok"]]
    lines = [f"{n} pairs: preset {len(good)} / {n} succeed, mean RRE {np.mean([r['rre'] for r in rows]):.2f}°; "
             f"a true candidate (after its ICP) on {sum(r['any_true'] for r in fail)} of the {len(fail)} failing; "
             f"verification {np.mean([r['seconds'] for r in rows]):.3f} s a pair (mean, {rows[0]['n']}+ candidates)",
             "",
             "| score | succeed with verification | fixed (of failing) | broken (of succeeding) | mean RRE ° | "
             "median RRE ° | truth ranked first: failing / succeeding | a true candidate ranked first: failing |",
             "|---|---|---|---|---|---|---|---|"]
    for s in SCORES:
        ok = sum(r[s]["ok"] for r in rows)
        fixed = sum(r[s]["ok"] for r in fail)
        broken = sum(not r[s]["ok"] for r in good)
        lines.append(f"| {s} | {ok} / {n} ({100 * ok / n:.1f} %) | {fixed} / {len(fail)} | {broken} / {len(good)} | "
                     f"{np.mean([r[s]['rre'] for r in rows]):.2f} | {np.median([r[s]['rre'] for r in rows]):.2f} | "
                     f"{sum(r[s]['oracle_rank'] == 0 for r in fail)} / {sum(r[s]['oracle_rank'] == 0 for r in good)} | "
                     f"{sum(r[s]['true_rank'] == 0 for r in fail)} / {sum(r['any_true'] for r in fail)} |")
    return "\n".join(lines)


def per_pair(rows: list[dict]) -> str:
    lines = ["| pair | preset RRE °, RTE | truth after ICP: fitness, normals, free space | preset's pose: fitness, "
             "normals, free space | `visibility` keeps (RRE °, RTE) | `fitness` keeps | `normals` keeps |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["ok"] and r["visibility"]["index"] == 0:
            continue
        o, c0 = r["oracle"], r["cand"][0]
        pick = {s: f"{r[s]['tag']} ({r[s]['rre']:.1f}, {r[s]['rte']:.2f})" for s in ("visibility", "fitness", "normals")}
        lines.append(f"| {r['name']}{'' if not r['ok'] else ' (preset right)'} | {r['rre']:.1f}, {r['rte']:.2f} | "
                     f"{o['fitness']:.3f}, {o['normals']:.3f}, {o['free']:.3f} | {c0['fitness']:.3f}, "
                     f"{c0['normals']:.3f}, {c0['free']:.3f} | {pick['visibility']} | {pick['fitness']} | "
                     f"{pick['normals']} |")
    return "\n".join(lines)


def per_seed(rows: list[dict], kind: str) -> str:
    lines = ["| seed | pairs | preset: success, mean RRE ° | verified (`visibility`): success, mean RRE °, median RRE ° |",
             "|---|---|---|---|"]
    seeds = sorted({r["name"].split("-")[1] for r in rows})
    for sd in seeds + ["all"]:
        sel = [r for r in rows if sd == "all" or r["name"].split("-")[1] == sd]
        n = len(sel)
        a, b = sum(r["ok"] for r in sel), sum(r["visibility"]["ok"] for r in sel)
        lines.append(f"| {sd} | {n} | {a} ({100 * a / n:.1f} %), {np.mean([r['rre'] for r in sel]):.2f} | "
                     f"{b} ({100 * b / n:.1f} %), {np.mean([r['visibility']['rre'] for r in sel]):.2f}, "
                     f"{np.median([r['visibility']['rre'] for r in sel]):.2f} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("kind", choices=["objects", "lidar"])
    ap.add_argument("--sc2-top", type=int, default=5)
    ap.add_argument("--local-top", type=int, default=10)
    ap.add_argument("--flip-angles", type=float, nargs="*", default=[180.0], help="none: no flips")
    ap.add_argument("--margin", type=float, default=1.0, help="free-space margin, in τ")
    ap.add_argument("--weight", type=float, default=2.0, help="free-space weight")
    ap.add_argument("--angle", type=float, default=45.0)
    ap.add_argument("--keep-margin", type=float, default=0.0)
    ap.add_argument("--max-points", type=int, default=1000)
    ap.add_argument("--icp-iterations", type=int, default=10)
    ap.add_argument("--flip-search", type=int, default=9)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--pairs", nargs="*", help="only these pair names")
    a = ap.parse_args()
    torch.set_num_threads(1)  # as timing.py: on this shared 2-core machine more threads only spin
    recs = load(a.kind)
    if a.pairs:
        recs = [r for r in recs if str(r["name"]) in a.pairs]
    cfg = RigaConfig.preset(str(recs[0]["preset"]))
    opts = VerifyOptions(threshold=cfg.estimator.inlier_threshold, free_space_margin=a.margin,
                         free_space_weight=a.weight,
                         normal_angle_deg=a.angle, keep_margin=a.keep_margin, max_points=a.max_points,
                         icp_iterations=a.icp_iterations, flip_search=a.flip_search)
    kind = "object" if a.kind == "objects" else "lidar"
    rows = []
    for rec in recs:
        rows.append(evaluate(rec, cfg, kind, opts, a))
        r = rows[-1]
        print(f"{r['name']:34s} preset {r['rre']:6.1f}° {r['rte']:6.2f} | " + " ".join(
            f"{s[:4]} {r[s]['rre']:6.1f}°" for s in SCORES) + f" | {r['seconds']:.2f} s", flush=True)
    print()
    print(summary(rows, kind))
    print()
    print(per_seed(rows, kind))
    print()
    print(per_pair(rows))
    if a.json:
        a.json.write_text(json.dumps(dict(options=vars(opts), args={k: str(v) for k, v in vars(a).items()},
                                          rows=rows), indent=1, default=float))


if __name__ == "__main__":
    main()
