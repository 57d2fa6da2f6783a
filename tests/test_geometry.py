"""riga.geometry against slow, obviously correct references, on float32 and float64 input.

Each function is checked on random clouds (no distance ties) against a loop or a full
distance matrix written out here; float32 input must give the answer of the reference on
the same (float32) values, since every geometry function computes in float64.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from riga.errors import InputError
from riga.geometry.neighbors import knn, support_areas, vicinities
from riga.geometry.normals import estimate_normals, orient_normals, smallest_eigenvectors
from riga.geometry.overlap import correspondence_inliers, overlap_ratio
from riga.geometry.sampling import farthest_point_sampling, sample_triangles, voxel_downsample
from riga.geometry.se3 import (
    inverse_transform,
    make_transform,
    random_rotation,
    rotate_vectors,
    transform_points,
    weighted_procrustes,
)

DTYPES = [np.float32, np.float64]


def _cloud(n: int, dtype, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1, 1, (n, 3)).astype(dtype)


def _dist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    return np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(-1))


# --------------------------------------------------------------------------- se3


@pytest.mark.parametrize("dtype", DTYPES)
def test_transform_points_matches_a_loop(dtype):
    rng = np.random.default_rng(1)
    T = make_transform(random_rotation(rng), rng.normal(size=3))
    pts = _cloud(50, dtype)
    ref = np.array([T[:3, :3] @ p.astype(np.float64) + T[:3, 3] for p in pts])
    out = transform_points(T, pts)
    assert out.dtype == np.float64
    np.testing.assert_allclose(out, ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rotate_vectors(T[:3, :3], pts), ref - T[:3, 3], atol=1e-12)
    np.testing.assert_allclose(transform_points(inverse_transform(T), out), pts, atol=1e-6 if dtype == np.float32 else 1e-12)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_weighted_procrustes_matches_naive_kabsch(dtype):
    rng = np.random.default_rng(2)
    B, N = 4, 30
    src = rng.normal(size=(B, N, 3))
    w = rng.uniform(0.1, 1.0, (B, N))
    R_true = np.stack([random_rotation(rng) for _ in range(B)])
    t_true = rng.normal(size=(B, 3))
    dst = np.einsum("bij,bnj->bni", R_true, src) + t_true[:, None] + 0.01 * rng.normal(size=(B, N, 3))
    R, t = weighted_procrustes(torch.as_tensor(src, dtype=dtype), torch.as_tensor(dst, dtype=dtype),
                               torch.as_tensor(w, dtype=dtype))
    assert R.dtype == dtype and R.shape == (B, 3, 3) and t.shape == (B, 3)
    tol = 1e-4 if dtype == torch.float32 else 1e-10
    for b in range(B):  # Kabsch written out: weighted centroids, covariance, SVD, det fix
        wb = w[b] / w[b].sum()
        cs, cd = wb @ src[b], wb @ dst[b]
        H = sum(wb[n] * np.outer(src[b, n] - cs, dst[b, n] - cd) for n in range(N))
        U, _, Vt = np.linalg.svd(H)
        D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
        R_ref = Vt.T @ D @ U.T
        np.testing.assert_allclose(R[b].double().numpy(), R_ref, atol=tol)
        np.testing.assert_allclose(t[b].double().numpy(), cd - R_ref @ cs, atol=tol)
        assert abs(np.linalg.det(R[b].double().numpy()) - 1) < tol


def test_procrustes_never_returns_a_reflection():
    rng = np.random.default_rng(3)
    src = rng.normal(size=(20, 3))
    mirrored = src * np.array([1.0, 1.0, -1.0])  # the best orthogonal fit is a reflection
    R, _ = weighted_procrustes(torch.as_tensor(src), torch.as_tensor(mirrored))
    assert np.linalg.det(R.numpy()) == pytest.approx(1.0)


# --------------------------------------------------------------------------- sampling


@pytest.mark.parametrize("dtype", DTYPES)
def test_voxel_downsample_keeps_the_first_point_of_each_voxel(dtype):
    pts = _cloud(2000, dtype, 4) * 0.5
    voxel = 0.1
    first: dict = {}
    for i, p in enumerate(pts.astype(np.float64)):
        first.setdefault(tuple(np.floor(p / voxel).astype(int)), i)
    np.testing.assert_array_equal(voxel_downsample(pts, voxel), sorted(first.values()))
    np.testing.assert_array_equal(voxel_downsample(pts, 0), np.arange(len(pts)))  # 0: keep all
    assert voxel_downsample(np.zeros((0, 3), dtype), voxel).shape == (0,)
    # negative coordinates are floored, not truncated: -0.001 and 0.01 are in different voxels
    np.testing.assert_array_equal(voxel_downsample(np.array([[0.01, 0, 0], [0.02, 0, 0], [-0.001, 0, 0]], dtype),
                                                   0.025), [0, 2])


@pytest.mark.parametrize("dtype", DTYPES)
def test_farthest_point_sampling_matches_the_greedy_loop(dtype):
    pts = _cloud(300, dtype, 5)
    D = _dist(pts, pts)
    ref = [7]
    for _ in range(39):
        ref.append(int(np.argmax(D[ref].min(0))))
    np.testing.assert_array_equal(farthest_point_sampling(pts, 40, start_index=7), ref)
    with pytest.raises(InputError):
        farthest_point_sampling(pts, 301)


@pytest.mark.parametrize("dtype", DTYPES)
def test_sample_triangles_is_uniform_on_the_area(dtype):
    # two triangles with areas 1 : 3 in the z = 0 plane, one of them wound the other way
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 2, 0], [2, 0, 0], [5, 0, 0], [2, 2, 0], [9, 9, 9]], dtype)
    F = np.array([[0, 1, 2], [3, 5, 4], [6, 6, 6]])  # the last face has zero area
    s = sample_triangles(V, F, 20000, np.random.default_rng(6))
    assert s.points.shape == (20000, 3) and set(np.unique(s.faces)) == {0, 1}
    assert np.mean(s.faces == 1) == pytest.approx(0.75, abs=0.015)
    np.testing.assert_allclose(s.normals[s.faces == 0], [[0, 0, 1]] * int(np.sum(s.faces == 0)))
    np.testing.assert_allclose(s.normals[s.faces == 1], [[0, 0, -1]] * int(np.sum(s.faces == 1)))
    a = s.points[s.faces == 0]  # inside triangle 0 (x >= 0, y >= 0, 2x + y <= 2), uniform: mean = centroid
    assert np.all(a[:, 0] >= 0) and np.all(a[:, 1] >= 0) and np.all(2 * a[:, 0] + a[:, 1] <= 2 + 1e-9)
    np.testing.assert_allclose(a.mean(0), [1 / 3, 2 / 3, 0], atol=0.02)
    with pytest.raises(InputError):
        sample_triangles(V, np.array([[6, 6, 6]]), 10, np.random.default_rng(0))


# --------------------------------------------------------------------------- neighbourhoods


@pytest.mark.parametrize("dtype", DTYPES)
def test_knn_matches_a_sorted_distance_matrix(dtype):
    ref_pts, query = _cloud(200, dtype, 7), _cloud(30, dtype, 8)
    d, i = knn(query, ref_pts, 5)
    D = _dist(query, ref_pts)
    np.testing.assert_array_equal(i, np.argsort(D, 1)[:, :5])
    np.testing.assert_allclose(d, np.sort(D, 1)[:, :5], rtol=1e-12)


@pytest.mark.parametrize("dtype", DTYPES)
def test_support_areas_match_a_ball_query(dtype):
    pts = _cloud(500, dtype, 9)
    nodes = np.array([0, 10, 20, 30])
    priority = np.random.default_rng(1).random(len(pts))
    r, K = 0.4, 16
    g = support_areas(pts.astype(np.float64), nodes, r, K, priority)
    D = _dist(pts[nodes], pts)
    for k, node in enumerate(nodes):
        ball = np.flatnonzero(D[k] <= r)
        keep = ball[np.argsort(-priority[ball])][:K]  # the K members of highest priority
        assert set(g.index[k][g.mask[k]]) == set(keep)
        assert g.mask[k].sum() == min(len(ball), K)


@pytest.mark.parametrize("dtype", DTYPES)
def test_vicinities_match_nearest_node_assignment(dtype):
    pts = _cloud(400, dtype, 10)
    nodes = pts[[0, 50, 100, 150, 200]]
    K = 40
    g = vicinities(pts.astype(np.float64), nodes.astype(np.float64), K)
    D = _dist(pts, nodes)
    owner = D.argmin(1)
    for k in range(len(nodes)):
        members = np.flatnonzero(owner == k)
        closest = members[np.argsort(D[members, k], kind="stable")][:K]
        np.testing.assert_array_equal(g.index[k][g.mask[k]], closest)
    assert g.mask.sum() == sum(min(int(np.sum(owner == k)), K) for k in range(len(nodes)))


# --------------------------------------------------------------------------- normals


def _bumpy_sheet(dtype, n=900, seed=11):
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-1, 1, (n, 2))
    z = 0.1 * np.sin(2 * xy[:, 0]) * np.cos(2 * xy[:, 1])
    return np.c_[xy, z].astype(dtype)


@pytest.mark.parametrize("dtype", DTYPES)
def test_estimate_normals_match_a_pca_loop(dtype):
    pts = _bumpy_sheet(dtype)
    k = 12
    n = estimate_normals(pts, k=k)
    D = _dist(pts, pts)
    P = pts.astype(np.float64)
    for i in range(0, len(pts), 37):
        nb = P[np.argsort(D[i])[:k]]
        c = nb - nb.mean(0)
        ref = np.linalg.eigh(c.T @ c)[1][:, 0]
        assert abs(float(n[i] @ ref)) == pytest.approx(1.0, abs=1e-6)


def test_smallest_eigenvectors_equal_lapack():
    """The closed form equals LAPACK's eigh to 1e-10 on covariances of every shape a
    neighbourhood gives: planar (spreads 1 : 0.3 : 1e-6), elongated, general, near-isotropic
    and exactly isotropic (these go to eigh itself), and collinear (two zero eigenvalues)."""
    rng = np.random.default_rng(4)
    spreads = [(1, 0.3, 1e-6), (1, 1e-2, 1e-3), (1, 0.5, 0.2), (1, 0.9999, 0.9998), (1, 1, 1), (1, 0, 0)]
    covs = []
    for s in spreads:
        for _ in range(50):
            R = random_rotation(rng)
            covs.append(R @ np.diag(np.array(s, dtype=np.float64) * rng.uniform(1e-4, 1e2)) @ R.T)
    covs = np.stack(covs)
    evals, vec = smallest_eigenvectors(covs)
    w, V = np.linalg.eigh(covs)
    np.testing.assert_allclose(evals, w, atol=1e-10 * w[:, 2:].max())
    np.testing.assert_allclose(np.linalg.norm(vec, axis=1), 1.0, atol=1e-12)
    defined = w[:, 1] - w[:, 0] > 1e-6 * w[:, 2]  # the smallest direction is unique
    assert defined.sum() == 200
    np.testing.assert_allclose(np.abs(np.einsum("mi,mi->m", vec, V[:, :, 0]))[defined], 1.0, atol=1e-10)
    # wherever it is not unique, vec is still an eigenvector of the smallest eigenvalue
    residual = np.einsum("mij,mj->mi", covs, vec) - w[:, :1] * vec
    assert np.abs(residual).max() < 1e-10 * w[:, 2:].max()


@pytest.mark.parametrize("radius", [None, 0.025])
def test_estimate_normals_take_every_point_tied_with_the_kth(radius):
    # the surface of a box on a 1 cm grid: most points have several neighbours at exactly the
    # k-th distance, and all of them (up to k + 8) belong to the neighbourhood; near the edges
    # the normal depends on which do
    g = np.stack(np.meshgrid(*[np.arange(8)] * 3, indexing="ij"), -1).reshape(-1, 3)
    pts = (g[((g == 0) | (g == 7)).any(1)] * 0.01) @ random_rotation(np.random.default_rng(3)).T
    k = 12
    n = estimate_normals(pts, k=k, radius=radius)
    D = _dist(pts, pts)
    checked = tied_rows = 0
    for i in range(len(pts)):
        d = np.sort(D[i])
        nb_mask = D[i] <= d[k - 1] * (1 + 1e-9)
        tied_rows += int(nb_mask.sum() > k)
        if nb_mask.sum() > k + 8:
            continue
        if radius is not None and (nb_mask & (D[i] <= radius)).sum() >= 3:
            nb_mask &= D[i] <= radius
        c = pts[nb_mask] - pts[nb_mask].mean(0)
        ev, V = np.linalg.eigh(c.T @ c)
        if ev[1] - ev[0] < 1e-3 * ev[2]:  # no well-defined normal to compare with
            continue
        assert abs(float(n[i] @ V[:, 0])) == pytest.approx(1.0, abs=1e-9), i
        checked += 1
    assert tied_rows > len(pts) // 2 and checked > len(pts) // 2


@pytest.mark.parametrize("dtype", DTYPES)
def test_orient_normals_rules_and_equivariance(dtype):
    pts = _bumpy_sheet(dtype) + np.array([0, 0, 3.0], dtype)
    n = estimate_normals(pts, k=12)
    sensor = np.array([0.2, -0.1, 0.0])
    toward = orient_normals(pts, n, "sensor", sensor)
    assert np.all(np.einsum("ij,ij->i", sensor - pts.astype(np.float64), toward) >= 0)
    away = orient_normals(pts, n, "centroid")
    assert np.all(np.einsum("ij,ij->i", pts - pts.astype(np.float64).mean(0), away) >= 0)
    np.testing.assert_array_equal(np.abs(toward), np.abs(n))  # only signs change
    # moved with the cloud, the rule gives the moved normals
    rng = np.random.default_rng(12)
    T = make_transform(random_rotation(rng), rng.normal(size=3))
    moved = orient_normals(transform_points(T, pts), rotate_vectors(T[:3, :3], n), "sensor",
                           transform_points(T, sensor[None])[0])
    np.testing.assert_allclose(moved, rotate_vectors(T[:3, :3], toward), atol=1e-12)
    with pytest.raises(InputError):
        orient_normals(pts, n, "north")


# --------------------------------------------------------------------------- overlap


@pytest.mark.parametrize("dtype", DTYPES)
def test_overlap_ratio_and_inliers_match_a_distance_matrix(dtype):
    rng = np.random.default_rng(13)
    src, tgt = _cloud(300, dtype, 14), _cloud(250, dtype, 15)
    T = make_transform(random_rotation(rng), 0.1 * rng.normal(size=3))
    moved = np.array([T[:3, :3] @ p.astype(np.float64) + T[:3, 3] for p in src])
    r = 0.15
    assert overlap_ratio(src, tgt, T, r) == pytest.approx(np.mean(_dist(moved, tgt).min(1) <= r))
    assert overlap_ratio(src, tgt, None, r) == pytest.approx(np.mean(_dist(src, tgt).min(1) <= r))
    assert overlap_ratio(src[:0], tgt, T, r) == 0.0
    corr = tgt[:len(src) // 2]
    ref = np.linalg.norm(moved[:len(corr)] - corr.astype(np.float64), axis=1) < 0.5
    np.testing.assert_array_equal(correspondence_inliers(T, src[:len(corr)], corr, 0.5), ref)


def test_the_rms_distance_of_two_poses_from_the_points_moments():
    """moments_rms_apart is the RMS of point_distances, far from the origin too (LiDAR points
    tens of metres out), and 0 for one pose."""
    from riga.geometry.se3 import make_transform, moments_rms_apart, point_distances, point_moments, random_rotation

    rng = np.random.default_rng(7)
    for _ in range(50):
        P = rng.normal(size=(int(rng.integers(1, 2000)), 3)) * rng.uniform(0.1, 20) + rng.normal(size=3) * 60
        A = make_transform(random_rotation(rng), rng.normal(size=3) * 5)
        B = make_transform(A[:3, :3] @ random_rotation(rng) if rng.random() < 0.5 else A[:3, :3],
                           A[:3, 3] + rng.normal(size=3) * rng.choice([0.0, 0.01, 3.0]))
        d = point_distances(A, B, P)
        want = float(np.sqrt(np.mean(d * d)))
        assert moments_rms_apart(A, B, point_moments(P)) == pytest.approx(want, rel=1e-9, abs=1e-9)
        assert moments_rms_apart(A, A, point_moments(P)) == 0.0
