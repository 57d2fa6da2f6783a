"""Training losses of RIGA (paper Sec. 3.7): L = L_c + λ L_f.

* :func:`circle_loss` -- overlap-weighted circle loss on node descriptors (Eq. 16).
* :func:`node_softmax_loss` -- a switchable alternative to it (``training.coarse_loss:
  softmax``, not the paper's): cross-entropy of a softmax over the other frame's nodes.
* :func:`fine_nll` -- negative log-likelihood of the slack-augmented confidence matrices
  (Eq. 20), averaged over the node pairs.
* :func:`overlap_loss` -- binary cross-entropy of the overlap head's node logits
  (``network.overlap_head``, not the paper's), weighted by ``training.overlap_loss_weight``.
* :func:`total_loss` -- both together.

Both are finite with finite gradients in every degenerate case (no positives, no
negatives, no node pairs): such cases contribute 0, never NaN.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch
import torch.nn.functional as F

from riga.model.targets import overlap_labels

_NEG = -1e4  # masked logits: exp() is exactly 0, no inf arithmetic anywhere


def feature_distance(desc_x: torch.Tensor, desc_y: torch.Tensor) -> torch.Tensor:
    """(N, M) Euclidean distances ‖x_i − y_j‖, with a finite gradient at 0."""
    sq = (desc_x * desc_x).sum(-1, keepdim=True) + (desc_y * desc_y).sum(-1).unsqueeze(0) - 2 * desc_x @ desc_y.T
    return sq.clamp_min(1e-12).sqrt()


def _overlap_ratio(overlap, like: torch.Tensor) -> torch.Tensor:
    """(N', M') overlap ratios from a tensor, an array or a NodeOverlap, on ``like``'s device and dtype."""
    ratio = getattr(overlap, "ratio", overlap)
    ratio = torch.as_tensor(np.asarray(ratio) if not isinstance(ratio, torch.Tensor) else ratio)
    return ratio.to(device=like.device, dtype=like.dtype)


def _direction(d: torch.Tensor, ratio: torch.Tensor, pos: torch.Tensor, neg: torch.Tensor, margin_pos: float,
               margin_neg: float, gamma: float, overlap_weighting: str, normalize: bool) -> torch.Tensor:
    """Mean over anchor rows (≥1 positive and ≥1 negative) of the row losses; 0 if none."""
    rows = pos.any(1) & neg.any(1)
    if not bool(rows.any()):
        return d.sum() * 0.0  # keeps the graph, gradient exactly 0
    d, ratio, pos, neg = d[rows], ratio[rows], pos[rows], neg[rows]
    beta_p = gamma * (d - margin_pos).detach().clamp_min(0)  # β_p = γ[d − Δp]_+
    beta_n = gamma * (margin_neg - d).detach().clamp_min(0)  # β_n = γ[Δn − d]_+
    if overlap_weighting == "linear":  # paper Eq. 16: r in the exponent
        r = ratio
    elif overlap_weighting == "sqrt":  # reference code: √r
        r = ratio.sqrt()
    elif overlap_weighting == "none":
        r = torch.ones_like(ratio)
    else:
        raise ValueError(f"overlap_weighting must be linear, sqrt or none, got {overlap_weighting!r}")
    logit_p = torch.where(pos, r * beta_p * (d - margin_pos), torch.full_like(d, _NEG))
    logit_n = torch.where(neg, beta_n * (margin_neg - d), torch.full_like(d, _NEG))
    # log(1 + Σ_p e^{a_p} · Σ_n e^{b_n}) = softplus(LSE(a) + LSE(b))
    loss = F.softplus(torch.logsumexp(logit_p, 1) + torch.logsumexp(logit_n, 1))
    if normalize:
        loss = loss / gamma
    return loss.mean()


