"""A careful user's FPFH + SC², written apart from riga's baseline (throwaway; not in src/).

    .venv/bin/python experiments/judge-own-pose/independent_fpfh_sc2.py --seeds 0 1 2 [--json OUT.json]
        [--prep o3d|riga] [--cap 2500] [--keep distance|ratio|random] [--sc2 paper|riga]

What a user does with Open3D and the SC²-PCR paper/code at hand:

* each cloud as given (the 3DMatch fragments are already at 2.5 cm) or Open3D's voxel_down_sample;
* Open3D normals (hybrid radius 5 cm, 30 nn), oriented toward the sensor
  (``orient_normals_towards_camera_location``);
* Open3D FPFH at 2.5 cm voxels: radius 12.5 cm, 100 nn;
* mutual nearest neighbours in FPFH space, at most ``--cap`` kept (the ones with the smallest feature
  distance by default);
* SC²-PCR at 10 cm as its authors run it on 3DMatch: seeds = 20 % of the matches after NMS at 10 cm,
  SC² counted at the tight threshold d/2, k1 = 30, k2 = 20, hypotheses ranked by inliers over all
  matches, 20 rounds of re-weighted Procrustes on the winner's inliers;
* no ICP.

The pairs are those of ``riga benchmark --suite real-scans --motions 3 --seed S`` (voxelised pairs of
pairs.json, 3 independent motions each, rotated only), scored by the benchmark's criterion (RMSE₁ over
the source points < 0.2 m). ``--prep riga`` / ``--sc2 riga`` swap in the project's preparation /
SC² to find which part makes the difference.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np
import torch


# ------------------------------------------------------------------------ preparation


def prepare_o3d(points: np.ndarray, sensor: np.ndarray, voxel: float, downsample: bool):
    import open3d as o3d

    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    if downsample:
        pc = pc.voxel_down_sample(voxel)
    pc.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2 * voxel, max_nn=30))
    pc.orient_normals_towards_camera_location(np.asarray(sensor, dtype=np.float64))
    f = o3d.pipelines.registration.compute_fpfh_feature(
        pc, o3d.geometry.KDTreeSearchParamHybrid(radius=5 * voxel, max_nn=100))
    return np.asarray(pc.points), np.asarray(f.data).T.copy()


def prepare_riga(points: np.ndarray, sensor: np.ndarray, voxel: float, downsample: bool):
    """The project's baseline preparation (riga.evaluation.baselines._fpfh)."""
    from riga.geometry.fpfh import fpfh_features
    from riga.geometry.normals import estimate_normals, orient_normals
    from riga.geometry.sampling import voxel_downsample

    pts = points[voxel_downsample(points, voxel)] if downsample else points
    nrm = orient_normals(pts, estimate_normals(pts, k=30, radius=2 * voxel), "sensor", sensor)
    return pts, fpfh_features(pts, nrm, voxel)


def mutual(fs: np.ndarray, ft: np.ndarray, cap: int, keep: str, seed: int):
    """Mutual nearest neighbours in feature space; at most ``cap`` kept by ``keep``."""
    from scipy.spatial import cKDTree

    d, st = cKDTree(ft).query(fs, k=2)
    _, ts = cKDTree(fs).query(ft, k=1)
    rows = np.flatnonzero(ts[st[:, 0]] == np.arange(len(fs)))
    si, ti, d1, d2 = rows, st[rows, 0], d[rows, 0], d[rows, 1]
    if cap and len(si) > cap:
        if keep == "distance":
            k = np.argsort(d1, kind="stable")[:cap]
        elif keep == "ratio":
            k = np.argsort(d1 / np.maximum(d2, 1e-12), kind="stable")[:cap]
        else:
            k = np.random.default_rng(seed).choice(len(si), cap, replace=False)
        k = np.sort(k)
        si, ti = si[k], ti[k]
    return si, ti


# ------------------------------------------------------------------------ SC²-PCR


