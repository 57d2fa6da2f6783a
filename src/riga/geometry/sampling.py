"""Sampling: voxel downsampling and farthest point sampling (row indices into the input, so
every sampled point can be traced back to the user's cloud), and uniform samples on triangles.

``voxel_downsample`` is riga's one voxel rule (user clouds, 3DMatch, KITTI, the virtual
scanner); ``sample_triangles`` its one surface sampler (mesh files, ModelNet meshes, the
virtual scenes).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from riga.argtypes import RESAMPLE_RULES
from riga.errors import InputError


def voxel_downsample(points: np.ndarray, voxel_size: float) -> np.ndarray:
    """Keep the first point (in file order) of each occupied voxel of ``floor(p / voxel_size)``.

    This is the rule that made the 3DMatch fragments (Predator layout). The grid is
    axis-aligned in the cloud's own frame, so downsampling is *not* rotation invariant:
    clouds that are already at the wanted resolution should use ``voxel_size=0``.

    Args:
        points: (N, 3) float64.
        voxel_size: edge length in the points' units; ``<= 0`` keeps every point.
    Returns:
        (M,) int64 sorted row indices of the kept points.
    """
    pts = np.asarray(points, dtype=np.float64)
    if voxel_size is None or voxel_size <= 0 or len(pts) == 0:
        return np.arange(len(pts), dtype=np.int64)
    keys = np.floor(pts / float(voxel_size)).astype(np.int64)
    keys -= keys.min(0)
    dims = keys.max(0) + 1
    if float(dims[0]) * float(dims[1]) * float(dims[2]) < 2**62:  # one integer per voxel: fast 1-D unique
        _, first = np.unique((keys[:, 0] * dims[1] + keys[:, 1]) * dims[2] + keys[:, 2], return_index=True)
    else:
        _, first = np.unique(keys, axis=0, return_index=True)
    return np.sort(first).astype(np.int64)


# "auto": a cloud that voxel sampling would leave with more than this share of its points is already
# at the voxel's resolution (an already sampled cloud keeps 63-67 % in a new grid, a cloud 2x denser
# about a quarter)
SAMPLED_SHARE = 0.5


def grid_rows(points: np.ndarray, voxel_size: float, resample: str = "always") -> np.ndarray:
    """(M,) sorted rows of (N, 3) ``points`` kept on a ``voxel_size`` grid.

    ``"always"``: :func:`voxel_downsample`. ``"auto"``: the same, unless that keeps more than half
    of the points: then the cloud is already sampled at ``voxel_size`` and keeps every row. A
    fragment stored on a 2.5 cm grid and then moved by a rotation meets a new grid that cuts its
    cells: sampled again, the rotated 3DMatch fragments keep 63-67 % of their points. A user who
    knows the fragments' resolution does not sample them again.
    """
    if resample not in RESAMPLE_RULES:
        raise InputError(f"resample must be one of {RESAMPLE_RULES}, got {resample!r}")
    pts = np.asarray(points, dtype=np.float64)
    rows = voxel_downsample(pts, voxel_size)
    if resample == "auto" and len(rows) > SAMPLED_SHARE * len(pts):
        return np.arange(len(pts), dtype=np.int64)
    return rows


class VoxelStream:
    """:func:`voxel_downsample` over a cloud that arrives in chunks (a large file read
    piece by piece): feeding the chunks in file order keeps exactly the points that
    ``voxel_downsample`` keeps on the whole array, in the same order, while only the kept
    points and one integer per occupied voxel stay in memory.

    Voxel keys are packed into one int64 (21 bits an axis around the first chunk's
    voxels: +-2**20 voxels, 52 km at 5 cm); a cloud wider than that switches, once, to an
    exact lexicographic merge of the three keys.
    """

    _BITS = 21
    _HALF = 1 << 20

    def __init__(self, voxel_size: float) -> None:
        self.voxel_size = float(voxel_size)
        self._origin: np.ndarray | None = None
        self._seen = np.zeros(0, dtype=np.int64)  # sorted packed keys (fast path)
        self._seen3: np.ndarray | None = None  # (S, 3) keys (wide clouds)

    def keep(self, points: np.ndarray) -> np.ndarray:
        """(M,) int64 sorted rows of ``points`` ((C, 3) float64, the next chunk) that open
        a voxel no earlier point occupies."""
        pts = np.asarray(points, dtype=np.float64)
        if self.voxel_size <= 0 or len(pts) == 0:
            return np.arange(len(pts), dtype=np.int64)
        scaled = pts / self.voxel_size
        if not np.all(np.abs(scaled) < 2.0**62):
            raise InputError(f"coordinates reach {np.abs(pts).max():.3g}: too large for voxels of {self.voxel_size:g}")
        keys = np.floor(scaled).astype(np.int64)
        if self._origin is None:
            self._origin = keys.min(0)
        if self._seen3 is None:
            rel = keys - self._origin + self._HALF
            if rel.min() >= 0 and rel.max() < (1 << self._BITS):
                return self._keep_packed((rel[:, 0] << 42) | (rel[:, 1] << 21) | rel[:, 2])
            self._seen3 = self._unpack(self._seen)  # too wide to pack: from now on, three keys
        return self._keep_wide(keys)

    def _keep_packed(self, packed: np.ndarray) -> np.ndarray:
        uniq, first = np.unique(packed, return_index=True)
        pos = np.searchsorted(self._seen, uniq)
        new = np.ones(len(uniq), dtype=bool)
        if len(self._seen):
            new = ~((pos < len(self._seen)) & (self._seen[np.minimum(pos, len(self._seen) - 1)] == uniq))
        self._seen = np.insert(self._seen, pos[new], uniq[new])
        return np.sort(first[new]).astype(np.int64)

    def _unpack(self, packed: np.ndarray) -> np.ndarray:
        mask = (1 << self._BITS) - 1
        rel = np.stack([packed >> 42, (packed >> 21) & mask, packed & mask], axis=1)
        return rel - self._HALF + self._origin

    def _keep_wide(self, keys: np.ndarray) -> np.ndarray:
        both = np.concatenate([self._seen3, keys])
        order = np.lexsort((both[:, 2], both[:, 1], both[:, 0]))  # stable: earlier rows first in a voxel
        ranked = both[order]
        opens = np.ones(len(both), dtype=bool)
        opens[1:] = np.any(ranked[1:] != ranked[:-1], axis=1)
        rows = order[opens]
        rows = np.sort(rows[rows >= len(self._seen3)]) - len(self._seen3)
        self._seen3 = np.concatenate([self._seen3, keys[rows]])
        return rows.astype(np.int64)


def farthest_point_sampling(points: np.ndarray, num_samples: int, start_index: int = 0) -> np.ndarray:
    """Greedy farthest point sampling (Qi et al., PointNet++).

    Equivariant by construction: it only compares Euclidean distances, so a rotated or
    translated cloud yields the same rows in the same order (given the same start);
    distances equal to 1e-9 relative are resolved to the lowest row.

    Args:
        points: (N, 3) float64.
        num_samples: N' nodes to pick; must be ``<= N``.
        start_index: row of the first node.
    Returns:
        (N',) int64 row indices in the order they were picked (any prefix is itself an
        FPS sample, which the cheap global signature relies on).
    """
    pts = np.asarray(points, dtype=np.float64)
    n = len(pts)
    if not 0 < num_samples <= n:
        raise InputError(f"cannot sample {num_samples} nodes from {n} points")
    if not 0 <= start_index < n:
        raise InputError(f"start_index {start_index} out of range for {n} points")
    # coordinates as three contiguous columns: ~10x faster than reducing (N, 3) rows
    x, y, z = (np.ascontiguousarray(pts[:, i]) for i in range(3))
    chosen = np.empty(num_samples, dtype=np.int64)
    chosen[0] = start_index
    dist = (x - x[start_index]) ** 2 + (y - y[start_index]) ** 2 + (z - z[start_index]) ** 2
    d, tmp = np.empty_like(dist), np.empty_like(dist)
    for i in range(1, num_samples):
        # equidistant candidates (common on voxel grids) go to the lowest row, so that
        # rounding differences of a rotated copy cannot change the pick
        m = dist[int(np.argmax(dist))]
        nxt = int(np.argmax(dist >= m * (1 - 1e-9)))
        chosen[i] = nxt
        np.subtract(x, x[nxt], out=d)
        np.square(d, out=d)
        for c in (y, z):
            np.subtract(c, c[nxt], out=tmp)
            np.square(tmp, out=tmp)
            d += tmp
        np.minimum(dist, d, out=dist)
    return chosen


class SurfaceSample(NamedTuple):
    """points: (n, 3) float64 on the surface; normals: (n, 3) unit normals of their faces
    (the faces' winding decides the side); faces: (n,) int64 the face each point lies on."""

    points: np.ndarray
    normals: np.ndarray
    faces: np.ndarray


def sample_triangles(vertices: np.ndarray, faces: np.ndarray, n: int, rng: np.random.Generator) -> SurfaceSample:
    """``n`` points uniform on the area of a triangle mesh.

    A face is drawn with probability proportional to its area (``rng.choice``), then a point
    ``(1 - √r1) a + √r1 (1 - r2) b + √r1 r2 c`` with r1, r2 uniform (Osada et al. 2002), which
    is uniform on the triangle. Zero-area faces are never drawn.

    Args:
        vertices: (V, 3); faces: (F, 3) int vertex rows; n: number of samples;
        rng: the generator (draws n face choices, then n r1, then n r2).
    """
    V = np.asarray(vertices, dtype=np.float64)
    F = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if len(F) and (F.min() < 0 or F.max() >= len(V)):
        raise InputError(f"face indices outside the {len(V)} vertices")
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    cross = np.cross(b - a, c - a)
    area = np.linalg.norm(cross, axis=1)  # twice the area: the factor cancels in the draw
    ok = area > 0
    if not np.isfinite(area).all() or not ok.any():
        raise InputError("mesh has no triangle of positive finite area")
    normals = np.zeros_like(cross)
    normals[ok] = cross[ok] / area[ok, None]
    f = rng.choice(len(F), int(n), p=area / area.sum())
    r1, r2 = rng.random(int(n)), rng.random(int(n))
    s = np.sqrt(r1)
    pts = (1 - s)[:, None] * a[f] + (s * (1 - r2))[:, None] * b[f] + (s * r2)[:, None] * c[f]
    return SurfaceSample(pts, normals[f], f.astype(np.int64))
