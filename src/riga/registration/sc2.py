"""Second-order spatial compatibility consensus (after Chen et al., SC²-PCR, CVPR 2022).

A rigid motion keeps lengths, so two right correspondences (p_i, q_i), (p_j, q_j) satisfy
‖p_i − p_j‖ ≈ ‖q_i − q_j‖ whatever the pose. Wrong ones agree with a right one only by
chance, and two correspondences that are *both* compatible with many of the same others are
far more likely to be right than a pair that is merely compatible with each other:

1. first-order compatibility ``C_ij = [d_ij < τ]`` with ``d_ij = |‖p_i − p_j‖ − ‖q_i − q_j‖|``
   (and a soft version ``max(0, 1 − d_ij²/τ²)`` for ranking);
2. second-order compatibility ``SC²_ij = C_ij · Σ_k C_ik C_kj``: how many correspondences
   are compatible with both i and j, counted only where i and j agree;
3. seeds: correspondences whose spectral score (leading eigenvector of the soft matrix) is
   the largest within ``τ`` of them in the source (non-maximum suppression), the best
   ``num_seeds`` of them;
4. per seed a consensus set in two stages: its ``k1`` partners of highest SC², then the
   ``k2`` of those most second-order compatible with the seed *inside* that set, weighted by
   the leading eigenvector of their own SC² matrix, and one weighted Procrustes;
5. the hypothesis with most inliers over all correspondences wins, and a few rounds of
   Procrustes on its inliers give the pose.

Memory is bounded: at most ``max_correspondences`` (C) are used; above that a seeded draw
without replacement with probability ∝ confidence keeps C of them. The peak is two (C, C)
float32 matrices (the soft and the hard compatibility, 8 C² bytes: 50 MB at the default
C = 2500, 200 MB at 5000) plus O(num_seeds · C) rows; the pairwise distances are made in
row blocks of 1024 (torch temporaries of 1024 × C floats).
Written from the published description, in NumPy; every step is deterministic for a seed.

``groups`` (RIGA's node pair of each correspondence; not in SC²-PCR): correspondences of one
node pair lie within one vicinity, so a wrong node pair gives several that agree with each
other as well as right ones do. With groups, two correspondences of the same node pair are
not compatible (step 1), and hypotheses rank by how many node pairs have an inlier, then by
inliers (step 5), so a node pair counts once however many correspondences it gives.
"""

from __future__ import annotations

import hashlib
import threading
from dataclasses import dataclass

import numpy as np
import torch

from riga.errors import DegenerateGeometryError, InputError
from riga.geometry.overlap import correspondence_inliers
from riga.geometry.se3 import make_transform, weighted_procrustes

MAX_CORRESPONDENCES = 2500  # default cap; see the module docstring for the memory it implies
_BLOCK = 1024  # rows of the pairwise-distance blocks


@dataclass
class Sc2Result:
    """What the consensus found.

    transformation: (4, 4) float64, x_target ≈ R x_source + t.
    inliers: (C_in,) bool over *all* input correspondences, ‖T p − q‖ < τ.
    used: (C,) indices of the correspondences the consensus ran on (all when C_in ≤ cap).
    seeds: (S,) indices (into the input) of the seeds; hypothesis_inliers: (S,) inliers of
    each seed's pose over the used correspondences.
    consensus_size: inliers of the winning hypothesis, before the final fit.
    """

    transformation: np.ndarray
    inliers: np.ndarray
    used: np.ndarray
    seeds: np.ndarray
    hypothesis_inliers: np.ndarray
    consensus_size: int

    @property
    def num_inliers(self) -> int:
        return int(self.inliers.sum())