def _procrustes(A: torch.Tensor, B: torch.Tensor, w: torch.Tensor | None = None) -> torch.Tensor:
    """(..., N, 3) x2, weights (..., N) -> (..., 4, 4) least-squares rigid A -> B."""
    if w is None:
        w = torch.ones(A.shape[:-1], dtype=A.dtype)
    w = w / (w.sum(-1, keepdim=True) + 1e-6)
    ca, cb = (w[..., None] * A).sum(-2), (w[..., None] * B).sum(-2)
    H = ((A - ca[..., None, :]) * w[..., None]).transpose(-1, -2) @ (B - cb[..., None, :])
    U, _, Vh = torch.linalg.svd(H)
    V = Vh.transpose(-1, -2)
    s = torch.sign(torch.det(V @ U.transpose(-1, -2)))
    s = torch.where(s == 0, torch.ones_like(s), s)
    D = torch.diag_embed(torch.stack([torch.ones_like(s), torch.ones_like(s), s], -1))
    R = V @ D @ U.transpose(-1, -2)
    t = cb - (R @ ca[..., None])[..., 0]
    T = torch.zeros(*R.shape[:-2], 4, 4, dtype=A.dtype)
    T[..., :3, :3], T[..., :3, 3], T[..., 3, 3] = R, t, 1
    return T


def _power(M: torch.Tensor, iterations: int = 10) -> torch.Tensor:
    v = torch.ones(*M.shape[:-1], 1, dtype=M.dtype)
    for _ in range(iterations):
        v = M @ v
        v = v / (v.norm(dim=-2, keepdim=True) + 1e-6)
    return v[..., 0]


def sc2_pcr(src: np.ndarray, tgt: np.ndarray, d_thre: float = 0.1, ratio: float = 0.2, k1: int = 30,
            k2: int = 20, nms: float = 0.1, refine: int = 20, max_points: int = 8000) -> np.ndarray:
    """SC²-PCR (Chen et al. 2022) as its 3DMatch configuration runs it -> (4, 4)."""
    s = torch.as_tensor(src[:max_points], dtype=torch.float32)
    q = torch.as_tensor(tgt[:max_points], dtype=torch.float32)
    C = len(s)
    ds, dq = torch.cdist(s, s), torch.cdist(q, q)
    cross = (ds - dq).abs()
    soft = (1 - cross ** 2 / d_thre ** 2).clamp(min=0)
    hard = (cross < d_thre).float()
    score = _power(soft)
    local_max = ((score[:, None] >= score[None, :]) | (ds >= nms)).all(1).float()  # NMS
    seeds = torch.argsort(score * local_max, descending=True)[: max(1, int(C * ratio))]
    tight = (cross < d_thre / 2).float()
    sc2 = (tight[seeds] @ tight) * hard[seeds]  # (S, C)
    knn = torch.argsort(sc2, dim=1, descending=True)[:, :k1]  # (S, k1)
    S1, Q1 = s[knn], q[knn]  # (S, k1, 3)
    c1 = (torch.cdist(S1, S1) - torch.cdist(Q1, Q1)).abs()
    h1 = (c1 < d_thre).float()
    local = h1[:, :1] @ h1  # (S, 1, k1): the seed's row of the local SC²
    fine = torch.argsort(local[:, 0], dim=1, descending=True)[:, :k2]  # (S, k2)
    S2 = torch.gather(S1, 1, fine[..., None].expand(-1, -1, 3))
    Q2 = torch.gather(Q1, 1, fine[..., None].expand(-1, -1, 3))
    c2 = (torch.cdist(S2, S2) - torch.cdist(Q2, Q2)).abs()
    M = (1 - c2 ** 2 / d_thre ** 2).clamp(min=0)
    M[:, torch.arange(k2), torch.arange(k2)] = 0
    w = _power(M)
    w = w / (w.sum(-1, keepdim=True) + 1e-6)
    Ts = _procrustes(S2.double(), Q2.double(), w.double())  # (S, 4, 4)
    sd, qd = s.double(), q.double()
    pred = torch.einsum("sij,cj->sci", Ts[:, :3, :3], sd) + Ts[:, None, :3, 3]
    fit = ((pred - qd[None]).norm(dim=-1) < d_thre).sum(1)
    T = Ts[int(fit.argmax())]
    prev = -1
    for _ in range(refine):
        r = ((sd @ T[:3, :3].T + T[:3, 3]) - qd).norm(dim=-1)
        inl = r < d_thre
        n = int(inl.sum())
        if n == prev or n < 3:
            break
        prev = n
        T = _procrustes(sd[inl], qd[inl], 1 / (1 + (r[inl] / d_thre) ** 2))
    return T.numpy()


