"""Coarse-to-fine correspondence extraction (paper Sec. 3.6).

Coarse: node similarity 1/‖d̂x − d̂y‖, top-K node pairs. Fine: for each node pair,
the similarity of the points in the two vicinities, a slack row and column holding
one learnable value α, log-domain Sinkhorn, and mutual maxima.
"""

from __future__ import annotations

import numbers
from typing import NamedTuple

import torch
from torch import nn

from riga.errors import InputError

# Large finite negative instead of -inf for padded entries: exp() of it is exactly 0 in
# float32/64, and no inf - inf = NaN can appear in the forward or backward pass.
_NEG = -1e4


class NodePairs(NamedTuple):
    """src, tgt: (K,) node indices; score: (K,) similarity 1/‖d̂x − d̂y‖."""

    src: torch.Tensor
    tgt: torch.Tensor
    score: torch.Tensor


class Correspondences(NamedTuple):
    """RIGA's correspondences of one node-pair set: (C,) rows of the two prepared clouds, their
    confidence, and the node pair (0 … P − 1, in the set's order) each came from."""

    src_rows: torch.Tensor
    tgt_rows: torch.Tensor
    confidence: torch.Tensor
    pair: torch.Tensor

    @classmethod
    def empty(cls, device) -> "Correspondences":
        """No correspondences (the FPFH matches alone: ``policies.fpfh_matches.only``)."""
        z = torch.zeros(0, dtype=torch.long, device=device)
        return cls(z, z, torch.zeros(0, dtype=torch.float64, device=device), z)

    @classmethod
    def of(cls, out, pairs: torch.Tensor | None = None) -> "Correspondences":
        """From a :class:`~riga.model.riga.RigaOutput`; with ``pairs`` (P,), the matches of
        those of its node pairs only, numbered and ordered as in ``pairs``."""
        fields = (out.src_rows, out.tgt_rows, out.confidence, out.matches.pair)
        if pairs is None:
            return cls(*fields)
        renumber = torch.full((len(out.node_pairs.src),), -1, dtype=torch.long, device=pairs.device)
        renumber[pairs] = torch.arange(len(pairs), device=pairs.device)
        new = renumber[out.matches.pair]
        keep = torch.nonzero(new >= 0).squeeze(1)
        keep = keep[torch.argsort(new[keep], stable=True)]  # by pair, each pair's matches in order
        return cls(*(f[keep] for f in fields[:3]), new[keep])


def top_node_pairs(desc_x: torch.Tensor, desc_y: torch.Tensor, k: int, prior: torch.Tensor | None = None) -> NodePairs:
    """The K node pairs of highest similarity 1/‖d̂x_i − d̂y_j‖ over all N'×M' pairs.

    Args:
        desc_x: (N', c), desc_y: (M', c) projected node descriptors.
        k: number of pairs (clipped to N'·M').
        prior: optional (N', M') term added to −‖d̂x_i − d̂y_j‖ for the ranking only
            (:func:`overlap_prior`); the scores stay 1/‖d̂x_i − d̂y_j‖.
    """
    dist = torch.cdist(desc_x, desc_y)  # (N', M')
    src, tgt, _ = _best_pairs(-dist if prior is None else prior - dist, k)
    return NodePairs(src, tgt, 1.0 / dist[src, tgt].clamp_min(1e-12))


