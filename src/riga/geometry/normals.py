"""Normal estimation and deterministic orientation.

A PCA normal has an arbitrary sign, and a flipped normal turns two PPF angles
θ into π − θ: rotation invariance then breaks silently. Every rule here is
*equivariant*: it moves with the cloud, so the rotated cloud gets the rotated
normals, never a sign decided by a fixed world direction.

Rules (``orient_normals``):
- ``"sensor"``: flip each normal toward the sensor position ``v``, i.e. so that
  ``(v − p)·n ≥ 0``. Right for scanner output; 3DMatch fragments are stored
  sensor-centred, so their sensor is the origin of their own frame. The sensor
  must be moved with the cloud (``PointCloud.transformed`` does that).
- ``"centroid"``: flip each normal away from the cloud's centroid, ``(p − c)·n ≥ 0``.
  Intrinsic (needs no sensor); right for closed objects.
"""

from __future__ import annotations

import warnings

import numpy as np

from riga.errors import DegenerateGeometryError, InputError
from riga.geometry.neighbors import TIE_RTOL, query_workers

ORIENTATION_RULES = ("sensor", "centroid")


def check_not_degenerate(points: np.ndarray, what: str = "cloud") -> None:
    """Raise DegenerateGeometryError if (N, 3) ``points`` span less than a 3-D volume.

    Duplicate-only and collinear clouds have no normals; a perfectly planar cloud
    has identical point pair features everywhere, so its registration is not unique.
    """
    pts = np.asarray(points, dtype=np.float64)
    centred = pts - pts.mean(0)
    ev = np.linalg.eigvalsh(centred.T @ centred / max(len(pts), 1))  # ascending
    scale = max(ev[2], 0.0)
    if scale <= 1e-20:
        raise DegenerateGeometryError(f"{what}: all {len(pts)} points coincide; normals are undefined")
    if ev[1] <= 1e-10 * scale:
        raise DegenerateGeometryError(f"{what}: points are collinear; normals are undefined")
    if ev[0] <= 1e-12 * scale:
        raise DegenerateGeometryError(
            f"{what}: points are planar; point pair features are identical everywhere, "
            "so the registration is not unique"
        )


def estimate_normals(points: np.ndarray, k: int = 33, radius: float | None = None) -> np.ndarray:
    """:func:`normals_and_spacing`'s normals: (N, 3) unoriented unit normals."""
    return normals_and_spacing(points, k, radius)[0]