def sc2_riga(src: np.ndarray, tgt: np.ndarray, seed: int) -> np.ndarray:
    from riga.registration.sc2 import sc2_consensus

    return sc2_consensus(src, tgt, inlier_threshold=0.1, seed=seed).transformation


# ------------------------------------------------------------------------ the run


def register(pair, args, seed: int) -> tuple[np.ndarray, dict]:
    prep = prepare_o3d if args.prep == "o3d" else prepare_riga
    t0 = time.perf_counter()
    ps, fs = prep(pair.source.points, pair.source.sensor, args.voxel, args.downsample)
    pt, ft = prep(pair.target.points, pair.target.sensor, args.voxel, args.downsample)
    si, ti = mutual(fs, ft, args.cap, args.keep, seed)
    if len(si) < 3:
        return np.eye(4), {"matches": len(si)}
    T = sc2_pcr(ps[si], pt[ti]) if args.sc2 == "paper" else sc2_riga(ps[si], pt[ti], seed)
    Tg = pair.transform
    ir = float(np.mean(np.linalg.norm(ps[si] @ Tg[:3, :3].T + Tg[:3, 3] - pt[ti], axis=1) < 0.1))
    return T, {"matches": int(len(si)), "points": [len(ps), len(pt)], "ir": ir, "s": time.perf_counter() - t0}


def main(argv=None) -> int:
    from riga.data.threedmatch import pairs_from_json
    from riga.evaluation.metrics import relative_rotation_error, relative_translation_error, rmse_rms
    from riga.paths import data_root

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--motions", type=int, default=3)
    p.add_argument("--voxel", type=float, default=0.025)
    p.add_argument("--downsample", action="store_true", help="voxel-downsample each (moved) cloud first")
    p.add_argument("--prep", choices=("o3d", "riga"), default="o3d")
    p.add_argument("--cap", type=int, default=2500, help="most mutual matches kept (0: all)")
    p.add_argument("--keep", choices=("distance", "ratio", "random"), default="distance")
    p.add_argument("--sc2", choices=("paper", "riga"), default="paper")
    p.add_argument("--json", help="per-pair records")
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    rows = []
    for seed in args.seeds:
        pairs = [q for q in pairs_from_json(data_root(), motions=args.motions, seed=seed)
                 if not str(q.meta.get("kind", "")).startswith("raw")]
        for pair in pairs:
            T, info = register(pair, args, seed)
            Tg = pair.transform
            rmse = rmse_rms(pair.source.points, Tg, T)
            rows.append({"seed": seed, "pair": pair.name, "copy": pair.meta.get("copy"),
                         "benchmark": pair.meta["benchmark"], "rmse": rmse, "success": bool(rmse < 0.2),
                         "rre": float(relative_rotation_error(Tg[:3, :3], T[:3, :3])),
                         "rte": float(relative_translation_error(Tg[:3, 3], T[:3, 3])), **info})
            print(f"seed {seed} {pair.name} copy {pair.meta.get('copy')}: rmse {rmse:.3f} "
                  f"matches {info.get('matches')} IR {info.get('ir', 0):.3f}", file=sys.stderr, flush=True)
    print(f"settings: {vars(args)}")
    for seed in args.seeds:
        for b in ("3DMatch", "3DLoMatch"):
            rs = [r for r in rows if r["seed"] == seed and r["benchmark"] == b]
            print(f"seed {seed} {b}: {sum(r['success'] for r in rs)}/{len(rs)}")
    for b in ("3DMatch", "3DLoMatch"):
        rs = [r for r in rows if r["benchmark"] == b]
        print(f"pooled {b}: {sum(r['success'] for r in rs)}/{len(rs)}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"settings": vars(args), "pairs": rows}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
