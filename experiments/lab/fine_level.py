"""How much the fine level gives: correspondences per node pair and their precision.

Two views of one pair (frames on the model's device, ground truth T):

* **given node pairs**: every node pair whose vicinities overlap by more than ``positive``
  under T (the pairs the fine loss trains on). Coarse matching is taken out: this is the
  fine level alone. Reported: correspondences per node pair, the share within ``tau`` of the
  truth (fine IR), and correct correspondences per node pair.
* **predicted node pairs**: the model's own top-K (test time). Reported: correspondences,
  IR, inliers.

Used by ``experiments/tools/fine_level.py`` and the fine-level section of ``docs/training.md``.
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


class IrBreakdown(NamedTuple):
    """Where a pair's inlier ratio is lost, for the model's own top-K node pairs.

    node_pair_precision: share of the K node pairs whose vicinities overlap at all under T;
    fine_precision: share of the correspondences of those overlapping node pairs within tau
    (NaN when none overlap); ir: share of all correspondences within tau (the benchmark's IR);
    count: correspondences; ir_top_quarter / ir_top_half: IR of the most confident 25 % / 50 %.
    """

    node_pair_precision: float
    fine_precision: float
    ir: float
    count: int
    ir_top_quarter: float
    ir_top_half: float


@torch.no_grad()
def ir_breakdown(registrator, pair, tau: float = 0.1) -> IrBreakdown:
    """:class:`IrBreakdown` of ``registrator`` (a :class:`~riga.Registrator`: its preset's
    preprocessing, top-K node pairs and fine matching) on a
    :class:`~riga.data.pair.RegistrationPair` with ground truth ``pair.transform``.

    The node pairs are the model's test-time selection: with node consensus on, the consensus's
    set. The arbiter's choice between that set and the ranking's happens after pose
    estimation, in :meth:`~riga.Registrator.register`, and is not made here."""
    reg = registrator
    sp, tp = reg.prepare(pair.source, "source"), reg.prepare(pair.target, "target")
    sf, tf = sp.frame.to(reg.device, reg.dtype), tp.frame.to(reg.device, reg.dtype)
    T = np.asarray(pair.transform, dtype=np.float64)
    ds, dt = reg.model.describe(sf, tf)
    out = reg.model.match(sf, tf, ds, dt)
    ratio = node_overlap(sf, tf, T, reg.config.training.overlap_threshold).ratio
    right_pair = ratio[out.node_pairs.src.cpu().numpy(), out.node_pairs.tgt.cpu().numpy()] > 0  # (K,)
    ok = _correct(sf, tf, T, out.src_rows, out.tgt_rows, tau)  # (C,)
    from_right = right_pair[out.matches.pair.cpu().numpy()]
    order = np.argsort(-out.confidence.double().cpu().numpy(), kind="stable")
    nan = float("nan")
    top = [float(ok[order[:max(1, int(len(ok) * f))]].mean()) if len(ok) else nan for f in (0.25, 0.5)]
    return IrBreakdown(float(right_pair.mean()), float(ok[from_right].mean()) if from_right.any() else nan,
                       float(ok.mean()) if len(ok) else nan, int(len(ok)), *top)


__all__ = ["FineLevelStats", "fine_level_stats", "mean_fine_level_stats", "IrBreakdown", "ir_breakdown"]
