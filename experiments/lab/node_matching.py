"""Node-level matching quality: how often a node's nearest neighbour in descriptor space
overlaps it under the ground truth. This is the measure that chose the shipped checkpoints
(weight cards in ``riga/weights/``): it reads the coarse level alone, before any pose.
"""

from __future__ import annotations

from typing import Iterable, NamedTuple

import numpy as np
import torch

from riga.model.frame import Frame
from riga.evaluation.metrics import descriptors_overlap_auc, roc_auc  # noqa: F401 (re-exported for the lab)
from riga.model.targets import node_overlap


class NodeHitRate(NamedTuple):
    """hit: fraction of source nodes with a positive partner (overlap > ``positive``) whose
    nearest target node in descriptor space overlaps them at all; top: fraction of the
    ``top`` globally closest node-descriptor pairs that overlap."""

    hit: float
    top: float


@torch.no_grad()
def node_hit_rate(model, src: Frame, tgt: Frame, T: np.ndarray, overlap_threshold: float, positive: float,
                  top: int = 128) -> NodeHitRate:
    """:class:`NodeHitRate` of ``model`` (a :class:`~riga.model.riga.RIGA`) on one pair.

    src, tgt: frames on the model's device and dtype; T: (4, 4) ground truth source -> target;
    overlap_threshold: τ_p of the vicinity overlap; positive: overlap ratio of a positive pair.
    With an overlap head and ``matching.overlap_weight`` w > 0, both rankings subtract the
    model's overlap prior from the distance (:meth:`~riga.model.riga.RIGA.node_prior`), as the
    distance ranking of the node pairs does.
    """
    r = node_overlap(src, tgt, T, overlap_threshold).ratio
    ds, dt = model.describe(src, tgt)
    D = torch.cdist(ds.node_proj, dt.node_proj)
    prior = model.node_prior(ds, dt)
    D = (D if prior is None else D - prior).double().cpu().numpy()
    has = r.max(1) > positive
    nn = D.argmin(1)
    i_top, j_top = np.unravel_index(np.argsort(D, axis=None)[:top], D.shape)
    hit = float((r[np.arange(len(nn)), nn] > 0)[has].mean()) if has.any() else float("nan")
    return NodeHitRate(hit, float((r[i_top, j_top] > 0).mean()))


@torch.no_grad()
def overlap_auc(model, src: Frame, tgt: Frame, T: np.ndarray, overlap_threshold: float) -> float:
    """:func:`descriptors_overlap_auc` of ``model`` on one pair (T: (4, 4) ground truth)."""
    ds, dt = model.describe(src, tgt)
    if ds.overlap is None:
        return float("nan")
    return descriptors_overlap_auc(ds, dt, node_overlap(src, tgt, T, overlap_threshold))


def mean_node_hit_rate(model, pairs: Iterable[tuple[Frame, Frame, np.ndarray]], overlap_threshold: float,
                       positive: float, top: int = 128) -> NodeHitRate:
    """The mean :class:`NodeHitRate` over (src, tgt, T) pairs."""
    rates = [node_hit_rate(model, s, t, T, overlap_threshold, positive, top) for s, t, T in pairs]
    return NodeHitRate(*(float(v) for v in np.nanmean(np.asarray(rates, dtype=np.float64), 0)))


__all__ = ["NodeHitRate", "node_hit_rate", "mean_node_hit_rate", "overlap_auc", "descriptors_overlap_auc", "roc_auc"]
