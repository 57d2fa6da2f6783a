"""Ground truth for training, computed outside the network from two frames and the pose.

Everything here uses the (truncated) point-to-node vicinities of the frames
(``Frame.vicinity_index`` / ``vicinity_mask``, paper Eq. 13), exactly the point groups
the fine level of the network sees, so coarse and fine targets agree with each other.

* :func:`node_overlap` -- overlap ratio r_ij of every node pair (paper Eq. 14-15).
* :func:`sample_node_pairs` -- the ground-truth node correspondence set C for training.
* :func:`fine_targets` -- boolean assignment of each node pair's (V+1)x(V+1) confidence
  matrix (paper Eq. 17-19).

The network never sees these: the trainer computes them and passes only the node pairs in.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from scipy.spatial import cKDTree

from riga.geometry.se3 import transform_points
from riga.model.frame import Frame
from riga.model.matching import NodePairs


def _np(x) -> np.ndarray:
    return x.detach().cpu().numpy() if isinstance(x, torch.Tensor) else np.asarray(x)


def overlap_labels(overlap) -> tuple:
    """(N',), (M',) bool: a node's vicinity overlaps some vicinity of the other frame (r > 0), the
    overlap head's labels. ``overlap``: a :class:`NodeOverlap` or its (N', M') ratios, an array
    or a tensor (the labels come back as the same kind)."""
    hit = getattr(overlap, "ratio", overlap) > 0
    return hit.any(1), hit.any(0)


@dataclass
class NodeOverlap:
    """Overlap of the vicinities of every node pair.

    ratio: (N', M') float64 r_ij = ½(n_i^j/|V_i| + n_j^i/|V_j|), 0 where nothing overlaps
        (and for empty vicinities).
    src_count / tgt_count: (N', M') int64 n_i^j and n_j^i (points of V_i with a point of
        V_j within τ_p after T, and vice versa).
    src_size: (N',), tgt_size: (M',) int64 |V_i|, |V_j| (valid, i.e. unpadded, slots).
    positive_threshold: r above which a pair counts as positive.
    """

    ratio: np.ndarray
    src_count: np.ndarray
    tgt_count: np.ndarray
    src_size: np.ndarray
    tgt_size: np.ndarray
    positive_threshold: float = 0.1

    @property
    def positive(self) -> np.ndarray:
        """(N', M') bool: r > positive_threshold (the circle loss' positives)."""
        return self.ratio > self.positive_threshold

    @property
    def negative(self) -> np.ndarray:
        """(N', M') bool: r == 0 (no overlap at all, the circle loss' negatives)."""
        return self.ratio == 0

    @property
    def overlapping(self) -> np.ndarray:
        """(N', M') bool: r > 0 (candidates for the training node pairs)."""
        return self.ratio > 0


def _slot_owner(frame: Frame) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Valid vicinity members: (rows, node, slot) of each, and |V| per node."""
    idx = _np(frame.vicinity_index)
    mask = _np(frame.vicinity_mask).astype(bool)
    node, slot = np.nonzero(mask)
    return idx[node, slot].astype(np.int64), node.astype(np.int64), slot.astype(np.int64), mask.sum(1).astype(np.int64)


def close_point_pairs(src_points: np.ndarray, tgt_points: np.ndarray, T: np.ndarray, tau: float) -> np.ndarray:
    """(K, 2) int64 index pairs (a, b) with ‖T(src_points[a]) − tgt_points[b]‖ < τ (strict).

    KD-trees on both sides (``sparse_distance_matrix`` is ≤ τ; the strict test is reapplied).
    """
    xs = transform_points(T, src_points)
    ys = np.asarray(tgt_points, dtype=np.float64)
    if len(xs) == 0 or len(ys) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    sdm = cKDTree(xs).sparse_distance_matrix(cKDTree(ys), float(tau), output_type="ndarray")
    keep = sdm["v"] < tau
    return np.stack([sdm["i"][keep], sdm["j"][keep]], 1).astype(np.int64)


def node_overlap(src_frame: Frame, tgt_frame: Frame, T: np.ndarray, tau: float,
                 positive_threshold: float = 0.1) -> NodeOverlap:
    """Overlap ratios r_ij of all node pairs under the ground-truth pose (paper Eq. 14-15).

    Only the valid members of the (truncated) vicinities take part. The computation is
    sparse: one KD-tree query between the transformed source vicinity points and the
    target vicinity points gives all close point pairs; the distinct (point, other node)
    pairs are then counted per node pair with ``bincount``. Memory is O(N'·M' + close
    pairs), never N'×M'×V×V.

    Args:
        src_frame, tgt_frame: prepared frames (vicinities define V_i, V_j).
        T: (4, 4) ground-truth source-to-target transform (in the frames' coordinates).
        tau: τ_p, the correspondence distance threshold.
    Returns:
        :class:`NodeOverlap` with (N', M') arrays.
    """
    rows_x, node_x, _, size_x = _slot_owner(src_frame)
    rows_y, node_y, _, size_y = _slot_owner(tgt_frame)
    N, M = len(size_x), len(size_y)
    px = _np(src_frame.points).astype(np.float64)[rows_x]
    py = _np(tgt_frame.points).astype(np.float64)[rows_y]
    close = close_point_pairs(px, py, T, tau)  # members a (source), b (target)
    a, b = close[:, 0], close[:, 1]
    ni, nj = node_x[a], node_y[b]
    # n_i^j: distinct source members a with a partner in V_j, counted per (i, j)
    ua = np.unique(a * M + nj)
    src_count = np.bincount(node_x[ua // M] * M + ua % M, minlength=N * M).reshape(N, M)
    # n_j^i: distinct target members b with a partner in V_i, counted per (i, j)
    ub = np.unique(b * N + ni)
    tgt_count = np.bincount((ub % N) * M + node_y[ub // N], minlength=N * M).reshape(N, M)
    with np.errstate(divide="ignore", invalid="ignore"):
        fx = np.where(size_x[:, None] > 0, src_count / np.maximum(size_x[:, None], 1), 0.0)
        fy = np.where(size_y[None, :] > 0, tgt_count / np.maximum(size_y[None, :], 1), 0.0)
    ratio = 0.5 * (fx + fy)
    return NodeOverlap(ratio, src_count.astype(np.int64), tgt_count.astype(np.int64), size_x, size_y,
                       float(positive_threshold))


def sample_node_pairs(overlap: NodeOverlap | np.ndarray, n: int = 256, rng: np.random.Generator | int | None = None,
                      weighting: str = "uniform", min_overlap: float = 0.0) -> NodePairs:
    """The ground-truth node correspondence set C for training (paper Sec. 4.1).

    Draws ``n`` distinct node pairs with r > ``min_overlap`` (default: every pair that
    overlaps at all, as in the paper), without replacement; all of them if fewer exist.

    Args:
        overlap: :class:`NodeOverlap` or an (N', M') ratio array.
        n: |C| (config ``training.train_node_pairs``, 256).
        rng: generator or seed (the draw is deterministic given it).
        weighting: ``"uniform"`` (default, each overlapping pair equally likely, as the
            CoFiNet/GeoTransformer lineage samples) or ``"overlap"`` (probability ∝ r).
    Returns:
        NodePairs(src (P,), tgt (P,), score (P,) = r as float32), P = min(n, #overlapping),
        sorted by (src, tgt). P may be 0.
    """
    ratio = overlap.ratio if isinstance(overlap, NodeOverlap) else np.asarray(overlap)
    rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    cand = np.flatnonzero(ratio.reshape(-1) > min_overlap)
    if len(cand) > n:
        if weighting == "uniform":
            pick = rng.choice(len(cand), size=n, replace=False)
        elif weighting == "overlap":
            w = ratio.reshape(-1)[cand]
            pick = rng.choice(len(cand), size=n, replace=False, p=w / w.sum())
        else:
            raise ValueError(f"weighting must be 'uniform' or 'overlap', got {weighting!r}")
        cand = np.sort(cand[pick])
    M = ratio.shape[1]
    src = torch.as_tensor(cand // M, dtype=torch.long)
    tgt = torch.as_tensor(cand % M, dtype=torch.long)
    score = torch.as_tensor(ratio.reshape(-1)[cand], dtype=torch.float32)
    return NodePairs(src, tgt, score)


@dataclass
class FineTargets:
    """Ground truth of the fine level for P node pairs with vicinities of V slots.

    assignment: (P, V+1, V+1) bool. Entry (u, v) with u, v < V: points in slots u of V_i
        and v of V_j are within τ_p after T (M_l, Eq. 17; several per row possible);
        (u, V): valid slot u of V_i has no partner in V_j (I_l, Eq. 18, slack column);
        (V, v): valid slot v of V_j has no partner in V_i (J_l, Eq. 19, slack row).
        Padded slots and the (V, V) corner are never targets.
    num_matches: (P,) int64 |M_l|; num_unmatched_src / num_unmatched_tgt: (P,) |I_l|, |J_l|.
    """

    assignment: torch.Tensor
    num_matches: torch.Tensor
    num_unmatched_src: torch.Tensor
    num_unmatched_tgt: torch.Tensor


def fine_targets(src_frame: Frame, tgt_frame: Frame, node_pairs: NodePairs, T: np.ndarray, tau: float,
                 chunk: int = 64) -> FineTargets:
    """Boolean targets of the (V+1)x(V+1) confidence matrices (paper Eq. 17-19).

    Dense per node pair (P x V x V distances, in chunks of ``chunk`` pairs) -- the same
    size as the confidence matrices themselves.

    Args:
        node_pairs: the P node pairs given to the network (``NodePairs.src/tgt``).
        T: (4, 4) ground-truth source-to-target transform; tau: τ_p.
    """
    ps = torch.as_tensor(_np(node_pairs.src), dtype=torch.long)
    pt = torch.as_tensor(_np(node_pairs.tgt), dtype=torch.long)
    vx_all = torch.as_tensor(_np(src_frame.vicinity_index), dtype=torch.long)
    vy_all = torch.as_tensor(_np(tgt_frame.vicinity_index), dtype=torch.long)
    mx_all = torch.as_tensor(_np(src_frame.vicinity_mask)).bool()
    my_all = torch.as_tensor(_np(tgt_frame.vicinity_mask)).bool()
    X = torch.as_tensor(transform_points(T, _np(src_frame.points)))
    Y = torch.as_tensor(_np(tgt_frame.points).astype(np.float64))
    P = len(ps)
    Vx, Vy = vx_all.shape[1], vy_all.shape[1]
    out = torch.zeros(P, Vx + 1, Vy + 1, dtype=torch.bool)
    for s in range(0, P, chunk):
        sl = slice(s, min(P, s + chunk))
        vx, vy = vx_all[ps[sl]], vy_all[pt[sl]]
        mx, my = mx_all[ps[sl]], my_all[pt[sl]]
        d = torch.cdist(X[vx], Y[vy])  # (p, Vx, Vy) float64
        match = (d < tau) & mx.unsqueeze(2) & my.unsqueeze(1)
        out[sl, :Vx, :Vy] = match
        out[sl, :Vx, Vy] = mx & ~match.any(2)
        out[sl, Vx, :Vy] = my & ~match.any(1)
    return FineTargets(
        assignment=out,
        num_matches=out[:, :Vx, :Vy].sum((1, 2)),
        num_unmatched_src=out[:, :Vx, Vy].sum(1),
        num_unmatched_tgt=out[:, Vx, :Vy].sum(1),
    )
