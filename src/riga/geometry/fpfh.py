"""FPFH features (Open3D) and mutual nearest-neighbour matches in feature space.

The hand-crafted descriptor RIGA is measured against, and, with
``matching.fpfh_correspondences``, a second source of correspondences for the consensus
(:mod:`riga.pipeline`). Open3D computes the features; the matching is a SciPy
KD-tree in feature space.
"""

from __future__ import annotations

import numpy as np

from riga.errors import InputError
from riga.geometry.neighbors import query_workers


def fpfh_features(points: np.ndarray, normals: np.ndarray, voxel_size: float,
                  radius_factor: float = 5.0, max_nn: int = 100) -> np.ndarray:
    """(N, 33) float64 FPFH of ``points`` (N, 3) with ``normals`` (N, 3), over a radius of
    ``radius_factor`` × ``voxel_size`` and at most ``max_nn`` neighbours (Open3D's global
    registration tutorial: 5 voxels, 100 neighbours)."""
    import open3d as o3d

    points = np.asarray(points, dtype=np.float64)
    normals = np.asarray(normals, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or normals.shape != points.shape:
        raise InputError(f"FPFH needs (N, 3) points and normals of the same shape, got {points.shape} and "
                         f"{normals.shape}")
    if not voxel_size > 0:
        raise InputError(f"FPFH needs a voxel size > 0 for its radius, got {voxel_size}")
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    pc.normals = o3d.utility.Vector3dVector(normals)
    f = o3d.pipelines.registration.compute_fpfh_feature(
        pc, o3d.geometry.KDTreeSearchParamHybrid(radius=radius_factor * voxel_size, max_nn=int(max_nn)))
    return np.asarray(f.data, dtype=np.float64).T.copy()


def mutual_matches(fs: np.ndarray, ft: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mutual nearest neighbours in feature space.

    fs: (N, c), ft: (M, c) features -> (src rows (K,), tgt rows (K,), ratio (K,)): ``ratio``
    is 1 − d₁/d₂ of each source row's nearest and second-nearest target feature (Lowe's
    ratio; 0 when the two are equally near, towards 1 when the match is distinctive).

    Exact, with SciPy's KD-tree, in two ways faster than querying both directions whole:
    the features are first turned into their principal axes (an orthogonal map, so every
    distance is kept, up to rounding at 1e-13 relative; the tree's first splits then cut
    along the directions of most spread, which prunes better), and only the target rows
    that are some source row's nearest are queried back (the others cannot be mutual).
    On the demo's 20 k + 30 k FPFH rows: 2.2x less CPU time, the same matches. Between
    exactly equal distances (identical features, which noise-free synthetic scans have) the
    tree may return another of the tied rows than it would in the original axes: one match
    of 9058 on one of ten pairs checked, 4 synthetic and 6 real.
    """
    from scipy.spatial import cKDTree

    if len(fs) == 0 or len(ft) < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
    fs, ft = _principal_axes(np.asarray(fs, dtype=np.float64), np.asarray(ft, dtype=np.float64))
    d, st = cKDTree(ft).query(fs, k=2, workers=query_workers())
    nearest, back = np.unique(st[:, 0], return_inverse=True)  # the targets that are someone's nearest
    _, ts = cKDTree(fs).query(ft[nearest], k=1, workers=query_workers())
    rows = np.flatnonzero(ts[back.reshape(-1)] == np.arange(len(fs)))
    d1, d2 = d[rows, 0], d[rows, 1]
    ratio = np.where(d2 > 0, 1.0 - d1 / np.maximum(d2, 1e-12), 0.0)
    return rows.astype(np.int64), st[rows, 0].astype(np.int64), ratio


def _principal_axes(fs: np.ndarray, ft: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, c) and (M, c) rows centred on their joint mean and turned into the joint principal
    axes, most spread first: an orthogonal change of basis, so distances are unchanged."""
    mean = np.concatenate([fs, ft]).mean(0)
    fs, ft = fs - mean, ft - mean
    _, axes = np.linalg.eigh(fs.T @ fs + ft.T @ ft)  # (c, c), ascending spread
    axes = axes[:, ::-1]
    return fs @ axes, ft @ axes


def fpfh_correspondences(src_points: np.ndarray, src_normals: np.ndarray, tgt_points: np.ndarray,
                         tgt_normals: np.ndarray, voxel_size: float, max_matches: int | None = None,
                         points: int = 0, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mutual FPFH matches of two clouds: (src rows (K,), tgt rows (K,), ratio (K,)), the
    ``max_matches`` with the largest Lowe ratio when there are more (None: all), in source
    row order.

    ``points`` > 0: the features are computed on every point, but only a random subset of
    ``points`` rows of each cloud (a draw of ``seed``, of the row count alone) takes part in
    the matching, whose cost grows with the product of the two counts."""
    fs = fpfh_features(src_points, src_normals, voxel_size)
    ft = fpfh_features(tgt_points, tgt_normals, voxel_size)
    rs, rt = _row_subset(len(fs), points, seed), _row_subset(len(ft), points, seed + 1)
    si, ti, ratio = mutual_matches(fs[rs], ft[rt])
    return most_distinctive(rs[si], rt[ti], ratio, max_matches)


def _row_subset(n: int, points: int, seed: int) -> np.ndarray:
    """Sorted rows (min(n, points),) of a random subset (all n rows when ``points`` is 0 or >= n)."""
    if points <= 0 or points >= n:
        return np.arange(n)
    return np.sort(np.random.default_rng(int(seed)).choice(n, int(points), replace=False))


def most_distinctive(si: np.ndarray, ti: np.ndarray, ratio: np.ndarray, max_matches: int | None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ``max_matches`` matches (K,) with the largest ``ratio`` (ties: the earlier first), in
    their given order; all of them when there are no more than that or ``max_matches`` is None."""
    if max_matches is not None and len(si) > max_matches:
        keep = np.sort(np.argsort(-ratio, kind="stable")[:int(max_matches)])
        si, ti, ratio = si[keep], ti[keep], ratio[keep]
    return si, ti, ratio
