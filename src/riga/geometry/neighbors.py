"""Neighbourhoods of nodes: support areas (Eq. 1), vicinities (Eq. 13) and k-NN.

Fixed-size index tensors with validity masks, so networks can batch them. Every
choice is made from distances or from row indices only, never from coordinates
directly, which keeps the result identical for a rotated copy of the cloud.
"""

from __future__ import annotations

from contextlib import contextmanager
from contextvars import ContextVar
from typing import Iterator, NamedTuple

import numpy as np
from scipy.spatial import cKDTree

_QUERY_WORKERS: ContextVar[int] = ContextVar("riga_query_workers", default=-1)


def query_workers() -> int:
    """Threads of riga's SciPy KD-tree queries in this thread: -1 (every core), or 1 inside
    :func:`single_threaded_queries`. The answers do not depend on it, only the speed."""
    return _QUERY_WORKERS.get()


@contextmanager
def single_threaded_queries() -> Iterator[None]:
    """Run this thread's KD-tree queries on one core: for work that already runs in parallel
    threads (the two clouds of a pair prepared at once), where every thread's all-core queries
    would fight over the same cores."""
    token = _QUERY_WORKERS.set(1)
    try:
        yield
    finally:
        _QUERY_WORKERS.reset(token)


class Groups(NamedTuple):
    """Fixed-size groups of row indices.

    index: (G, K) int64 rows; padded slots repeat a valid row of the same group.
    mask: (G, K) bool, True for real members.
    """

    index: np.ndarray
    mask: np.ndarray


def support_areas(
    points: np.ndarray,
    node_index: np.ndarray,
    radius: float,
    num_points: int,
    priority: np.ndarray,
    tree: cKDTree | None = None,
) -> Groups:
    """Support area Ω_i = {x_u : ‖x_i − x_u‖ < r} of each node (paper Eq. 1), truncated/padded.

    Areas with more than ``num_points`` members keep the ``num_points`` members of highest
    ``priority`` — a fixed random number per row, so the subset is random in space yet the
    same for any rigid motion of the cloud. Smaller areas are padded (mask False). A node
    always lies in its own area, so no area is empty.

    Args:
        points: (N, 3) float64.
        node_index: (N',) rows of the nodes.
        radius: r, in the points' units.
        num_points: K, members per area.
        priority: (N,) float64, e.g. ``rng.random(N)``.
    Returns:
        Groups with index/mask of shape (N', K).
    """
    tree = tree if tree is not None else cKDTree(points)
    members = tree.query_ball_point(points[node_index], r=radius, workers=query_workers())
    G = len(node_index)
    index = np.empty((G, num_points), dtype=np.int64)
    mask = np.zeros((G, num_points), dtype=bool)
    for g, m in enumerate(members):
        m = np.asarray(m, dtype=np.int64)
        if m.size == 0:  # radius smaller than rounding: keep the node itself
            m = np.asarray([node_index[g]])
        if m.size > num_points:
            keep = np.argpartition(-priority[m], num_points - 1)[:num_points]
            m = m[keep]
        m = np.sort(m)
        index[g, : m.size] = m
        index[g, m.size :] = m[0]
        mask[g, : m.size] = True
    return Groups(index, mask)


def vicinities(points: np.ndarray, node_points: np.ndarray, num_points: int) -> Groups:
    """Point-to-node assignment (paper Eq. 13): each point joins its nearest node; each node
    keeps its ``num_points`` closest members.

    Args:
        points: (N, 3).
        node_points: (N', 3).
        num_points: K, members kept per vicinity.
    Returns:
        Groups (N', K); padded slots hold row 0 with mask False.
    """
    dist, owner = nearest_owner(points, node_points)
    G = len(node_points)
    qdist = np.floor(dist / (dist.max() * TIE_RTOL + 1e-300) + 0.5)
    order = np.lexsort((np.arange(len(points)), qdist, owner))  # by owner, distance, row
    owner_sorted = owner[order]
    starts = np.searchsorted(owner_sorted, np.arange(G), side="left")
    ends = np.searchsorted(owner_sorted, np.arange(G), side="right")
    counts = np.minimum(ends - starts, num_points)
    slot = np.arange(num_points)
    mask = slot[None, :] < counts[:, None]
    pos = np.where(mask, starts[:, None] + slot[None, :], 0)
    index = np.where(mask, order[np.minimum(pos, len(order) - 1)], 0)
    return Groups(index.astype(np.int64), mask)


# Relative tolerance under which two distances count as equal. Scans fused on a voxel
# grid (3DMatch) have many exactly equidistant neighbours; rounding after a rotation
# would break such ties at random, so they are broken by row index instead.
TIE_RTOL = 1e-9


def knn(query: np.ndarray, reference: np.ndarray, k: int, tree: cKDTree | None = None,
        extra: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """k nearest reference points of each query point, ties broken by row index.

    Distances equal within :data:`TIE_RTOL` are ordered by reference row, so the result
    does not depend on rounding, and a rotated copy gets the same neighbours.

    Returns:
        distances (Q, k) float64 and indices (Q, k) int64, nearest first.
    """
    n = len(reference)
    k = min(k, n)
    kk = min(k + extra, n)
    tree = tree if tree is not None else cKDTree(reference)
    d, i = tree.query(query, k=kk, workers=query_workers())
    if kk == 1:
        d, i = d[:, None], i[:, None]
    scale = d[:, -1:] * TIE_RTOL + 1e-300
    q = np.floor(d / scale + 0.5)
    order = np.lexsort((i, q), axis=-1)[:, :k] if kk > 1 else np.zeros((len(d), 1), dtype=np.int64)
    return np.take_along_axis(d, order, 1), np.take_along_axis(i, order, 1).astype(np.int64)


def nearest_owner(points: np.ndarray, node_points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nearest node of every point (Eq. 13), equidistant nodes resolved to the lowest index.

    Returns:
        distance (N,) and owner (N,) int64.
    """
    k = min(3, len(node_points))
    d, i = cKDTree(node_points).query(points, k=k, workers=query_workers())
    if k == 1:
        return d, i.astype(np.int64)
    tied = d <= d[:, :1] * (1 + TIE_RTOL) + 1e-300
    owner = np.where(tied, i, np.iinfo(np.int64).max).min(1)
    return d[:, 0], owner.astype(np.int64)
