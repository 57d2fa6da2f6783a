"""Pure augmentation and cropping functions for building registration pairs.

Every random function takes an explicit random generator ``rng`` and touches no
global state. ``rng`` is normally a :class:`numpy.random.Generator`; the functions
only use methods that :class:`numpy.random.RandomState` also has (``uniform``,
``random``, ``standard_normal``, ``normal``, ``choice``, ``permutation``), and they
draw in the same order and layout as the public reference code (PRNet, RPMNet,
Predator). Passing ``np.random.RandomState(seed)`` therefore reproduces a peer's
``np.random.seed(seed)`` stream draw for draw.

Functions that select points return row indices (int64) into their input, so a
caller can crop normals/colours alongside and keep track of correspondences.
"""

from __future__ import annotations

from typing import Union

import numpy as np

from riga.errors import InputError
from riga.geometry.se3 import euler_to_matrix, random_rotation

Rng = Union[np.random.Generator, np.random.RandomState]


def _points(points: np.ndarray, what: str = "points") -> np.ndarray:
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise InputError(f"{what} must have shape (N, 3), got {pts.shape}")
    return pts


# --------------------------------------------------------------------------- rotations


def random_euler_rotation(rng: Rng, max_angle: float) -> tuple[np.ndarray, np.ndarray]:
    """Rotation with Euler angles each drawn from U[0, max_angle) (PRNet / RIGA / GMCNet).

    Draws the x, y, z angles in that order (one ``rng.uniform()`` each, scaled), and
    composes ``R = Rx @ Ry @ Rz`` as PRNet does (equal to SciPy's extrinsic
    ``from_euler('zyx', [az, ay, ax])``).

    Args:
        rng: random generator.
        max_angle: upper bound per axis, radians (π/4 for "45°", π for "180°").
    Returns:
        (R (3, 3) float64, angles (3,) float64 radians in x, y, z order).
    """
    if not np.isfinite(max_angle) or max_angle < 0:
        raise InputError(f"max_angle must be a finite non-negative angle in radians, got {max_angle!r}")
    angles = np.array([rng.uniform() * max_angle for _ in range(3)], dtype=np.float64)
    return euler_to_matrix(angles, "xyz"), angles


def scipy_euler_to_matrix(seq: str, angles: np.ndarray) -> np.ndarray:
    """SciPy's ``Rotation.from_euler(seq, angles).as_matrix()`` without SciPy.

    Lower-case ``seq`` is extrinsic (fixed axes, first angle applied first:
    ``'zyx'`` -> ``Rx(a2) @ Ry(a1) @ Rz(a0)``); upper-case is intrinsic
    (``'ZYX'`` -> ``Rz(a0) @ Ry(a1) @ Rx(a2)``).

    Args:
        seq: three axis letters, all lower or all upper case.
        angles: (3,) radians.
    Returns:
        (3, 3) float64 rotation.
    """
    a = np.asarray(angles, dtype=np.float64).reshape(-1)
    if len(seq) != 3 or a.shape != (3,) or not (seq.islower() or seq.isupper()) or set(seq.lower()) - set("xyz"):
        raise InputError(f"expected a 3-letter axis sequence and 3 angles, got {seq!r} and {a.shape}")
    if seq.isupper():
        return euler_to_matrix(a, seq.lower())
    return euler_to_matrix(a[::-1], seq[::-1])


def random_euler_rotation_zyx(rng: Rng, max_angle: float = 2 * np.pi) -> tuple[np.ndarray, np.ndarray]:
    """Rotated-3DMatch rotation: ``angles = rng.random(3) * max_angle``,
    ``R = from_euler('zyx', angles)`` (SciPy extrinsic convention, as in Predator's code).

    Returns:
        (R (3, 3) float64, angles (3,) float64 in z, y, x order).
    """
    angles = np.asarray(rng.random(3), dtype=np.float64) * float(max_angle)
    return scipy_euler_to_matrix("zyx", angles), angles


def full_random_rotation(rng: Rng) -> np.ndarray:
    """A rotation uniform on SO(3) (Haar measure); (3, 3) float64."""
    return random_rotation(rng)


def random_translation(rng: Rng, max_translation: float = 0.5) -> np.ndarray:
    """Translation with each coordinate from U(−a, a) (PRNet: a = 0.5); returns (3,) float64."""
    a = float(max_translation)
    if not np.isfinite(a) or a < 0:
        raise InputError(f"max_translation must be finite and non-negative, got {max_translation!r}")
    return np.asarray(rng.uniform(-a, a, size=3), dtype=np.float64)


# --------------------------------------------------------------------------- noise


def gaussian_noise(points: np.ndarray, rng: Rng, sigma: float = 0.01, clip: float = 0.05) -> np.ndarray:
    """Add clipped Gaussian noise ``clip(N(0, σ²), −c, c)`` independently per coordinate.

    The normals are drawn in PRNet's layout (a (3, N) block, i.e. all x offsets first).

    Args:
        points: (N, 3).
        sigma: standard deviation (0.01 on ModelNet40).
        clip: absolute bound of each offset (0.05).
    Returns:
        (N, 3) float64 noisy copy.
    """
    pts = _points(points)
    if sigma < 0 or clip < 0:
        raise InputError(f"sigma and clip must be non-negative, got {sigma!r}, {clip!r}")
    noise = np.asarray(rng.standard_normal((3, len(pts))), dtype=np.float64).T
    return pts + np.clip(sigma * noise, -clip, clip)


