"""Rigid transforms: composition, random rotations, weighted Procrustes.

Convention everywhere: ``x_target = R @ x_source + t``, stored as a 4x4 ``T``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch


def make_transform(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(3, 3) rotation and (3,) translation -> (4, 4) float64 homogeneous transform."""
    T = np.eye(4)
    T[:3, :3] = np.asarray(R, dtype=np.float64)
    T[:3, 3] = np.asarray(t, dtype=np.float64).reshape(3)
    return T


def transform_points(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """``x' = R x + t`` for every row: (4, 4) ``T``, (N, 3) ``points`` -> (N, 3) float64.

    The product is an einsum rather than ``points @ R.T``: threaded BLAS on an inner
    dimension of 3 fights Open3D's threads and was 10-25x slower on a busy 2-core machine.
    """
    T = np.asarray(T, dtype=np.float64)
    return rotate_vectors(T[:3, :3], points) + T[:3, 3]


def point_distances(A: np.ndarray, B: np.ndarray, points: np.ndarray) -> np.ndarray:
    """``‖A x − B x‖`` for every row: (4, 4) ``A``, ``B``, (N, 3) ``points`` -> (N,) float64:
    how far apart two poses put each point."""
    return np.linalg.norm(transform_points(A, points) - transform_points(B, points), axis=1)


class PointMoments(NamedTuple):
    """What the RMS distance between two poses over a point set depends on: the points'
    centroid (3,) and the mean (3, 3) of (x − c)(x − c)ᵀ."""

    centroid: np.ndarray
    scatter: np.ndarray


def point_moments(points: np.ndarray) -> PointMoments:
    """:class:`PointMoments` of (N, 3) ``points`` (N ≥ 1)."""
    P = np.asarray(points, dtype=np.float64)
    c = P.mean(0)
    X = P - c
    return PointMoments(c, X.T @ X / len(P))


def moments_rms_apart(A: np.ndarray, B: np.ndarray, moments: PointMoments) -> float:
    """The RMS of ``‖A x − B x‖`` over the points of ``moments``, from the moments alone:
    with ΔR = R_A − R_B and δ = ΔR c + t_A − t_B, (A − B) x = ΔR (x − c) + δ, and the mean
    of its square is tr(ΔR S ΔRᵀ) + ‖δ‖² (the cross term averages to zero). The same number
    as the RMS of :func:`point_distances` (to rounding), in O(1) instead of O(N)."""
    A, B = np.asarray(A, dtype=np.float64), np.asarray(B, dtype=np.float64)
    dR = A[:3, :3] - B[:3, :3]
    delta = dR @ moments.centroid + A[:3, 3] - B[:3, 3]
    return float(np.sqrt(max(float(np.einsum("ij,jk,ik->", dR, moments.scatter, dR)) + float(delta @ delta), 0.0)))


def rotate_vectors(R: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """``R v`` for every row: (3, 3) ``R``, (N, 3) ``vectors`` (normals, directions) -> (N, 3) float64."""
    return np.einsum("ij,kj->ik", np.asarray(vectors, dtype=np.float64), np.asarray(R, dtype=np.float64))


def inverse_transform(T: np.ndarray) -> np.ndarray:
    """Inverse of a (4, 4) rigid transform."""
    R, t = T[:3, :3], T[:3, 3]
    return make_transform(R.T, -R.T @ t)


def orthonormalize(R: np.ndarray) -> np.ndarray:
    """Nearest rotation (det +1) to a (3, 3) matrix, via SVD."""
    U, _, Vt = np.linalg.svd(np.asarray(R, dtype=np.float64))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    return U @ D @ Vt


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A rotation drawn uniformly from SO(3) (Haar measure), (3, 3) float64."""
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    return quaternion_to_matrix(q)


def quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) -> (3, 3) rotation."""
    w, x, y, z = np.asarray(q, dtype=np.float64)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def axis_angle_to_matrix(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation of ``angle`` radians about ``axis`` (3,) (Rodrigues)."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * (K @ K)


def euler_to_matrix(angles: np.ndarray, order: str = "xyz") -> np.ndarray:
    """R = R_a0 @ R_a1 @ R_a2 for the axes named in ``order`` (angles in radians)."""
    axes = {"x": [1, 0, 0], "y": [0, 1, 0], "z": [0, 0, 1]}
    R = np.eye(3)
    for ax, ang in zip(order, angles):
        R = R @ axis_angle_to_matrix(np.array(axes[ax], dtype=np.float64), float(ang))
    return R


def rotation_angle(R: np.ndarray) -> float:
    """Angle in radians of the (3, 3) rotation ``R``."""
    c = (np.trace(np.asarray(R, dtype=np.float64)) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


class Procrustes(NamedTuple):
    """Result of a weighted rigid fit: ``dst ≈ src @ R.T + t``."""

    R: torch.Tensor  # (..., 3, 3)
    t: torch.Tensor  # (..., 3)


def weighted_procrustes(
    src: torch.Tensor, dst: torch.Tensor, weights: torch.Tensor | None = None, eps: float = 1e-8
) -> Procrustes:
    """Weighted least-squares rigid fit (Kabsch), batched.

    Args:
        src: (..., N, 3) source points.
        dst: (..., N, 3) corresponding target points.
        weights: (..., N) non-negative weights, or None for uniform.
    Returns:
        Procrustes(R (..., 3, 3), t (..., 3)) with ``R = V diag(1, 1, det(V Uᵀ)) Uᵀ``.
    """
    if weights is None:
        weights = torch.ones(src.shape[:-1], dtype=src.dtype, device=src.device)
    w = weights.clamp_min(0)
    w = w / (w.sum(-1, keepdim=True) + eps)
    src_c = (w.unsqueeze(-1) * src).sum(-2)
    dst_c = (w.unsqueeze(-1) * dst).sum(-2)
    X = src - src_c.unsqueeze(-2)
    Y = dst - dst_c.unsqueeze(-2)
    H = (X * w.unsqueeze(-1)).transpose(-1, -2) @ Y  # (..., 3, 3)
    U, _, Vh = torch.linalg.svd(H)
    V = Vh.transpose(-1, -2)
    d = torch.sign(torch.det(V @ U.transpose(-1, -2)))
    d = torch.where(d == 0, torch.ones_like(d), d)
    D = torch.diag_embed(torch.stack([torch.ones_like(d), torch.ones_like(d), d], -1))
    R = V @ D @ U.transpose(-1, -2)
    t = dst_c - (R @ src_c.unsqueeze(-1)).squeeze(-1)
    return Procrustes(R, t)