def check_correspondences(src: np.ndarray, tgt: np.ndarray, rel_tol: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """(C, 3) float64 copies of ``src``/``tgt``; RigaError when no rigid pose is defined.

    Refused: shapes other than two equal (C, 3), non-finite values, C < 3, and correspondences
    whose source or target points are all on one line (the rotation about it is free).
    """
    src = np.asarray(src, dtype=np.float64)
    tgt = np.asarray(tgt, dtype=np.float64)
    if src.ndim != 2 or src.shape[-1] != 3 or src.shape != tgt.shape:
        raise InputError(f"correspondences must be two (C, 3) arrays, got {src.shape} and {tgt.shape}")
    if len(src) < 3:
        raise InputError(f"sc2 needs at least 3 correspondences, got {len(src)}")
    if not (np.isfinite(src).all() and np.isfinite(tgt).all()):
        raise InputError("correspondences contain NaN or inf")
    for name, x in (("source", src), ("target", tgt)):
        s = np.linalg.svd(x - x.mean(0), compute_uv=False)
        if s[1] <= rel_tol * max(s[0], 1e-300):
            raise DegenerateGeometryError(f"the {name} points of the {len(x)} correspondences are all collinear: "
                                          f"the rotation about that line is undetermined")
    return src, tgt


def subsample(confidence: np.ndarray | None, C: int, cap: int, seed: int) -> np.ndarray:
    """(min(C, cap),) sorted indices: all when C ≤ cap, else a seeded draw without replacement
    with probability ∝ confidence (Efraimidis–Spirakis keys; uniform without confidences)."""
    if C <= cap:
        return np.arange(C, dtype=np.int64)
    rng = np.random.default_rng(seed)
    w = np.ones(C) if confidence is None else np.asarray(confidence, dtype=np.float64)
    w = np.where(np.isfinite(w) & (w > 0), w, 1e-12)
    keys = np.log(rng.random(C)) / w
    return np.sort(np.argsort(-keys, kind="stable")[:cap]).astype(np.int64)


def compatibility(src: np.ndarray, tgt: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
    """First-order compatibility of C correspondences.

    src, tgt: (C, 3). Returns soft (C, C) float32 ``max(0, 1 − d²/τ²)`` and hard (C, C)
    float32 ``[d < τ]`` with zero diagonals, d the length difference above.
    """
    C = len(src)
    s32 = torch.as_tensor((src - src.mean(0)).astype(np.float32))
    t32 = torch.as_tensor((tgt - tgt.mean(0)).astype(np.float32))
    soft = np.empty((C, C), dtype=np.float32)
    out = torch.from_numpy(soft)  # filled block by block: torch temporaries stay (_BLOCK, C)
    inv = 1.0 / float(tau) ** 2
    for a in range(0, C, _BLOCK):
        b = min(C, a + _BLOCK)
        d = torch.cdist(s32[a:b], s32) - torch.cdist(t32[a:b], t32)
        out[a:b] = (1.0 - d.square_() * inv).clamp_(min=0.0)
    np.fill_diagonal(soft, 0)
    return soft, (soft > 0).astype(np.float32)


def _matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` through torch, on the thread pool the network has just used. NumPy's BLAS keeps
    its own pool: with torch's threads still spinning after the matching step the two fought
    over the cores, and SC² took 0.14-0.19 s instead of 0.035 s on some runs, on 2 cores
    (docs/results.md). Products of the 0/1 compatibility matrices are integer counts, exact in
    float32 whatever the summation order."""
    return torch.matmul(torch.from_numpy(a), torch.from_numpy(b)).numpy()


def leading_eigenvector(M: np.ndarray, iterations: int = 10) -> np.ndarray:
    """Power iteration on non-negative symmetric matrices, batched.

    M: (..., n, n) -> (..., n) non-negative, unit-norm (zeros for a zero matrix).
    """
    v = np.ones(M.shape[:-1], dtype=M.dtype)
    for _ in range(iterations):
        v = _matmul(M, v[..., None])[..., 0]
        v = v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), np.float32(1e-12))
    return v


def select_seeds(score: np.ndarray, src: np.ndarray, radius: float, num_seeds: int) -> np.ndarray:
    """Non-maximum suppression: correspondences whose ``score`` is the largest among those
    within ``radius`` of their source point (ties: the lower index wins), best ``num_seeds``.

    score: (C,); src: (C, 3). Returns (S,) indices, best first.
    """
    from scipy.spatial import cKDTree

    C = len(score)
    order = np.lexsort((np.arange(C), -score))  # rank 0 = best
    rank = np.empty(C, dtype=np.int64)
    rank[order] = np.arange(C)
    pairs = cKDTree(src).query_pairs(float(radius), output_type="ndarray")  # (P, 2), i < j
    best_near = rank.copy()  # the best rank within the radius, itself included
    np.minimum.at(best_near, pairs[:, 0], rank[pairs[:, 1]])
    np.minimum.at(best_near, pairs[:, 1], rank[pairs[:, 0]])
    keep = best_near == rank
    seeds = order[keep[order]]
    return seeds[: int(num_seeds)]


def seed_hypotheses(src: np.ndarray, tgt: np.ndarray, hard: np.ndarray, seeds: np.ndarray, k1: int, k2: int):
    """One pose per seed from its second-order consensus set.

    src, tgt: (C, 3) float64; hard: (C, C) float32 first-order compatibility; seeds: (S,).
    Stage 1: the seed and its k1 − 1 partners of highest SC² (``C ⊙ C²`` row of the seed).
    Stage 2: of those, the seed and the k2 − 1 of highest SC² with the seed within the set,
    weighted by the leading eigenvector of the set's own SC² matrix. Returns R (S, 3, 3),
    t (S, 3) float64 and the (S, k2) indices of the sets.
    """
    C = len(src)
    k1, k2 = min(int(k1), C), min(int(k2), int(k1), C)
    rows = hard[seeds]  # (S, C)
    sc2 = rows * _matmul(rows, hard)  # (S, C): SC² of each seed with every correspondence
    sc2[np.arange(len(seeds)), seeds] = np.inf  # the seed belongs to its own set
    idx1 = np.argsort(-sc2, axis=1, kind="stable")[:, :k1]  # (S, k1), seed first
    local = hard[idx1[:, :, None], idx1[:, None, :]]  # (S, k1, k1)
    local_sc2 = local * _matmul(local, local)
    row = local_sc2[:, 0].copy()  # the seed's row inside its set
    row[:, 0] = np.inf
    pick = np.argsort(-row, axis=1, kind="stable")[:, :k2]  # (S, k2)
    idx2 = np.take_along_axis(idx1, pick, 1)
    sub = np.take_along_axis(np.take_along_axis(local_sc2, pick[:, :, None], 1), pick[:, None, :], 2)
    w = leading_eigenvector(sub)  # (S, k2)
    w = np.where(w.sum(1, keepdims=True) > 0, w, 1.0)  # a set with no SC² support: uniform
    S, Tt = torch.as_tensor(src[idx2]), torch.as_tensor(tgt[idx2])
    R, t = weighted_procrustes(S, Tt, torch.as_tensor(w.astype(np.float64)))
    return R.numpy(), t.numpy(), idx2


def _residuals(R: np.ndarray, t: np.ndarray, src: np.ndarray, tgt: np.ndarray) -> np.ndarray:
    """R (S, 3, 3), t (S, 3); src, tgt (C, 3) -> (S, C) ‖R p + t − q‖."""
    return np.linalg.norm(np.einsum("sij,cj->sci", R, src) + t[:, None] - tgt[None], axis=-1)


_MEMO_LOCK = threading.Lock()
_MEMO: dict = {}  # the last seed stage: {"key": digest, "value": (R, t, seeds)}


def seed_stage(s: np.ndarray, q: np.ndarray, groups: np.ndarray | None, inlier_threshold: float,
               num_seeds: int, k1: int, k2: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Steps 1–4 on the used correspondences: (R (S, 3, 3), t (S, 3), seeds (S,)), read-only.

    s, q: (C, 3) float64; groups: (C,) or None. The last result is kept, keyed by the inputs'
    bytes, so hypothesis verification (:func:`riga.registration.verify.sc2_hypotheses`) reads
    the seed hypotheses of the consensus it follows instead of computing them again.
    """
    h = hashlib.sha1()
    for a in (s, q) + (() if groups is None else (np.ascontiguousarray(groups),)):
        h.update(np.ascontiguousarray(a).tobytes())
    h.update(repr((groups is None, float(inlier_threshold), int(num_seeds), int(k1), int(k2))).encode())
    key = h.digest()
    with _MEMO_LOCK:
        if _MEMO.get("key") == key:
            return _MEMO["value"]
    soft, hard = compatibility(s, q, inlier_threshold)
    if groups is not None:
        same = groups[:, None] == groups[None, :]
        soft[same] = 0.0
        hard[same] = 0.0
        del same
    score = leading_eigenvector(soft)
    del soft
    seeds = select_seeds(score, s, inlier_threshold, num_seeds)
    R, t, _ = seed_hypotheses(s, q, hard, seeds, k1, k2)
    for a in (R, t, seeds):
        a.setflags(write=False)
    with _MEMO_LOCK:
        _MEMO.update(key=key, value=(R, t, seeds))
    return R, t, seeds


def sc2_consensus(src: np.ndarray, tgt: np.ndarray, confidence: np.ndarray | None = None, *,
                  inlier_threshold: float = 0.1, num_seeds: int = 100, k1: int = 30, k2: int = 20,
                  max_correspondences: int = MAX_CORRESPONDENCES, refine_iterations: int = 5,
                  seed: int = 0, groups: np.ndarray | None = None) -> Sc2Result:
    """SC² consensus pose of correspondences (see the module docstring).

    Args:
        src, tgt: (C, 3) corresponding source and target points, C ≥ 3, not all collinear.
        confidence: (C,) non-negative weights of the draw above ``max_correspondences``.
        inlier_threshold: τ, in the points' units: the compatibility, NMS and inlier radius.
        num_seeds: most seeds (hypotheses); k1, k2: sizes of the two consensus stages.
        max_correspondences: the cap C on what the consensus runs on (memory 8 C² bytes).
        refine_iterations: rounds of Procrustes on the winner's inliers.
        seed: seeds the draw above the cap; nothing else is random.
        groups: (C,) node-pair id of each correspondence, or None (module docstring).
    Raises:
        InputError / DegenerateGeometryError (RigaError) for unusable correspondences.
    """
    src, tgt = check_correspondences(src, tgt)
    if inlier_threshold <= 0 or num_seeds < 1 or k2 < 3 or k1 < k2 or max_correspondences < 3:
        raise InputError(f"sc2 needs inlier_threshold > 0, num_seeds >= 1, k1 >= k2 >= 3 and "
                         f"max_correspondences >= 3; got {inlier_threshold}, {num_seeds}, {k1}, {k2}, "
                         f"{max_correspondences}")
    if confidence is not None and np.shape(confidence) != (len(src),):
        raise InputError(f"confidence must have shape ({len(src)},), got {np.shape(confidence)}")
    if groups is not None and np.shape(groups) != (len(src),):
        raise InputError(f"groups must have shape ({len(src)},), got {np.shape(groups)}")
    used = subsample(confidence, len(src), int(max_correspondences), seed)
    s, q = src[used], tgt[used]
    g = None if groups is None else np.asarray(groups)[used]
    R, t, seeds = seed_stage(s, q, g, inlier_threshold, num_seeds, k1, k2)
    res = _residuals(R, t, s, q)  # (S, C)
    inl = res < inlier_threshold
    counts = inl.sum(1)
    # most inliers; ties by the smaller truncated residual sum, then by seed rank
    trunc = np.where(inl, res, inlier_threshold).sum(1)
    keys = [np.arange(len(seeds)), trunc, -counts]
    if groups is not None:  # first: most node pairs with an inlier
        _, gi = np.unique(g, return_inverse=True)
        hit = np.zeros((len(seeds), int(gi.max()) + 1), dtype=bool)
        rows, cols = np.nonzero(inl)
        hit[rows, gi[cols]] = True
        keys.append(-hit.sum(1))
    best = int(np.lexsort(tuple(keys))[0])
    Rb, tb = torch.as_tensor(np.array(R[best])), torch.as_tensor(np.array(t[best]))
    S_all, T_all = torch.as_tensor(src), torch.as_tensor(tgt)
    for _ in range(int(refine_iterations)):
        m = ((S_all @ Rb.T + tb) - T_all).norm(dim=-1) < inlier_threshold
        if int(m.sum()) < 3:
            break
        Rb, tb = weighted_procrustes(S_all[m], T_all[m])
    T = make_transform(Rb.numpy(), tb.numpy())
    final = correspondence_inliers(T, src, tgt, inlier_threshold)
    return Sc2Result(T, final, used, used[seeds], counts, int(counts[best]))