def circle_loss(desc_x: torch.Tensor, desc_y: torch.Tensor, overlap, positive_overlap: float = 0.1,
                margin_pos: float = 0.1, margin_neg: float = 1.4, gamma: float = 24.0,
                overlap_weighting: str = "linear", normalize: bool = False) -> torch.Tensor:
    """Overlap-weighted circle loss L_c = ½(L^X + L^Y) (paper Eq. 16).

    For an anchor node i of X with positives E_p (r_ij > ``positive_overlap``) and
    negatives E_n (r_il == 0)::

        L_i = log(1 + Σ_{j∈E_p} exp(r_ij β_p (d_ij − Δp)) · Σ_{l∈E_n} exp(β_n (Δn − d_il)))

    with β_p = γ·max(0, d − Δp), β_n = γ·max(0, Δn − d) treated as constants (detached,
    as in circle loss), evaluated as softplus(logsumexp + logsumexp). L^X is the mean over
    the rows that have at least one positive and one negative, L^Y the same over columns.
    A direction without such anchors contributes 0 (so L_c = ½ L^X if only X has anchors);
    pairs with 0 < r ≤ ``positive_overlap`` are neither positive nor negative.

    Args:
        desc_x: (N', c), desc_y: (M', c) node descriptors (L2-normalised d̂).
        overlap: (N', M') ratios r (tensor, array, or :class:`~riga.model.targets.NodeOverlap`).
        overlap_weighting: ``"linear"`` (paper: r scales the exponent), ``"sqrt"`` (the
            reference code's √r) or ``"none"``.
        normalize: divide each row loss by γ (the reference code's scaling); the paper
            does not.
    Returns:
        scalar tensor.
    """
    ratio = _overlap_ratio(overlap, desc_x)
    d = feature_distance(desc_x, desc_y)
    pos = ratio > positive_overlap
    neg = ratio == 0
    kw = dict(margin_pos=margin_pos, margin_neg=margin_neg, gamma=gamma, overlap_weighting=overlap_weighting,
              normalize=normalize)
    lx = _direction(d, ratio, pos, neg, **kw)
    ly = _direction(d.T, ratio.T, pos.T, neg.T, **kw)
    return 0.5 * (lx + ly)


def _softmax_direction(d: torch.Tensor, ratio: torch.Tensor, pos: torch.Tensor, excluded: torch.Tensor,
                       temperature: float) -> torch.Tensor:
    """Mean over anchor rows with ≥1 positive of −Σ_j w_ij log softmax_j(−d_ij² / τ); 0 if none."""
    rows = pos.any(1)
    if not bool(rows.any()):
        return d.sum() * 0.0
    d, ratio, pos, excluded = d[rows], ratio[rows], pos[rows], excluded[rows]
    logits = torch.where(excluded, torch.full_like(d, _NEG), -(d * d) / temperature)
    log_p = logits - torch.logsumexp(logits, 1, keepdim=True)
    w = torch.where(pos, ratio, torch.zeros_like(ratio))
    w = w / w.sum(1, keepdim=True)
    return -(w * torch.where(pos, log_p, torch.zeros_like(log_p))).sum(1).mean()


def node_softmax_loss(desc_x: torch.Tensor, desc_y: torch.Tensor, overlap, positive_overlap: float = 0.1,
                      temperature: float = 0.1) -> torch.Tensor:
    """Coarse loss as a softmax over the other frame's nodes, ½(L^X + L^Y) (not the paper's).

    For an anchor node i of X with positives E_p (r_ij > ``positive_overlap``)::

        L_i = −Σ_{j∈E_p} (r_ij / Σ_{k∈E_p} r_ik) · log softmax_j(−‖d̂x_i − d̂y_j‖² / τ)

    where the softmax runs over the target nodes that are positives or negatives (r == 0);
    nodes with 0 < r ≤ ``positive_overlap`` are left out of it, as in :func:`circle_loss`.
    A softmax is unchanged when every logit of a row moves by the same amount, so, unlike the
    circle loss with its fixed margins, it cannot be lowered by pushing one frame's
    descriptors away from the other's as a whole: only the ranking of the true partner
    among all of the other frame's nodes counts, which is what the coarse matching uses.

    Args:
        desc_x: (N', c), desc_y: (M', c) node descriptors (L2-normalised d̂).
        overlap: (N', M') ratios r (tensor, array, or :class:`~riga.model.targets.NodeOverlap`).
        temperature: τ on squared distances (for unit vectors −d²/τ = 2cos/τ − 2/τ).
    Returns:
        scalar tensor; 0 with a zero gradient when no node has a positive.
    """
    if not temperature > 0:
        raise ValueError(f"temperature must be > 0, got {temperature!r}")
    ratio = _overlap_ratio(overlap, desc_x)
    d = feature_distance(desc_x, desc_y)
    pos = ratio > positive_overlap
    excluded = (ratio > 0) & ~pos
    lx = _softmax_direction(d, ratio, pos, excluded, temperature)
    ly = _softmax_direction(d.T, ratio.T, pos.T, excluded.T, temperature)
    return 0.5 * (lx + ly)