def normals_and_spacing(points: np.ndarray, k: int = 33, radius: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Unoriented PCA normals (Hoppe et al.): smallest eigenvector of the neighbourhood covariance.

    The neighbourhood is the ``k`` nearest points *plus every point tied with the k-th*
    (distances equal to 1e-9 relative), optionally cut at ``radius`` (hybrid search).
    Fused scans on a voxel grid have many exact ties; Open3D's k-NN breaks them by
    rounding, which differs after a rotation and changed ~1 % of the normals of a 3DMatch
    fragment — so normals are computed here, with SciPy's KD-tree and closed-form 3 x 3 eigenvectors.
    One query of k + 1 neighbours finds the rows with a tie at the k-th (about 4 % of a
    3DMatch fragment); only those are queried again, 8 deeper.

    Args:
        points: (N, 3) float64.
        k: neighbours per point (the RIGA lineage uses 33).
        radius: if given, neighbours farther than this are dropped (hybrid search); points
            left with fewer than 3 or collinear neighbours fall back to the plain k-NN.
    Returns:
        (N, 3) float64 unit normals with arbitrary sign (zero where undefined: an
        arbitrary direction there would break invariance); orient them with
        :func:`orient_normals`. And (N,) float64: each point's distance to its nearest
        other point (0 for a duplicate), which the neighbour query finds on the way (the
        verifier's range images need it: :class:`riga.registration.verify.RangeImage`).
    """
    from scipy.spatial import cKDTree

    pts = np.asarray(points, dtype=np.float64)
    n = len(pts)
    if n < 3:
        raise InputError(f"normal estimation needs at least 3 points, got {n}")
    k = int(min(k, n))
    tree = cKDTree(pts)
    d, idx = tree.query(pts, k=min(n, k + 1), workers=query_workers())
    normals = np.zeros((n, 3))
    bad = np.zeros(n, dtype=bool)
    tied = _up_to_kth(d, k)[:, k] if d.shape[1] > k else np.zeros(n, dtype=bool)
    plain = np.flatnonzero(~tied)
    if len(plain):
        normals[plain], bad[plain] = _neighbourhood_normals(pts, d[plain, :k], idx[plain, :k], radius)
    rows = np.flatnonzero(tied)
    if len(rows):  # a tie at the k-th neighbour: every tied point joins the neighbourhood
        kk = min(n, k + 8)
        dt, it = tree.query(pts[rows], k=kk, workers=query_workers())
        normals[rows], bad[rows] = _neighbourhood_normals(pts, dt, it, radius, _up_to_kth(dt, k))
    if bad.any():
        warnings.warn(f"{int(bad.sum())} points have no defined normal (isolated or collinear neighbourhood)")
        normals[bad] = 0.0
    return normals, (d[:, 1].copy() if d.shape[1] > 1 else np.zeros(n))


def _up_to_kth(d: np.ndarray, k: int) -> np.ndarray:
    """(N, K) bool: the distances of sorted (N, K) ``d`` not beyond each row's k-th (ties
    within :data:`~riga.geometry.neighbors.TIE_RTOL` included)."""
    return d <= d[:, k - 1 : k] * (1 + TIE_RTOL) + 1e-300


def _pca_normals(pts: np.ndarray, idx: np.ndarray, mask: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Smallest eigenvectors (M, 3) of the covariances of rows ``idx`` (M, K) of ``pts``, over
    ``mask`` (M, K) when given, and (M,) bool where that is undefined (< 3 points or collinear)."""
    w = None if mask is None else mask.astype(np.float64)
    cnt = np.full(len(idx), float(idx.shape[1])) if w is None else w.sum(1)
    xyz = []
    for axis in range(3):  # (M, K) each: six sums of products, 3x faster than (M, 3, K) @ (M, K, 3)
        c = pts[:, axis][idx]
        if w is None:
            c = c - c.mean(1, keepdims=True)
        else:
            c = (c - (c * w).sum(1, keepdims=True) / np.maximum(cnt, 1.0)[:, None]) * w
        xyz.append(c)
    cov = np.empty((len(idx), 3, 3))
    for i in range(3):
        for j in range(i, 3):
            cov[:, i, j] = cov[:, j, i] = np.einsum("mk,mk->m", xyz[i], xyz[j])
    cov /= np.maximum(cnt, 1.0)[:, None, None]
    evals, normals = smallest_eigenvectors(cov)
    bad = (cnt < 3) | (evals[:, 1] <= 1e-12 * np.maximum(evals[:, 2], 1e-300))
    return normals, bad


def smallest_eigenvectors(cov: np.ndarray, gap: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (M, 3) ascending and unit eigenvectors (M, 3) of the smallest eigenvalue of
    symmetric (M, 3, 3) ``cov``.

    Closed form (Smith 1961: the eigenvalues from the trace, the deviator's norm and its
    determinant; the eigenvector as the longest cross product of two rows of cov − λ_min I),
    5x faster than LAPACK's batched ``eigh`` here. It is accurate to rounding where the two
    smallest eigenvalues are apart; rows where they are within ``gap`` of the largest
    (near-isotropic neighbourhoods, where the direction is ill-conditioned) go to ``eigh``.
    """
    a00, a11, a22 = cov[:, 0, 0], cov[:, 1, 1], cov[:, 2, 2]
    a01, a02, a12 = cov[:, 0, 1], cov[:, 0, 2], cov[:, 1, 2]
    q = (a00 + a11 + a22) / 3
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p = np.sqrt((b00 * b00 + b11 * b11 + b22 * b22 + 2 * (a01 * a01 + a02 * a02 + a12 * a12)) / 6)
    ps = np.where(p > 0, p, 1.0)
    det = (b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02) + a02 * (a01 * a12 - b11 * a02)) / ps ** 3
    phi = np.arccos(np.clip(det / 2, -1.0, 1.0)) / 3
    lmax = q + 2 * p * np.cos(phi)
    lmin = q + 2 * p * np.cos(phi + 2 * np.pi / 3)
    evals = np.stack([lmin, 3 * q - lmax - lmin, lmax], 1)
    m = cov - lmin[:, None, None] * np.eye(3)
    cand = np.stack([np.cross(m[:, 0], m[:, 1]), np.cross(m[:, 0], m[:, 2]), np.cross(m[:, 1], m[:, 2])], 1)
    sq = np.einsum("mki,mki->mk", cand, cand)
    best = sq.argmax(1)
    rows = np.arange(len(cov))
    vec = cand[rows, best] / np.sqrt(np.maximum(sq[rows, best], 1e-300))[:, None]
    hard = np.flatnonzero(~(evals[:, 1] - evals[:, 0] > gap * np.maximum(evals[:, 2], 1e-300)))
    if len(hard):
        w, v = np.linalg.eigh(cov[hard])
        evals[hard], vec[hard] = w, v[:, :, 0]
    return evals, vec


def _neighbourhood_normals(pts, d, idx, radius, mask=None):
    """Normals of neighbourhoods ``idx`` (M, K) with distances ``d`` over ``mask`` (all when
    None), cut at ``radius`` when given; rows left undefined inside the radius fall back to
    the whole neighbourhood. Returns (M, 3) normals and (M,) bool still undefined."""
    if radius is None:
        return _pca_normals(pts, idx, mask)
    cut = (d <= radius) if mask is None else (mask & (d <= radius))
    cut[:, 0] = True
    normals, bad = _pca_normals(pts, idx, cut)
    if bad.any():  # too few or collinear neighbours inside the radius: widen to the k-NN
        wide, still = _pca_normals(pts, idx[bad], None if mask is None else mask[bad])
        normals[bad], bad[bad] = wide, still
    return normals, bad


def orient_normals(
    points: np.ndarray,
    normals: np.ndarray,
    rule: str = "sensor",
    sensor: np.ndarray | None = None,
) -> np.ndarray:
    """Flip (N, 3) ``normals`` by an equivariant rule (see module docstring).

    Args:
        points: (N, 3) float64.
        normals: (N, 3) float64, any sign.
        rule: ``"sensor"`` (toward ``sensor``; the origin when None) or ``"centroid"``.
        sensor: (3,) sensor position for the ``"sensor"`` rule.
    Returns:
        (N, 3) oriented normals.
    """
    pts = np.asarray(points, dtype=np.float64)
    n = np.asarray(normals, dtype=np.float64)
    if rule == "sensor":
        v = np.zeros(3) if sensor is None else np.asarray(sensor, dtype=np.float64).reshape(3)
        s = np.einsum("ij,ij->i", v - pts, n)
    elif rule == "centroid":
        s = np.einsum("ij,ij->i", pts - pts.mean(0), n)
    else:
        raise InputError(f"unknown normal orientation rule {rule!r}; choose one of {ORIENTATION_RULES}")
    return np.where((s < 0)[:, None], -n, n)
