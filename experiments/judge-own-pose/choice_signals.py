"""The choice between RIGA's pose and FPFH's second pose, measured: per pair, both candidate poses,
whether each registers (ground truth), and the signals a rule could choose by.

    .venv/bin/python experiments/judge-own-pose/choice_signals.py --data posed-fragments --seeds 0 1 2 \
        --n 60 --json runs/judge/tune-fragments.json
    .venv/bin/python experiments/judge-own-pose/choice_signals.py --data real-scans --seeds 0 1 2 \
        --json runs/judge/eval-real-s012.json          # evaluation only: run once, after the rule is written

Each pair is registered once by the shipped ``indoor`` pipeline (SC² + ICP, the arbiter, the second
pose below 50 RIGA inliers), Registrator seed = the data seed as in ``riga benchmark``. Where the
second pose was estimated, each candidate pose T ∈ {riga, fpfh} gets, on the prepared clouds (2.5 cm,
normals toward the sensors):

* ``support``: the policy's inlier counts of each pose on each correspondence set;
* ``fit@r``: the fraction of source points with a target point within r (r = 2.5, 5, 10 cm), and the
  same target → source (``rfit@r``);
* ``nfit@r``: like ``fit@r``, counting only points whose moved normal agrees with the nearest target
  normal within 30° (oriented normals: a wall laid on a floor, or a surface seen from behind, fails);
* ``p2pl``: the RMS point-to-plane distance over the source points with a target point within 5 cm.

Records go to ``--json``; rules are compared by choose_rule.py.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

RADII = (0.025, 0.05, 0.1)
COS_NORMAL = np.cos(np.radians(30.0))


def pose_signals(T: np.ndarray, sp, tp, tree_t, tree_s) -> dict:
    """Signals of one (4, 4) pose on prepared clouds sp -> tp (points, normals) with KD-trees."""
    from riga.geometry.se3 import rotate_vectors, transform_points

    moved = transform_points(T, sp.points)
    d, j = tree_t.query(moved, k=1, distance_upper_bound=max(RADII))
    ok = np.isfinite(d)
    jj = np.where(ok, j, 0)
    agree = np.einsum("ij,ij->i", rotate_vectors(T[:3, :3], sp.normals), tp.normals[jj]) > COS_NORMAL
    back = transform_points(np.linalg.inv(T), tp.points)
    db, _ = tree_s.query(back, k=1, distance_upper_bound=max(RADII))
    out = {}
    for r in RADII:
        near = ok & (d < r)
        out[f"fit@{r:g}"] = float(near.mean())
        out[f"nfit@{r:g}"] = float((near & agree).mean())
        out[f"rfit@{r:g}"] = float((np.isfinite(db) & (db < r)).mean())
    near = ok & (d < 0.05)
    if near.any():
        res = np.einsum("ij,ij->i", moved[near] - tp.points[jj[near]], tp.normals[jj[near]])
        out["p2pl"] = float(np.sqrt(np.mean(res * res)))
    else:
        out["p2pl"] = None
    return out


def pairs_of(data: str, seed: int, n: int, split: str = "val", stride: int = 5, overlap=(0.1, 1.0)):
    from riga.paths import data_root

    if data == "real-scans":
        from riga.data.threedmatch import pairs_from_json

        return [p for p in pairs_from_json(data_root(), motions=3, seed=seed)
                if not str(p.meta.get("kind", "")).startswith("raw")]
    if data == "posed-fragments":
        from riga.data.posed_fragments import PosedFragmentPairs

        ds = PosedFragmentPairs(split=split, stride=stride, overlap_range=tuple(overlap), n=n, seed=seed)
        return [ds[i] for i in range(len(ds))]
    if data == "posed-frames":
        sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # experiments/: the lab package
        from lab.posed_frames import PosedFramePairs

        ds = PosedFramePairs(n=n, seed=seed)
        return [ds[i] for i in range(len(ds))]
    raise SystemExit(f"unknown data {data!r}")


def main(argv=None) -> int:
    from scipy.spatial import cKDTree

    from riga.evaluation.metrics import rmse_rms
    from riga.pipeline import Registrator

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", choices=("real-scans", "posed-fragments", "posed-frames"), required=True)
    p.add_argument("--seeds", type=int, nargs="+", default=[0])
    p.add_argument("--n", type=int, default=60, help="pairs per seed (posed data)")
    p.add_argument("--preset", default="indoor")
    p.add_argument("--split", default="val", help="posed-fragments: val (the held-out walk) or train")
    p.add_argument("--stride", type=int, default=5, help="posed-fragments: frames between fragment starts")
    p.add_argument("--overlap", type=float, nargs=2, default=(0.1, 1.0), help="posed-fragments: overlap range")
    p.add_argument("--json", required=True)
    args = p.parse_args(argv)
    warnings.simplefilter("ignore")
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    records = []
    for seed in args.seeds:
        reg = Registrator(args.preset, seed=seed)
        for pair in pairs_of(args.data, seed, args.n, args.split, args.stride, args.overlap):
            t = time.perf_counter()
            res = reg.register(pair.source, pair.target)
            Tg = pair.transform
            data = args.data if args.data != "posed-fragments" or args.split == "val" else f"posed-fragments-{args.split}"
            rec = {"data": data, "seed": seed, "pair": pair.name,
                   "benchmark": (pair.meta or {}).get("benchmark"), "overlap": pair.overlap,
                   "final_rmse": rmse_rms(pair.source.points, Tg, res.transformation),
                   "num_inliers": res.num_inliers, "seconds": time.perf_counter() - t}
            info = res.info.get("fpfh_pose") or {}
            rec["estimated"] = bool(info.get("estimated"))
            if rec["estimated"]:
                sp, tp = res.prepared
                tree_t, tree_s = cKDTree(tp.points), cKDTree(sp.points)
                rec.update(chosen=bool(info["chosen"]), apart_m=info["apart_m"], support=info["support"],
                           riga_inliers=info["riga_inliers"])
                for name, key in (("riga", "riga_transformation"), ("fpfh", "transformation")):
                    T = np.asarray(info[key])
                    rec[name] = {"rmse": rmse_rms(pair.source.points, Tg, T), **pose_signals(T, sp, tp, tree_t, tree_s)}
            records.append(rec)
            print(f"{args.data} seed {seed} {pair.name}: final {rec['final_rmse']:.3f}"
                  + (f" riga {rec['riga']['rmse']:.3f} fpfh {rec['fpfh']['rmse']:.3f} chosen {rec['chosen']}"
                     if rec["estimated"] else " (no second pose)"), file=sys.stderr, flush=True)
            out.write_text(json.dumps({"args": vars(args), "records": records}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
