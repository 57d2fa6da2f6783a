"""Neighbourhoods of nodes: support areas (Eq. 1), vicinities (Eq. 13) and k-NN.

Fixed-size index tensors with validity masks, so networks can batch them. Every
choice is made from distances or from row indices only, never from coordinates
directly, which keeps the result identical for a rotated copy of the cloud.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.spatial import cKDTree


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
    members = tree.query_ball_point(points[node_index], r=radius, workers=-1)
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
    dist, owner = cKDTree(node_points).query(points, k=1, workers=-1)
    G = len(node_points)
    order = np.lexsort((dist, owner))  # by owner, then by distance to it
    owner_sorted = owner[order]
    starts = np.searchsorted(owner_sorted, np.arange(G), side="left")
    ends = np.searchsorted(owner_sorted, np.arange(G), side="right")
    counts = np.minimum(ends - starts, num_points)
    slot = np.arange(num_points)
    mask = slot[None, :] < counts[:, None]
    pos = np.where(mask, starts[:, None] + slot[None, :], 0)
    index = np.where(mask, order[np.minimum(pos, len(order) - 1)], 0)
    return Groups(index.astype(np.int64), mask)


def knn(query: np.ndarray, reference: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """k nearest reference points of each query point.

    Returns:
        distances (Q, k) float64 and indices (Q, k) int64, nearest first.
    """
    k = min(k, len(reference))
    d, i = cKDTree(reference).query(query, k=k, workers=-1)
    if k == 1:
        d, i = d[:, None], i[:, None]
    return d, i.astype(np.int64)