def node_global_softmax_loss(desc_x: torch.Tensor, desc_y: torch.Tensor, overlap, positive_overlap: float = 0.1,
                             temperature: float = 0.1) -> torch.Tensor:
    """A softmax over *all* node pairs of the two frames at once (not the paper's).

    With P the positive pairs (r_ij > ``positive_overlap``)::

        L = −Σ_{(i,j)∈P} (r_ij / Σ_P r) · log softmax_{(i,j)}(−‖d̂x_i − d̂y_j‖² / τ)

    where the softmax runs over every pair (i, j) of the N'×M' matrix that is a positive or a
    negative (r == 0); pairs with 0 < r ≤ ``positive_overlap`` are left out, as in
    :func:`node_softmax_loss`. That loss ranks each anchor's partner within its own row and
    column, so a pair of two nodes that both lie outside the overlap is in no row's or column's
    softmax: nothing keeps their descriptors apart. The test-time matching keeps the
    num_node_pairs closest pairs of the whole matrix, where those pairs compete with the true
    ones. This term ranks the true pairs above every other pair, so it weighs most at low
    overlap, where most pairs have both nodes outside.
    One logit shift for the whole matrix leaves it unchanged, so a frame-wide offset cannot
    lower it either. ``training.coarse_global_weight`` adds it to the coarse term.

    Args:
        desc_x: (N', c), desc_y: (M', c) node descriptors (L2-normalised d̂).
        overlap: (N', M') ratios r (tensor, array, or :class:`~riga.model.targets.NodeOverlap`).
        temperature: τ on squared distances.
    Returns:
        scalar tensor; 0 with a zero gradient when no pair is positive.
    """
    if not temperature > 0:
        raise ValueError(f"temperature must be > 0, got {temperature!r}")
    ratio = _overlap_ratio(overlap, desc_x)
    d = feature_distance(desc_x, desc_y)
    pos = ratio > positive_overlap
    if not bool(pos.any()):
        return d.sum() * 0.0
    excluded = (ratio > 0) & ~pos
    logits = torch.where(excluded, torch.full_like(d, _NEG), -(d * d) / temperature).reshape(-1)
    log_p = logits - torch.logsumexp(logits, 0)
    w = torch.where(pos, ratio, torch.zeros_like(ratio)).reshape(-1)
    return -(w * torch.where(pos.reshape(-1), log_p, torch.zeros_like(log_p))).sum() / w.sum()


def coarse_loss(desc_x: torch.Tensor, desc_y: torch.Tensor, overlap, training_cfg) -> torch.Tensor:
    """The coarse term chosen by ``training_cfg.coarse_loss`` (circle: the paper's Eq. 16), plus
    ``training_cfg.coarse_global_weight`` × :func:`node_global_softmax_loss` when that is > 0."""
    tc = training_cfg  # validated by RigaConfig.validate: circle | softmax
    if tc.coarse_loss == "softmax":
        loss = node_softmax_loss(desc_x, desc_y, overlap, tc.positive_overlap, tc.coarse_temperature)
    else:
        loss = circle_loss(desc_x, desc_y, overlap, tc.positive_overlap, tc.circle_margin_pos, tc.circle_margin_neg,
                           tc.circle_gamma, tc.circle_overlap_weighting, tc.circle_normalize)
    weight = tc.coarse_global_weight
    if weight > 0:
        loss = loss + weight * node_global_softmax_loss(desc_x, desc_y, overlap, tc.positive_overlap,
                                                        tc.coarse_temperature)
    return loss