def _best_pairs(score: torch.Tensor, k: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(rows, cols, values) of the k largest entries of an (N', M') score (k clipped to N'·M')."""
    val, flat = torch.topk(score.reshape(-1), min(int(k), score.numel()))
    m = score.shape[1]
    return flat // m, flat % m, val


def hub_corrected_node_pairs(desc_x: torch.Tensor, desc_y: torch.Tensor, k: int, neighbors: int,
                             prior: torch.Tensor | None = None) -> NodePairs:
    """The K node pairs of lowest hub-corrected distance (CSLS, Conneau et al. 2018):

        c_ij = 2‖d̂x_i − d̂y_j‖ − r_x(i) − r_y(j),

    r_x(i) the mean distance of d̂x_i to its ``neighbors`` nearest target descriptors, r_y(j)
    that of d̂y_j to its nearest source descriptors. A *hub*, a node close to many nodes of
    the other frame, gets a small r and loses the pairs plain distance would give it; a
    distinctive node keeps them. Not in the paper (``matching.node_selection: hub``).

    Args:
        desc_x: (N', c), desc_y: (M', c) projected node descriptors.
        k: number of pairs (clipped to N'·M'); neighbors: clipped to the frame sizes.
        prior: optional (N', M') term added to −c_ij (:func:`overlap_prior`).
    Returns:
        NodePairs with score −c_ij (+ prior; larger is better).
    """
    dist = torch.cdist(desc_x, desc_y)  # (N', M')
    rx = dist.topk(min(int(neighbors), dist.shape[1]), 1, largest=False).values.mean(1, keepdim=True)  # (N', 1)
    ry = dist.topk(min(int(neighbors), dist.shape[0]), 0, largest=False).values.mean(0, keepdim=True)  # (1, M')
    score = rx + ry - 2.0 * dist  # −c
    return NodePairs(*_best_pairs(score if prior is None else score + prior, k))


def overlap_prior(overlap_x: torch.Tensor | None, overlap_y: torch.Tensor | None, weight: float) -> torch.Tensor | None:
    """w · (log σ(o_x,i) + log σ(o_y,j)): (N', M') ranking term from the overlap head's logits
    (``network.overlap_head``, ``matching.overlap_weight`` w), or None when w is 0 or a frame
    has no logits. A node pair whose nodes the head places outside the overlap ranks lower.
    Not in the paper (Predator's overlap scores, used on node pairs).

    Args:
        overlap_x: (N',) logits, overlap_y: (M',) logits (``FrameDescriptors.overlap``).
    """
    if not weight or overlap_x is None or overlap_y is None:
        return None
    f = torch.nn.functional.logsigmoid
    return weight * (f(overlap_x)[:, None] + f(overlap_y)[None, :])


def ranked_node_pairs(desc_x: torch.Tensor, desc_y: torch.Tensor, cfg, k: int | None = None,
                      prior: torch.Tensor | None = None) -> NodePairs:
    """The ``k`` (default ``num_node_pairs``) best node pairs by a
    :class:`~riga.config.MatchingConfig`'s ranking alone, ``distance`` or ``hub``, best
    first; no node consensus. ``prior``: an (N', M') term added to the ranking score
    (:func:`overlap_prior`)."""
    k = cfg.num_node_pairs if k is None else int(k)
    if cfg.node_selection == "hub":
        return hub_corrected_node_pairs(desc_x, desc_y, k, cfg.hub_neighbors, prior)
    return top_node_pairs(desc_x, desc_y, k, prior)


def select_node_pairs(desc_x: torch.Tensor, desc_y: torch.Tensor, cfg, nodes_x: torch.Tensor | None = None,
                      nodes_y: torch.Tensor | None = None, prior: torch.Tensor | None = None) -> NodePairs:
    """Test-time node pairs under a :class:`~riga.config.MatchingConfig`: ``distance``
    (the paper: :func:`top_node_pairs`) or ``hub`` (:func:`hub_corrected_node_pairs`); with
    ``consensus_candidates`` > 0, that many are ranked, the best (1 − ``consensus_share``) ·
    ``num_node_pairs`` stay and :func:`node_consensus` chooses the rest among the others
    (needs the (N', 3) / (M', 3) node positions). ``prior``: as :func:`ranked_node_pairs`."""
    k = cfg.num_node_pairs
    pairs = ranked_node_pairs(desc_x, desc_y, cfg, max(k, cfg.consensus_candidates), prior)
    if cfg.consensus_candidates <= 0 or len(pairs.src) <= k:
        return pairs
    if nodes_x is None or nodes_y is None:
        raise ValueError("matching.consensus_candidates needs the node positions")
    kept = round(k * (1.0 - cfg.consensus_share))  # the best by the ranking stay
    rest = NodePairs(*(t[kept:] for t in pairs))
    chosen = node_consensus(rest, nodes_x, nodes_y, k - kept, cfg.consensus_radius)
    return NodePairs(*(torch.cat([a[:kept], b]) for a, b in zip(pairs, chosen)))


def node_consensus(pairs: NodePairs, nodes_x: torch.Tensor, nodes_y: torch.Tensor, k: int,
                   radius: float) -> NodePairs:
    """The ``k`` of M candidate node pairs that agree best with the others on lengths.

    Two pairs (i, j), (i', j') are compatible to the degree c = max(0, 1 − δ²/σ²),
    δ = |‖x_i − x_i'‖ − ‖y_j − y_j'‖|, σ = ``radius`` (a rigid motion keeps lengths; nodes of
    the two frames are sampled apart, so σ is about the node spacing). The second-order
    score of SC²-PCR, s_a = Σ_b c_ab · (C C)_ab, counts how many pairs agree with both;
    pairs of one right motion share many and rank first. Pairs that use the same source
    or target node are not compatible. Not in the paper (``matching.consensus_candidates``).

    Args:
        pairs: M candidates; nodes_x (N', 3), nodes_y (M', 3) node positions.
    Returns:
        NodePairs of the ``k`` best, their descriptor scores kept, by consensus order.
    """
    px, py = nodes_x[pairs.src], nodes_y[pairs.tgt]  # (M, 3)
    delta = torch.cdist(px, px) - torch.cdist(py, py)
    c = (1.0 - delta.square() / radius ** 2).clamp_min(0.0)
    c = c.masked_fill((pairs.src[:, None] == pairs.src[None, :]) | (pairs.tgt[:, None] == pairs.tgt[None, :]), 0.0)
    score = (c * (c @ c)).sum(1)
    keep = torch.topk(score, k).indices
    return NodePairs(pairs.src[keep], pairs.tgt[keep], pairs.score[keep])


def _marginals(row_mask: torch.Tensor, col_mask: torch.Tensor, dtype) -> tuple[torch.Tensor, ...]:
    P = row_mask.shape[0]
    ones = torch.ones(P, 1, dtype=torch.bool, device=row_mask.device)
    rmask = torch.cat([row_mask, ones], 1)
    cmask = torch.cat([col_mask, ones], 1)
    m = row_mask.sum(1, keepdim=True).to(dtype)
    n = col_mask.sum(1, keepdim=True).to(dtype)
    return rmask, cmask, m, n


def _describe(x) -> str:
    if isinstance(x, torch.Tensor):
        return f"a {tuple(x.shape)} {str(x.dtype).removeprefix('torch.')} tensor"
    return f"an object of type {type(x).__name__}"


def check_sinkhorn_inputs(scores, row_mask, col_mask, iterations) -> None:
    """InputError unless ``scores`` is a (P, R+1, C+1) floating-point tensor, ``row_mask`` and
    ``col_mask`` are (P, R) and (P, C) bool tensors, and ``iterations`` is an integer >= 0."""
    if not (isinstance(scores, torch.Tensor) and scores.dim() == 3 and scores.is_floating_point()
            and scores.shape[1] >= 1 and scores.shape[2] >= 1):
        raise InputError(f"Sinkhorn scores must be a (P, R+1, C+1) floating-point tensor, got {_describe(scores)}")
    P, R, C = scores.shape[0], scores.shape[1] - 1, scores.shape[2] - 1
    for name, mask, n in (("row_mask", row_mask, R), ("col_mask", col_mask, C)):
        if not (isinstance(mask, torch.Tensor) and mask.dtype == torch.bool and tuple(mask.shape) == (P, n)):
            raise InputError(f"Sinkhorn {name} must be a ({P}, {n}) bool tensor for scores of shape "
                             f"{tuple(scores.shape)}, got {_describe(mask)}")
    if isinstance(iterations, bool) or not isinstance(iterations, numbers.Integral) or iterations < 0:
        raise InputError(f"Sinkhorn iterations must be an integer >= 0, got {iterations!r}")


def _cycle(v: torch.Tensor, previous: torch.Tensor, two_back: torch.Tensor | None) -> int:
    """1 when ``v`` equals the previous iterate bit for bit, 2 when it equals the one before
    (a 2-cycle), else 0."""
    if torch.equal(v, previous):
        return 1
    return 2 if two_back is not None and torch.equal(v, two_back) else 0


def sinkhorn_scaling(scores: torch.Tensor, row_mask: torch.Tensor, col_mask: torch.Tensor,
                     iterations: int) -> torch.Tensor:
    """The same iteration as :func:`log_sinkhorn` in the exponential domain.

    u ← μ / (K v), v ← ν / (Kᵀ u) with K = exp(S − rowmax): two batched matrix-vector
    products per step instead of a log-sum-exp over every entry — 3–5x faster forward and
    backward on a CPU (and the products 2x faster than a broadcast multiply-and-sum).
    Subtracting the (detached) row maxima only rescales u, so Z = u K v is unchanged
    at every iteration and no valid row of K underflows; entries far below their row
    maximum (≈ 87 in float32, 700 in float64) get zero mass, as in the log domain to that
    precision. Differentiable; computes in the scores' dtype.

    Without a graph to record (no gradient wanted), the loop stops once v repeats itself
    bit for bit, after one step or after two (the iteration is then a fixed point or a
    2-cycle in the last bit, which float32 reaches after about 30-40 steps): every later
    step is known, so the result is exactly that of all ``iterations`` steps, in a third of
    the time.

    Raises InputError for inputs of other shapes or types (:func:`check_sinkhorn_inputs`).
    """
    check_sinkhorn_inputs(scores, row_mask, col_mask, iterations)
    dtype = scores.dtype
    tiny = torch.finfo(dtype).tiny
    rmask, cmask, m, n = _marginals(row_mask, col_mask, dtype)
    valid = rmask.unsqueeze(2) & cmask.unsqueeze(1)
    S = scores.masked_fill(~valid, float("-inf"))
    rowmax = S.detach().amax(2, keepdim=True)
    S = S - torch.where(torch.isfinite(rowmax), rowmax, torch.zeros_like(rowmax))
    K = S.exp()  # padded entries exactly 0
    total = m + n
    mu = torch.cat([row_mask.to(dtype), n], 1) / total
    nu = torch.cat([col_mask.to(dtype), m], 1) / total
    v = cmask.to(dtype)
    u = mu
    # K v as vᵀ Kᵀ: a batched row-vector product runs about 3x faster than a batched matrix times a
    # column vector on a CPU (measured, torch 2.13, (384, 65, 65) float32), so Kᵀ is kept contiguous
    Kt = K.transpose(1, 2).contiguous()
    watch = not (torch.is_grad_enabled() and scores.requires_grad)  # no graph to keep: stop at a cycle
    before = (None, None)  # (u, v) one and two steps back
    for i in range(1, iterations + 1):  # batched vector-matrix products (no (P, R, C) temporaries)
        u = mu / torch.bmm(v.unsqueeze(1), Kt).squeeze(1).clamp_min(tiny)
        v_next = nu / torch.bmm(u.unsqueeze(1), K).squeeze(1).clamp_min(tiny)
        if watch:
            cycle = _cycle(v_next, v, before[1])
            if cycle:  # every later step repeats: the state after the last one is known exactly
                if cycle == 2 and (iterations - i) % 2:
                    u, v_next = before[0], v
                v = v_next
                break
            before = (u, v)
        v = v_next
    logZ = u.clamp_min(tiny).log().unsqueeze(2) + S + v.clamp_min(tiny).log().unsqueeze(1) + total.log().unsqueeze(2)
    return torch.where(valid & (logZ > _NEG), logZ, torch.full_like(logZ, _NEG))


def log_sinkhorn(scores: torch.Tensor, row_mask: torch.Tensor, col_mask: torch.Tensor, iterations: int) -> torch.Tensor:
    """Log-domain Sinkhorn on slack-augmented score matrices.

    Marginals (SuperGlue): with m valid rows and n valid columns, every valid row and
    column has mass 1/(m+n), the slack row n/(m+n) and the slack column m/(m+n);
    padded rows and columns have mass 0. The result is scaled by (m+n), so valid rows
    and columns of the returned matrix sum to 1 and the slack row/column to n and m.

    Args:
        scores: (P, R+1, C+1), last row and column are the slack.
        row_mask: (P, R) bool, col_mask: (P, C) bool.
        iterations: number of row+column normalisations (paper: 100).
    Returns:
        (P, R+1, C+1) log of the scaled assignment Z; padded entries are ≈ -1e4 (Z = 0).
    Raises:
        InputError: inputs of other shapes or types (:func:`check_sinkhorn_inputs`).
    """
    check_sinkhorn_inputs(scores, row_mask, col_mask, iterations)
    dtype = scores.dtype
    rmask, cmask, m, n = _marginals(row_mask, col_mask, dtype)
    norm = -torch.log(m + n)
    neg = torch.tensor(_NEG, dtype=dtype, device=scores.device)
    log_mu = torch.where(row_mask, norm, neg)
    log_mu = torch.cat([log_mu, torch.log(n) + norm], 1)
    log_nu = torch.where(col_mask, norm, neg)
    log_nu = torch.cat([log_nu, torch.log(m) + norm], 1)
    valid = rmask.unsqueeze(2) & cmask.unsqueeze(1)
    Z = torch.where(valid, scores, neg)
    u = torch.zeros_like(log_mu)
    v = torch.zeros_like(log_nu)
    for _ in range(iterations):
        u = log_mu - torch.logsumexp(Z + v.unsqueeze(1), dim=2)
        v = log_nu - torch.logsumexp(Z + u.unsqueeze(2), dim=1)
    out = Z + u.unsqueeze(2) + v.unsqueeze(1) - norm.unsqueeze(2)
    return torch.where(valid, out, neg)


class SlackMatcher(nn.Module):
    """Similarity ⟨d̂x_u, d̂y_v⟩/√C of vicinity points, slack α, Sinkhorn -> log Z."""

    def __init__(self, slack_init: float = 1.0, iterations: int = 100, mode: str = "scaling"):
        super().__init__()
        if mode not in ("scaling", "log"):
            raise InputError(f"matching.sinkhorn_mode must be 'scaling' or 'log', got {mode!r}")
        self.alpha = nn.Parameter(torch.tensor(float(slack_init)))
        self.iterations = iterations
        self.mode = mode  # "scaling" (exp domain, fast) or "log" (log domain, reference)

    def forward(self, fx: torch.Tensor, fy: torch.Tensor, mask_x: torch.Tensor, mask_y: torch.Tensor) -> torch.Tensor:
        """fx: (P, R, C), fy: (P, Cy, C) grouped point descriptors; masks (P, R), (P, Cy).

        Returns (P, R+1, Cy+1) log confidence matrices. InputError for descriptors of other
        shapes (and masks, see :func:`check_sinkhorn_inputs`).
        """
        if not (isinstance(fx, torch.Tensor) and isinstance(fy, torch.Tensor) and fx.dim() == fy.dim() == 3
                and fx.shape[0] == fy.shape[0] and fx.shape[2] == fy.shape[2]):
            raise InputError(f"SlackMatcher needs descriptors (P, R, C) and (P, Cy, C), got {_describe(fx)} "
                             f"and {_describe(fy)}")
        P, R, C = fx.shape
        S = fx @ fy.transpose(1, 2) / C**0.5
        alpha = self.alpha.to(S.dtype)
        col = alpha.expand(P, R, 1)
        row = alpha.expand(P, 1, fy.shape[1] + 1)
        S = torch.cat([torch.cat([S, col], 2), row], 1)
        if self.mode == "log":
            return log_sinkhorn(S, mask_x, mask_y, self.iterations)
        return sinkhorn_scaling(S, mask_x, mask_y, self.iterations)


class Matches(NamedTuple):
    """pair: (C,) index of the node pair; row, col: (C,) slots in the two vicinities;
    confidence: (C,) Z value of the match."""

    pair: torch.Tensor
    row: torch.Tensor
    col: torch.Tensor
    confidence: torch.Tensor


def mutual_max_matches(log_z: torch.Tensor, mask_x: torch.Tensor, mask_y: torch.Tensor,
                       min_confidence: float = 0.0, slack_rejects: bool = False) -> Matches:
    """Entries of Z that are the maximum of their row and of their column (paper Sec. 3.6).

    By default the maxima are taken over the real (non-slack) block, with the slack only
    shaping the confidences; ``slack_rejects=True`` also drops a match when the slack
    entry of its row or column is larger (a stricter rule that yields no matches from an
    untrained model, whose similarities are all below α).

    Args:
        log_z: (P, R+1, C+1); mask_x: (P, R); mask_y: (P, C).

    The maxima are taken of log Z (exp is monotonic) and only the chosen entries are
    exponentiated: Z itself holds the padded entries' ≈ -1e4, whose exp takes a slow path
    (6x slower than ordinary inputs, 5 ms of a LiDAR pair's matching).
    """
    R, C = mask_x.shape[1], mask_y.shape[1]
    real = log_z[:, :R, :C].masked_fill(~(mask_x.unsqueeze(2) & mask_y.unsqueeze(1)), float("-inf"))
    best_col = real.argmax(2)  # (P, R)
    best_row = real.argmax(1)  # (P, C)
    rows = torch.arange(R, device=log_z.device).unsqueeze(0)
    top = torch.gather(real, 2, best_col.unsqueeze(2)).squeeze(2)  # log Z of the row maxima; -inf where masked
    conf = top.exp()
    mutual = mask_x & top.isfinite() & (torch.gather(best_row, 1, best_col) == rows) & (conf > min_confidence)
    if slack_rejects:
        slack_col = log_z[:, :R, C].exp()
        slack_row = torch.gather(log_z[:, R, :C], 1, best_col).exp()
        mutual &= (conf > slack_col) & (conf > slack_row)
    p, r = torch.nonzero(mutual, as_tuple=True)
    return Matches(p, r, best_col[p, r], conf[p, r])


def row_topk_matches(log_z: torch.Tensor, mask_x: torch.Tensor, mask_y: torch.Tensor, k: int,
                     min_confidence: float = 0.0) -> Matches:
    """The ``k`` largest entries of each valid row of the real block of Z above ``min_confidence``:
    more, less certain correspondences per node pair than mutual maxima (every mutual maximum
    above the floor is among them), for estimators that sift outliers (sc2).

    Args:
        log_z: (P, R+1, C+1); mask_x: (P, R); mask_y: (P, C); k ≥ 1.
    Returns:
        Matches ordered by (pair, row, rank in the row).
    """
    R, C = mask_x.shape[1], mask_y.shape[1]
    real = log_z[:, :R, :C].masked_fill(~(mask_x.unsqueeze(2) & mask_y.unsqueeze(1)), float("-inf"))
    top, col = torch.topk(real, min(int(k), C), dim=2)  # (P, R, k), of log Z as in mutual_max_matches
    conf = top.exp()
    ok = mask_x.unsqueeze(2) & top.isfinite() & (conf > min_confidence)
    p, r, j = torch.nonzero(ok, as_tuple=True)
    return Matches(p, r, col[p, r, j], conf[p, r, j])


def fine_matches(log_z: torch.Tensor, mask_x: torch.Tensor, mask_y: torch.Tensor, cfg) -> Matches:
    """Point correspondences of the node pairs as ``cfg`` (a MatchingConfig) asks: mutual
    maxima (``matches_per_row`` 0, the paper) or the top ``matches_per_row`` of each row."""
    if cfg.matches_per_row > 0:
        return row_topk_matches(log_z, mask_x, mask_y, cfg.matches_per_row, cfg.row_match_min_confidence)
    return mutual_max_matches(log_z, mask_x, mask_y, cfg.min_confidence, cfg.slack_rejects)