def uniform_noise(points: np.ndarray, rng: Rng, amplitude: float) -> np.ndarray:
    """Add U(−a, a) noise independently per coordinate; (N, 3) -> (N, 3) float64."""
    pts = _points(points)
    if amplitude < 0:
        raise InputError(f"amplitude must be non-negative, got {amplitude!r}")
    return pts + np.asarray(rng.uniform(-amplitude, amplitude, size=pts.shape), dtype=np.float64)


# --------------------------------------------------------------------------- crops


def random_far_viewpoint(rng: Rng, distance: float = 500.0) -> np.ndarray:
    """PRNet's viewpoint ``rand(3) + distance·s`` with one sign ``s = ±1`` for all axes.

    Draws ``rng.random(3)`` then ``rng.choice([1, -1, 1, -1])``, as PRNet does.

    Returns:
        (3,) float64 viewpoint.
    """
    offset = np.asarray(rng.random(3), dtype=np.float64)
    sign = float(rng.choice([1, -1, 1, -1]))
    return offset + float(distance) * sign


def viewpoint_crop(points: np.ndarray, viewpoint: np.ndarray, num_keep: int = 768) -> np.ndarray:
    """Indices of the ``num_keep`` points nearest to ``viewpoint``, nearest first.

    Args:
        points: (N, 3).
        viewpoint: (3,).
        num_keep: points to keep; must be ≤ N.
    Returns:
        (num_keep,) int64 row indices sorted by increasing distance (ties by index).
    """
    pts = _points(points)
    v = np.asarray(viewpoint, dtype=np.float64).reshape(-1)
    if v.shape != (3,):
        raise InputError(f"viewpoint must be 3 numbers, got shape {v.shape}")
    if not 0 < num_keep <= len(pts):
        raise InputError(f"cannot keep {num_keep} of {len(pts)} points")
    d = np.linalg.norm(pts - v, axis=1)
    return np.argsort(d, kind="stable")[:num_keep].astype(np.int64)


def partial_crop(
    points: np.ndarray, rng: Rng, num_keep: int = 768, distance: float = 500.0
) -> tuple[np.ndarray, np.ndarray]:
    """Draw a far viewpoint and keep the ``num_keep`` nearest points (PRNet partial view).

    Returns:
        (indices (num_keep,) int64, viewpoint (3,) float64).
    """
    v = random_far_viewpoint(rng, distance)
    return viewpoint_crop(points, v, num_keep), v


def uniform_sphere_direction(rng: Rng) -> np.ndarray:
    """A unit vector uniform on S² drawn as RPMNet does (φ ~ U[0, 2π), cos θ ~ U[−1, 1]); (3,)."""
    phi = rng.uniform(0.0, 2 * np.pi)
    cos_theta = rng.uniform(-1.0, 1.0)
    theta = np.arccos(cos_theta)
    return np.array([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)])


def plane_crop(points: np.ndarray, rng: Rng, keep_ratio: float = 0.7) -> tuple[np.ndarray, np.ndarray]:
    """RPMNet's crop: keep the points on one side of a random plane through the centroid.

    A direction ``n`` is drawn uniformly on the sphere; the points whose signed
    distance ``(p − centroid)·n`` exceeds the ``(1 − keep_ratio)`` percentile are kept
    (717 of 1,024 for 0.7). ``keep_ratio = 0.5`` keeps ``(p − c)·n > 0`` exactly.

    Args:
        points: (N, 3).
        keep_ratio: fraction to keep, in (0, 1].
    Returns:
        (indices (M,) int64 in increasing order, direction (3,) float64).
    """
    pts = _points(points)
    if not 0 < keep_ratio <= 1:
        raise InputError(f"keep_ratio must be in (0, 1], got {keep_ratio!r}")
    n = uniform_sphere_direction(rng)
    dist = (pts - pts.mean(0)) @ n
    if keep_ratio == 0.5:
        mask = dist > 0
    else:
        mask = dist > np.percentile(dist, (1.0 - keep_ratio) * 100)
    return np.flatnonzero(mask).astype(np.int64), n


# --------------------------------------------------------------------------- subsampling


def random_subsample(num_points: int, max_points: int, rng: Rng) -> np.ndarray:
    """Predator's cap: if ``num_points > max_points`` keep ``rng.permutation(N)[:max_points]``.

    Returns:
        int64 row indices (all of ``arange(N)`` when no subsampling is needed).
    """
    if max_points is None or num_points <= max_points:
        return np.arange(num_points, dtype=np.int64)
    if max_points <= 0:
        raise InputError(f"max_points must be positive, got {max_points!r}")
    return np.asarray(rng.permutation(num_points)[:max_points], dtype=np.int64)
