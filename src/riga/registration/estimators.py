"""Pose from correspondences: RANSAC (Open3D), weighted SVD, local-to-global (RANSAC-free);
refinement of a pose on the clouds themselves (point-to-plane ICP, coarse to fine); and the
choice among several refined candidates (RANSAC's pose and the best node-pair poses).

All estimators take source/target correspondence points (C, 3) and return a
:class:`PoseEstimate` with ``x_target ≈ R @ x_source + t``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch

from riga.errors import InputError
from riga.geometry.se3 import make_transform, weighted_procrustes


class PoseEstimate(NamedTuple):
    """transformation: (4, 4) float64; inliers: (C,) bool under ``inlier_threshold``."""

    transformation: np.ndarray
    inliers: np.ndarray

    @property
    def num_inliers(self) -> int:
        return int(self.inliers.sum())


def _check(src: np.ndarray, tgt: np.ndarray, need: int) -> tuple[np.ndarray, np.ndarray]:
    src = np.asarray(src, dtype=np.float64)
    tgt = np.asarray(tgt, dtype=np.float64)
    if src.shape != tgt.shape or src.ndim != 2 or src.shape[1] != 3:
        raise InputError(f"correspondences must be two (C, 3) arrays, got {src.shape} and {tgt.shape}")
    if len(src) < need:
        raise InputError(f"pose estimation needs at least {need} correspondences, got {len(src)}")
    return src, tgt


def inliers_under(T: np.ndarray, src: np.ndarray, tgt: np.ndarray, threshold: float) -> np.ndarray:
    """(C,) bool: ‖T x − y‖ < threshold."""
    return np.linalg.norm(src @ T[:3, :3].T + T[:3, 3] - tgt, axis=1) < threshold


def estimate_svd(src: np.ndarray, tgt: np.ndarray, weights: np.ndarray | None = None,
                 inlier_threshold: float = 0.05) -> PoseEstimate:
    """Weighted Procrustes on all correspondences (for clean correspondences only)."""
    src, tgt = _check(src, tgt, 3)
    w = None if weights is None else torch.as_tensor(np.asarray(weights, dtype=np.float64))
    R, t = weighted_procrustes(torch.as_tensor(src), torch.as_tensor(tgt), w)
    T = make_transform(R.numpy(), t.numpy())
    return PoseEstimate(T, inliers_under(T, src, tgt, inlier_threshold))


def estimate_ransac(
    src: np.ndarray,
    tgt: np.ndarray,
    distance_threshold: float = 0.05,
    max_iterations: int = 50000,
    confidence: float = 0.999,
    ransac_n: int = 3,
    edge_length: float = 0.9,
    seed: int = 0,
) -> PoseEstimate:
    """Open3D ``registration_ransac_based_on_correspondence``.

    Since Open3D 0.12 the convergence criteria are ``(max_iteration, confidence)``; the
    RIGA lineage's legacy ``(50000, 1000)`` now means confidence 1.0, which disables early
    stopping. Here the confidence is a probability (default 0.999), so RANSAC stops once
    it is that sure, and ``max_iterations`` only bounds the worst case.
    """
    import open3d as o3d

    src, tgt = _check(src, tgt, ransac_n)
    reg = o3d.pipelines.registration
    o3d.utility.random.seed(int(seed))
    ps = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(src))
    pt = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(tgt))
    idx = np.arange(len(src), dtype=np.int32)
    corr = o3d.utility.Vector2iVector(np.stack([idx, idx], 1))
    result = reg.registration_ransac_based_on_correspondence(
        ps, pt, corr, float(distance_threshold),
        reg.TransformationEstimationPointToPoint(False), int(ransac_n),
        [reg.CorrespondenceCheckerBasedOnEdgeLength(float(edge_length)),
         reg.CorrespondenceCheckerBasedOnDistance(float(distance_threshold))],
        reg.RANSACConvergenceCriteria(int(max_iterations), float(confidence)),
    )
    T = np.asarray(result.transformation, dtype=np.float64).copy()
    return PoseEstimate(T, inliers_under(T, src, tgt, distance_threshold))


def _local_hypotheses(src: np.ndarray, tgt: np.ndarray, groups: np.ndarray, w: np.ndarray,
                      inlier_threshold: float, min_correspondences: int):
    """One weighted Procrustes per node pair -> R (G, 3, 3), t (G, 3), score (G,) (inliers over
    all correspondences, ties broken by confidence), or None when no group is large enough."""
    C = len(src)
    ids, inverse, counts = np.unique(groups, return_inverse=True, return_counts=True)
    usable = counts >= min_correspondences
    if not usable.any():
        return None
    S, Tt, W = torch.as_tensor(src), torch.as_tensor(tgt), torch.as_tensor(w)
    G, L = int(usable.sum()), int(counts[usable].max())
    slot = np.full(len(ids), -1)
    slot[usable] = np.arange(G)
    order = np.argsort(inverse, kind="stable")
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    pos = np.empty(C, dtype=np.int64)
    pos[order] = np.arange(C) - np.repeat(start, counts)
    keep = slot[inverse] >= 0
    bs = torch.zeros(G, L, 3, dtype=torch.float64)
    bt = torch.zeros(G, L, 3, dtype=torch.float64)
    bw = torch.zeros(G, L, dtype=torch.float64)
    gi, pi = torch.as_tensor(slot[inverse][keep]), torch.as_tensor(pos[keep])
    bs[gi, pi], bt[gi, pi], bw[gi, pi] = S[keep], Tt[keep], W[keep]
    R, t = weighted_procrustes(bs, bt, bw)  # (G, 3, 3), (G, 3)
    moved = torch.einsum("gij,cj->gci", R, S) + t.unsqueeze(1)
    inl = (moved - Tt.unsqueeze(0)).norm(dim=-1) < inlier_threshold  # (G, C)
    score = inl.sum(1).double() + 1e-6 * (inl.double() * W).sum(1)
    return R, t, score


def _groups_and_weights(C: int, groups, weights) -> tuple[np.ndarray, np.ndarray]:
    w = np.ones(C) if weights is None else np.asarray(weights, dtype=np.float64)
    groups = np.asarray(groups)
    if groups.shape != (C,):
        raise InputError(f"groups must have shape ({C},), got {groups.shape}")
    return groups, w


def local_hypotheses(src: np.ndarray, tgt: np.ndarray, groups: np.ndarray, weights: np.ndarray | None = None,
                     inlier_threshold: float = 0.1, top: int = 5, min_correspondences: int = 3) -> list[np.ndarray]:
    """The ``top`` node-pair poses (GeoTransformer's local hypotheses) with most inliers.

    src, tgt: (C, 3) correspondences; groups: (C,) node-pair id of each; weights: (C,).
    Returns up to ``top`` (4, 4) poses, best first (fewer when fewer node pairs have
    ``min_correspondences``).
    """
    src, tgt = _check(src, tgt, 3)
    groups, w = _groups_and_weights(len(src), groups, weights)
    hyp = _local_hypotheses(src, tgt, groups, w, inlier_threshold, min_correspondences)
    if hyp is None:
        return []
    R, t, score = hyp
    best = torch.argsort(score, descending=True)[: int(top)]
    return [make_transform(R[i].numpy(), t[i].numpy()) for i in best.tolist()]


def estimate_local_to_global(
    src: np.ndarray,
    tgt: np.ndarray,
    groups: np.ndarray,
    weights: np.ndarray | None = None,
    inlier_threshold: float = 0.1,
    min_correspondences: int = 3,
    refine_iterations: int = 5,
) -> PoseEstimate:
    """RANSAC-free local-to-global registration (GeoTransformer's LGR).

    One weighted Procrustes per node pair (the correspondences of one ``groups`` id, at
    least ``min_correspondences``), keep the hypothesis with most inliers over all
    correspondences, then ``refine_iterations`` rounds of weighted SVD on its inliers.

    Args:
        src, tgt: (C, 3) correspondences; groups: (C,) node-pair id of each;
        weights: (C,) confidences (uniform if None).
    """
    src, tgt = _check(src, tgt, 3)
    groups, w = _groups_and_weights(len(src), groups, weights)
    S, Tt, W = torch.as_tensor(src), torch.as_tensor(tgt), torch.as_tensor(w)
    hyp = _local_hypotheses(src, tgt, groups, w, inlier_threshold, min_correspondences)
    if hyp is not None:
        R, t, score = hyp
        best = int(score.argmax())
        Rb, tb = R[best], t[best]
    else:
        Rb, tb = weighted_procrustes(S, Tt, W)
    for _ in range(refine_iterations):
        inl = ((S @ Rb.T + tb) - Tt).norm(dim=-1) < inlier_threshold
        if inl.sum() < 3:
            break
        Rb, tb = weighted_procrustes(S[inl], Tt[inl], W[inl])
    T = make_transform(Rb.numpy(), tb.numpy())
    return PoseEstimate(T, inliers_under(T, src, tgt, inlier_threshold))


def refine_icp(source: np.ndarray, target: np.ndarray, target_normals: np.ndarray, init: np.ndarray,
               thresholds, max_iterations: int = 30) -> np.ndarray:
    """Open3D point-to-plane ICP from ``init``, once per distance threshold, in the order given.

    source: (N, 3); target, target_normals: (M, 3); init: (4, 4). Decreasing thresholds
    (e.g. 0.2, 0.1, 0.05 m) run coarse to fine: the first, wide pass pulls in a rough
    estimate that one narrow pass would leave where it is. Returns the (4, 4) float64 pose.
    """
    import open3d as o3d

    thresholds = [float(x) for x in thresholds]
    if not thresholds or min(thresholds) <= 0:
        raise InputError(f"ICP thresholds must be positive, got {thresholds}")
    reg = o3d.pipelines.registration
    s = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(source, dtype=np.float64)))
    t = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(target, dtype=np.float64)))
    t.normals = o3d.utility.Vector3dVector(np.asarray(target_normals, dtype=np.float64))
    T = np.asarray(init, dtype=np.float64)
    for thr in thresholds:
        res = reg.registration_icp(s, t, thr, T, reg.TransformationEstimationPointToPlane(),
                                   reg.ICPConvergenceCriteria(max_iteration=int(max_iterations)))
        T = np.asarray(res.transformation, dtype=np.float64).copy()
    return T


def select_refined(candidates, refine, src: np.ndarray, tgt: np.ndarray, inlier_threshold: float):
    """Refine every candidate pose and keep the one with most correspondence inliers.

    candidates: (4, 4) poses, preferred first (ties keep the earlier); refine: pose -> pose
    (e.g. coarse-to-fine ICP); src, tgt: (C, 3) correspondences. Counting inliers *after*
    refinement lets a local hypothesis that ICP pulls into the right basin beat a RANSAC pose
    with a few more, but spurious, inliers. Returns (pose, index of the winning candidate).
    """
    best, best_n, best_i = None, -1, -1
    for i, T in enumerate(candidates):
        Ti = refine(T)
        n = int(inliers_under(Ti, src, tgt, inlier_threshold).sum())
        if n > best_n:
            best, best_n, best_i = Ti, n, i
    if best is None:
        raise InputError("select_refined needs at least one candidate pose")
    return best, best_i
