"""Registration metrics (paper appendix; rules as coded in the community repositories).

All functions are pure NumPy. Transforms follow the project convention
``x_target = R @ x_source + t`` stored as (4, 4) ``T``; rotations are (3, 3), translations
(3,). Functions named ``relative_*`` also accept batches (``(..., 3, 3)`` / ``(..., 3)``).

Which RMSE is which (name the one a table shows):

* :func:`rmse_rms` -- RMSE₁ of ModelNet / rotated 3DMatch, the root *mean square* of
  ``‖T̂x − Tx‖`` over the source points.
* :func:`rmse_mean` -- the *mean* distance, which GMCNet's code reports as "RMSE".
* :func:`transformation_residual` -- RMSE₂ (squared) of the 3DMatch registration recall,
  the ground-truth-correspondence RMSE approximated through the 6×6 information matrix.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from riga.errors import InputError
from riga.geometry.se3 import point_distances, transform_points

__all__ = [
    "roc_auc",
    "descriptors_overlap_auc",
    "relative_rotation_error",
    "relative_translation_error",
    "rmse_rms",
    "rmse_mean",
    "inlier_ratio",
    "feature_match_recall",
    "rotated_registration_success",
    "rotation_to_quaternion",
    "transformation_residual",
    "registration_success",
    "kitti_success",
    "ranking_auc",
]


def _as_transform(T: np.ndarray, name: str) -> np.ndarray:
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4):
        raise InputError(f"{name} must be a (4, 4) transform, got shape {T.shape}")
    return T


def _as_points(points: np.ndarray, name: str = "points") -> np.ndarray:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise InputError(f"{name} must be an (N, 3) array, got shape {p.shape}")
    return p


# --------------------------------------------------------------------------- RRE / RTE


def relative_rotation_error(R_gt: np.ndarray, R_est: np.ndarray) -> float | np.ndarray:
    """Relative rotation error in degrees: ``arccos((tr(R_gtᵀ R_est) − 1) / 2)``.

    The arccos argument is clipped to [−1, 1]; the matrices are used as given (no
    re-orthonormalisation, as in Predator's ``rotation_error``).

    Args:
        R_gt: (..., 3, 3) ground-truth rotation(s).
        R_est: (..., 3, 3) estimated rotation(s), same batch shape.
    Returns:
        A float for single (3, 3) inputs, else an (...,) array of degrees.
    """
    A = np.asarray(R_gt, dtype=np.float64)
    B = np.asarray(R_est, dtype=np.float64)
    if A.shape[-2:] != (3, 3) or B.shape[-2:] != (3, 3):
        raise InputError(f"rotations must be (..., 3, 3), got {A.shape} and {B.shape}")
    # tr(Aᵀ B) = sum_ij A_ij B_ij
    tr = np.einsum("...ij,...ij->...", A, B)
    ang = np.degrees(np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0)))
    return float(ang) if np.ndim(ang) == 0 else ang


def relative_translation_error(t_gt: np.ndarray, t_est: np.ndarray) -> float | np.ndarray:
    """Relative translation error ``‖t_gt − t_est‖`` (units of the input, metres).

    Args:
        t_gt: (..., 3) ground-truth translation(s) (a (..., 3, 1) column is accepted).
        t_est: (..., 3) estimated translation(s).
    Returns:
        A float for single inputs, else an (...,) array.
    """
    a = np.asarray(t_gt, dtype=np.float64)
    b = np.asarray(t_est, dtype=np.float64)
    if a.shape[-1] == 1 and a.ndim >= 2 and a.shape[-2] == 3:
        a = a[..., 0]
    if b.shape[-1] == 1 and b.ndim >= 2 and b.shape[-2] == 3:
        b = b[..., 0]
    if a.shape[-1] != 3 or b.shape[-1] != 3:
        raise InputError(f"translations must be (..., 3), got {a.shape} and {b.shape}")
    d = np.linalg.norm(a - b, axis=-1)
    return float(d) if np.ndim(d) == 0 else d


# --------------------------------------------------------------------------- RMSE


def _point_distances(points: np.ndarray, T_gt: np.ndarray, T_est: np.ndarray) -> np.ndarray:
    p = _as_points(points)
    if len(p) == 0:
        raise InputError("RMSE needs at least one source point")
    return point_distances(_as_transform(T_est, "T_est"), _as_transform(T_gt, "T_gt"), p)


def rmse_rms(points: np.ndarray, T_gt: np.ndarray, T_est: np.ndarray) -> float:
    """RMSE₁: root mean square of ``‖T_est x − T_gt x‖`` over the source points.

    Args:
        points: (N, 3) source points x (N ≥ 1).
        T_gt, T_est: (4, 4) ground-truth and estimated source-to-target transforms.
    Returns:
        ``sqrt(mean_i ‖T_est x_i − T_gt x_i‖²)``.
    """
    d = _point_distances(points, T_gt, T_est)
    return float(np.sqrt(np.mean(d * d)))


def rmse_mean(points: np.ndarray, T_gt: np.ndarray, T_est: np.ndarray) -> float:
    """Mean distance ``mean_i ‖T_est x_i − T_gt x_i‖`` -- what GMCNet's code calls "RMSE".

    Args:
        points: (N, 3) source points (N ≥ 1).
        T_gt, T_est: (4, 4) transforms.
    Returns:
        The mean (not root-mean-square) point distance; always ≤ :func:`rmse_rms`.
    """
    return float(np.mean(_point_distances(points, T_gt, T_est)))


def rotated_registration_success(
    points: np.ndarray, T_gt: np.ndarray, T_est: np.ndarray, threshold: float = 0.2
) -> bool:
    """Rotated-3DMatch success (RIGA lineage): ``rmse_rms(points, T_gt, T_est) < threshold``.

    Args:
        points: (N, 3) all source points of the pair.
        T_gt, T_est: (4, 4) transforms.
        threshold: metres (0.2).
    """
    return bool(rmse_rms(points, T_gt, T_est) < threshold)


# --------------------------------------------------------------------------- IR / FMR


def inlier_ratio(
    src_corr: np.ndarray, tgt_corr: np.ndarray, T_gt: np.ndarray, threshold: float = 0.1
) -> float:
    """Fraction of correspondences with ``‖T_gt x − y‖ < threshold`` (strict).

    Args:
        src_corr: (M, 3) source points of the correspondences.
        tgt_corr: (M, 3) matched target points.
        T_gt: (4, 4) ground-truth source-to-target transform.
        threshold: metres (0.1).
    Returns:
        Inlier ratio in [0, 1]; 0.0 when M = 0.
    """
    x = _as_points(src_corr, "src_corr")
    y = _as_points(tgt_corr, "tgt_corr")
    if len(x) != len(y):
        raise InputError(f"src_corr and tgt_corr differ in length: {len(x)} vs {len(y)}")
    if len(x) == 0:
        return 0.0
    d = np.linalg.norm(transform_points(_as_transform(T_gt, "T_gt"), x) - y, axis=1)
    return float(np.mean(d < threshold))


def feature_match_recall(
    inlier_ratios: Sequence[float] | np.ndarray, threshold: float = 0.05, inclusive: bool = False
) -> float:
    """Feature-match recall: fraction of pairs whose inlier ratio exceeds ``threshold``.

    Args:
        inlier_ratios: (P,) per-pair inlier ratios (one scene; average scenes yourself or
            use :func:`riga.evaluation.evaluate.aggregate_feature_matching`).
        threshold: 0.05.
        inclusive: False -> ``IR > threshold`` (paper / Predator, default);
            True -> ``IR ≥ threshold`` (GeoTransformer).
    Returns:
        FMR in [0, 1]; 0.0 for no pairs.
    """
    ir = np.asarray(inlier_ratios, dtype=np.float64).reshape(-1)
    if ir.size == 0:
        return 0.0
    ok = ir >= threshold if inclusive else ir > threshold
    return float(np.mean(ok))


# --------------------------------------------------------------------------- 3DMatch RMSE₂


def rotation_to_quaternion(R: np.ndarray) -> np.ndarray:
    """(3, 3) rotation -> unit quaternion (w, x, y, z) with w ≥ 0.

    Same algorithm as ``transforms3d.quaternions.mat2quat`` (used by the 3DMatch /
    Predator evaluators): the eigenvector of the largest eigenvalue of the symmetric
    Bar-Itzhack matrix K, which is also the best quaternion for a slightly
    non-orthonormal matrix (the benchmark's ground truth is orthonormal to ~1e-4 only).
    """
    M = np.asarray(R, dtype=np.float64)
    if M.shape != (3, 3):
        raise InputError(f"rotation must be (3, 3), got {M.shape}")
    Qxx, Qyx, Qzx, Qxy, Qyy, Qzy, Qxz, Qyz, Qzz = M.flat
    K = (
        np.array(
            [
                [Qxx - Qyy - Qzz, 0, 0, 0],
                [Qyx + Qxy, Qyy - Qxx - Qzz, 0, 0],
                [Qzx + Qxz, Qzy + Qyz, Qzz - Qxx - Qyy, 0],
                [Qyz - Qzy, Qzx - Qxz, Qxy - Qyx, Qxx + Qyy + Qzz],
            ]
        )
        / 3.0
    )
    vals, vecs = np.linalg.eigh(K)  # reads the lower triangle only
    q = vecs[[3, 0, 1, 2], np.argmax(vals)]
    if q[0] < 0:
        q = -q
    return q


def transformation_residual(T_gt: np.ndarray, T_est: np.ndarray, info: np.ndarray) -> float:
    """3DMatch RMSE₂² of an estimate through the 6×6 information matrix (official/Predator).

    ``E = T_gt⁻¹ · T_est`` (general matrix inverse ``np.linalg.inv``, as the reference
    code), ``ξ = (t_E, q_E.xyz)`` with ``q_E`` from :func:`rotation_to_quaternion`
    (w ≥ 0), ``error = ξᵀ · info · ξ / info[0, 0]``.

    Direction: gt.log's record ``i j n`` holds the 4×4 mapping fragment j into fragment
    i's frame; ``T_est`` must be the estimate of that same map (source j -> target i).

    Args:
        T_gt: (4, 4) ground truth (from gt.log).
        T_est: (4, 4) estimate (from est.log).
        info: (6, 6) information matrix (from gt.info).
    Returns:
        The squared-RMSE proxy in m². An all-zero ``info`` (3DLoMatch home_md (23, 25))
        gives NaN, which fails every threshold -- as in the reference code.
    """
    Tg = _as_transform(T_gt, "T_gt")
    Te = _as_transform(T_est, "T_est")
    I6 = np.asarray(info, dtype=np.float64)
    if I6.shape != (6, 6):
        raise InputError(f"info must be a (6, 6) matrix, got shape {I6.shape}")
    E = np.linalg.inv(Tg) @ Te
    q = rotation_to_quaternion(E[:3, :3])
    xi = np.concatenate([E[:3, 3], q[1:]])
    with np.errstate(divide="ignore", invalid="ignore"):
        return float(xi @ I6 @ xi / I6[0, 0])


def registration_success(error: float, threshold: float = 0.2, inclusive: bool = True) -> bool:
    """3DMatch success from a :func:`transformation_residual` value.

    Args:
        error: RMSE₂² in m².
        threshold: the RMSE threshold in metres (0.2); compared against ``threshold²``.
        inclusive: True -> ``error ≤ threshold²`` (official toolbox / Predator, default);
            False -> ``error < threshold²`` (GeoTransformer). NaN always fails.
    """
    t2 = threshold**2
    return bool(error <= t2) if inclusive else bool(error < t2)


def kitti_success(
    rre_deg: float, rte_m: float, rre_threshold: float = 5.0, rte_threshold: float = 2.0
) -> bool:
    """KITTI odometry success: ``RRE < 5°`` and ``RTE < 2 m`` (both strict)."""
    return bool(rre_deg < rre_threshold and rte_m < rte_threshold)


def ranking_auc(positive: np.ndarray, negative: np.ndarray) -> float:
    """Area under the ROC curve of a score: P(a score of ``positive`` > one of ``negative``),
    ties counting half (the Mann-Whitney U statistic over |P|·|N|); NaN if either is empty.

    positive: (P,), negative: (N,) scores.
    """
    pos = np.asarray(positive, dtype=np.float64).reshape(-1)
    neg = np.asarray(negative, dtype=np.float64).reshape(-1)
    if len(pos) == 0 or len(neg) == 0:
        return float("nan")
    return float(np.mean((pos[:, None] > neg[None]) + 0.5 * (pos[:, None] == neg[None])))


def roc_auc(score: np.ndarray, label: np.ndarray) -> float:
    """ROC AUC of scores against bool labels (ties count half; Mann-Whitney U); NaN with one class."""
    from scipy.stats import rankdata

    label = np.asarray(label, dtype=bool)
    npos, nneg = int(label.sum()), int((~label).sum())
    if npos == 0 or nneg == 0:
        return float("nan")
    ranks = rankdata(np.asarray(score, dtype=np.float64))
    return float((ranks[label].sum() - npos * (npos + 1) / 2) / (npos * nneg))


def descriptors_overlap_auc(ds, dt, overlap) -> float:
    """ROC AUC of described frames' overlap logits (``FrameDescriptors.overlap``) against
    :func:`~riga.model.targets.overlap_labels` of ``overlap`` (a NodeOverlap or its ratios), over
    both frames' nodes; NaN without a head or with one class."""
    import torch

    from riga.model.targets import overlap_labels

    if ds.overlap is None:
        return float("nan")
    label = np.concatenate(overlap_labels(overlap))
    return roc_auc(torch.cat([ds.overlap, dt.overlap]).double().cpu().numpy(), label)
