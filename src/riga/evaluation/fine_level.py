"""How much the fine level gives: correspondences per node pair and their precision.

Two views of one pair (frames on the model's device, ground truth T):

* **given node pairs**: every node pair whose vicinities overlap by more than ``positive``
  under T (the pairs the fine loss trains on). Coarse matching is taken out: this is the
  fine level alone. Reported: correspondences per node pair, the share within ``tau`` of the
  truth (fine IR), and correct correspondences per node pair.
* **predicted node pairs**: the model's own top-K (test time). Reported: correspondences,
  IR, inliers.

Used by ``scripts/fine_level.py`` and the fine-level section of ``docs/training.md``.
"""

from __future__ import annotations

from typing import Iterable, NamedTuple

import numpy as np
import torch

from riga.model.frame import Frame, with_point_neighbors
from riga.model.matching import NodePairs
from riga.model.targets import node_overlap


class FineLevelStats(NamedTuple):
    """Means over pairs. ``given_*``: on the ground-truth node pairs (fine level alone);
    ``pred_*``: on the model's top-K node pairs (what the estimator gets)."""

    given_per_pair: float  # correspondences per node pair
    given_ir: float  # share of them within tau of the truth
    given_correct_per_pair: float  # correct correspondences per node pair
    pred_count: float  # correspondences from the top-K node pairs
    pred_ir: float
    pred_inliers: float


def _correct(src: Frame, tgt: Frame, T: np.ndarray, src_rows: torch.Tensor, tgt_rows: torch.Tensor,
             tau: float) -> np.ndarray:
    ps = src.points[src_rows].double().cpu().numpy()
    pt = tgt.points[tgt_rows].double().cpu().numpy()
    moved = ps @ T[:3, :3].T + T[:3, 3]
    return np.linalg.norm(moved - pt, axis=1) < tau


@torch.no_grad()
def fine_level_stats(model, src: Frame, tgt: Frame, T: np.ndarray, overlap_threshold: float = 0.0375,
                     positive: float = 0.1, tau: float = 0.1, max_given: int = 512,
                     point_neighbors: int = 0) -> FineLevelStats:
    """:class:`FineLevelStats` of ``model`` (a :class:`~riga.model.riga.RIGA`) on one pair.

    ``point_neighbors``: the frames get that many point neighbours first (the
    ``sampling.point_neighbors`` the model was trained with; 0 leaves them as they are).
    ``max_given``: at most this many given node pairs (the most overlapping), to bound the time.
    """
    if point_neighbors > 0:
        src, tgt = with_point_neighbors(src, point_neighbors), with_point_neighbors(tgt, point_neighbors)
    ratio = node_overlap(src, tgt, T, overlap_threshold).ratio
    i, j = np.nonzero(ratio > positive)
    order = np.argsort(-ratio[i, j], kind="stable")[:max_given]
    i, j = i[order], j[order]
    ds, dt = model.describe(src, tgt)
    dev = ds.node.device
    given = NodePairs(torch.as_tensor(i, device=dev), torch.as_tensor(j, device=dev),
                      torch.as_tensor(ratio[i, j], device=dev))
    nan = float("nan")
    if len(i):
        out = model.match(src, tgt, ds, dt, given)
        ok = _correct(src, tgt, T, out.src_rows, out.tgt_rows, tau)
        g = (len(ok) / len(i), float(ok.mean()) if len(ok) else 0.0, float(ok.sum()) / len(i))
    else:
        g = (nan, nan, nan)
    out = model.match(src, tgt, ds, dt)
    ok = _correct(src, tgt, T, out.src_rows, out.tgt_rows, tau)
    return FineLevelStats(*g, float(len(ok)), float(ok.mean()) if len(ok) else 0.0, float(ok.sum()))


def mean_fine_level_stats(model, pairs: Iterable[tuple[Frame, Frame, np.ndarray]], **kw) -> FineLevelStats:
    """The mean :class:`FineLevelStats` over (src, tgt, T) pairs (NaN-skipping)."""
    rows = [fine_level_stats(model, s, t, T, **kw) for s, t, T in pairs]
    return FineLevelStats(*(float(v) for v in np.nanmean(np.asarray(rows, dtype=np.float64), 0)))


__all__ = ["FineLevelStats", "fine_level_stats", "mean_fine_level_stats"]