def fine_nll(log_z: torch.Tensor, targets, reduction: str = "sum") -> torch.Tensor:
    """Fine-level loss L_f (paper Eq. 20): −Σ log Z over the target entries, mean over pairs.

    Args:
        log_z: (P, V+1, V+1) log confidence matrices (``RigaOutput.log_z``).
        targets: (P, V+1, V+1) bool (``FineTargets.assignment`` or the object itself).
        reduction: ``"sum"`` over the target entries of a pair (Eq. 20), then the mean over
            pairs; ``"mean"``: the mean over all target entries (scale-free, easier to
            balance against the coarse term).
    Returns:
        scalar; 0 (with a zero gradient) when P == 0.
    """
    t = getattr(targets, "assignment", targets)
    t = torch.as_tensor(t, device=log_z.device).bool()
    if t.shape != log_z.shape:
        raise ValueError(f"targets {tuple(t.shape)} do not match log_z {tuple(log_z.shape)}")
    P = log_z.shape[0]
    if P == 0:
        return log_z.sum() * 0.0
    picked = torch.where(t, log_z, torch.zeros_like(log_z))
    if reduction == "mean":
        return -picked.sum() / t.sum().clamp_min(1)
    return -picked.sum() / P


def overlap_loss(logits_x: torch.Tensor, logits_y: torch.Tensor, overlap) -> torch.Tensor:
    """Mean binary cross-entropy of the overlap head's logits over both frames' nodes.

    Label of node i of X: 1 when its vicinity overlaps some vicinity of Y under the ground truth
    (r_ij > 0 for some j, :func:`riga.model.targets.overlap_labels`), else 0; the same for Y. Not in the paper
    (Predator trains overlap scores the same way, on points).

    Args:
        logits_x: (N',), logits_y: (M',) (``FrameDescriptors.overlap``); overlap: (N', M') ratios.
    Returns:
        scalar tensor.
    """
    yx, yy = overlap_labels(_overlap_ratio(overlap, logits_x))
    logits = torch.cat([logits_x, logits_y])
    target = torch.cat([yx, yy]).to(device=logits.device, dtype=logits.dtype)
    return F.binary_cross_entropy_with_logits(logits, target)


class LossTerms(NamedTuple):
    """total = coarse + λ·fine (+ w·overlap with the overlap head; scalar tensors)."""

    total: torch.Tensor
    coarse: torch.Tensor
    fine: torch.Tensor
    overlap: torch.Tensor | None = None


def total_loss(desc_x: torch.Tensor, desc_y: torch.Tensor, overlap, log_z: torch.Tensor, targets,
               fine_weight: float = 1.0, training_cfg=None, fine_reduction: str = "sum", **circle_kw) -> LossTerms:
    """L = L_c + λ L_f.

    Args:
        training_cfg: a :class:`~riga.config.TrainingConfig`; when given, it is the whole
            loss definition, as in training (:func:`coarse_loss`, its fine_weight λ and
            fine_reduction), and fine_weight, fine_reduction and circle_kw are not taken.
        circle_kw: without training_cfg, further :func:`circle_loss` options (positive_overlap,
            margins, γ, overlap_weighting, normalize).
    """
    if training_cfg is not None:
        if circle_kw:
            raise TypeError(f"total_loss: circle options come from training_cfg, got {sorted(circle_kw)} as well")
        coarse = coarse_loss(desc_x, desc_y, overlap, training_cfg)
        fine_weight, fine_reduction = training_cfg.fine_weight, training_cfg.fine_reduction
    else:
        coarse = circle_loss(desc_x, desc_y, overlap, **circle_kw)
    fine = fine_nll(log_z, targets, fine_reduction)
    return LossTerms(coarse + fine_weight * fine, coarse, fine)
