"""Which part of FPFH + SC² makes the difference between the project's `fpfh-sc2` and a careful
user's (independent_fpfh_sc2.py)? Each pair prepared once per preparation, then every
(preparation, match selection, SC²) combination asked for, on the same pairs.

    .venv/bin/python experiments/judge-own-pose/ablate_fpfh_sc2.py --seeds 0 1 2 --json OUT.json

Preparations: ``riga-ds`` (the baseline's: first point per 2.5 cm voxel of the moved cloud, riga's
normals k 30 / 5 cm toward the sensor), ``riga`` (the same without downsampling), ``o3d`` (Open3D
normals, no downsampling), ``o3d-ds`` (Open3D voxel_down_sample first). Selections: ``all`` mutual
matches, or the 2500 with the smallest feature distance (``dist``), best Lowe ratio (``ratio``), a
random 2500 (``rand``). SC²: ``riga`` (riga.registration.sc2 at 10 cm, its defaults: 100 seeds, a
uniform draw of 2500 above the cap), ``paper`` (SC²-PCR's 3DMatch settings, independent_fpfh_sc2.py),
``riga:KEY=V,...`` (riga's SC² with those options; ``num_seeds=-1``: 20 % of the matches, SC²-PCR's).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from independent_fpfh_sc2 import prepare_o3d, prepare_riga, sc2_pcr, sc2_riga  # noqa: E402

PREPS = {"riga-ds": (prepare_riga, True), "riga": (prepare_riga, False), "o3d": (prepare_o3d, False),
         "o3d-ds": (prepare_o3d, True)}


def mutual_all(fs, ft):
    from scipy.spatial import cKDTree

    d, st = cKDTree(ft).query(fs, k=2)
    _, ts = cKDTree(fs).query(ft, k=1)
    rows = np.flatnonzero(ts[st[:, 0]] == np.arange(len(fs)))
    return rows, st[rows, 0], d[rows, 0], d[rows, 1]


def select(si, ti, d1, d2, how, cap, seed):
    if how == "all" or len(si) <= cap:
        return si, ti
    if how == "dist":
        k = np.argsort(d1, kind="stable")[:cap]
    elif how == "ratio":
        k = np.argsort(d1 / np.maximum(d2, 1e-12), kind="stable")[:cap]
    else:
        k = np.random.default_rng(seed).choice(len(si), cap, replace=False)
    k = np.sort(k)
    return si[k], ti[k]


def main(argv=None) -> int:
    from riga.data.threedmatch import pairs_from_json
    from riga.evaluation.metrics import rmse_rms
    from riga.paths import data_root

    p = argparse.ArgumentParser()
    p.add_argument("--seeds", type=int, nargs="+", default=[0])
    p.add_argument("--benchmarks", nargs="+", default=["3DLoMatch"])
    p.add_argument("--combos", nargs="+", default=["riga-ds/all/riga", "riga/all/riga", "o3d/all/riga",
                                                    "riga-ds/dist/riga", "riga/dist/riga", "o3d/dist/riga",
                                                    "o3d/dist/paper", "riga/dist/paper", "riga-ds/all/paper",
                                                    "riga/all/paper", "o3d/ratio/riga", "o3d/rand/riga"])
    p.add_argument("--json")
    p.add_argument("--cache", help="folder for each pair's prepared points and mutual matches (reused)")
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    combos = [c.split("/") for c in args.combos]
    rows = []
    for seed in args.seeds:
        pairs = [q for q in pairs_from_json(data_root(), motions=3, seed=seed)
                 if not str(q.meta.get("kind", "")).startswith("raw") and q.meta["benchmark"] in args.benchmarks]
        for pair in pairs:
            prepared = {}
            rec = {"seed": seed, "pair": pair.name, "benchmark": pair.meta["benchmark"], "rmse": {}, "matches": {}}
            Tg = pair.transform
            for prep, how, sc2 in combos:
                if prep not in prepared:
                    cache = Path(args.cache) / f"{seed}-{pair.name.replace('/', '_')}-{prep}.npz" if args.cache else None
                    if cache is not None and cache.is_file():
                        z = np.load(cache)
                        prepared[prep] = tuple(z[k] for k in ("ps", "pt", "si", "ti", "d1", "d2"))
                    else:
                        fn, ds = PREPS[prep]
                        ps, fs = fn(pair.source.points, pair.source.sensor, 0.025, ds)
                        pt, ft = fn(pair.target.points, pair.target.sensor, 0.025, ds)
                        prepared[prep] = (ps, pt, *mutual_all(fs, ft))
                        if cache is not None:
                            cache.parent.mkdir(parents=True, exist_ok=True)
                            np.savez(cache, **dict(zip(("ps", "pt", "si", "ti", "d1", "d2"), prepared[prep])))
                ps, pt, si, ti, d1, d2 = prepared[prep]
                a, b = select(si, ti, d1, d2, how, 2500, seed)
                if sc2 == "paper":
                    T = sc2_pcr(ps[a], pt[b])
                elif sc2 == "riga":
                    T = sc2_riga(ps[a], pt[b], seed)
                else:  # riga's SC² with options, e.g. riga:num_seeds=500,refine_iterations=20
                    from riga.registration.sc2 import sc2_consensus

                    kw = {k: int(v) for k, v in (x.split("=") for x in sc2.split(":", 1)[1].split(","))}
                    if kw.get("num_seeds") == -1:  # SC²-PCR's rule: 20 % of the matches
                        kw["num_seeds"] = max(1, int(0.2 * min(len(a), kw.get("max_correspondences", 2500))))
                    T = sc2_consensus(ps[a], pt[b], inlier_threshold=0.1, seed=seed, **kw).transformation
                key = f"{prep}/{how}/{sc2}"
                rec["rmse"][key] = rmse_rms(pair.source.points, Tg, T)
                rec["matches"][key] = int(len(a))
            rows.append(rec)
            print(seed, pair.name, {k: round(v, 3) for k, v in rec["rmse"].items()}, file=sys.stderr, flush=True)
    print("| combination | " + " | ".join(f"seed {s}" for s in args.seeds) + " | pooled |")
    print("|---|" + "---:|" * (len(args.seeds) + 1))
    for prep, how, sc2 in combos:
        key = f"{prep}/{how}/{sc2}"
        per = [sum(r["rmse"][key] < 0.2 for r in rows if r["seed"] == s) for s in args.seeds]
        n = [sum(1 for r in rows if r["seed"] == s) for s in args.seeds]
        print(f"| {key} | " + " | ".join(f"{a}/{b}" for a, b in zip(per, n)) + f" | {sum(per)}/{sum(n)} |")
    if args.json:
        Path(args.json).write_text(json.dumps({"combos": args.combos, "pairs": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
