"""Voxel downsampling and farthest point sampling. Both return row indices into the
input, so every sampled point can be traced back to the user's cloud."""

from __future__ import annotations

import numpy as np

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
    if voxel_size is None or voxel_size <= 0:
        return np.arange(len(pts), dtype=np.int64)
    keys = np.floor(pts / float(voxel_size)).astype(np.int64)
    keys -= keys.min(0)
    dims = keys.max(0) + 1
    if float(dims[0]) * float(dims[1]) * float(dims[2]) < 2**62:  # one integer per voxel: fast 1-D unique
        _, first = np.unique((keys[:, 0] * dims[1] + keys[:, 1]) * dims[2] + keys[:, 2], return_index=True)
    else:
        _, first = np.unique(keys, axis=0, return_index=True)
    return np.sort(first).astype(np.int64)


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
