"""How well two clouds agree under a pose: overlap ratio (fitness) and correspondence inliers.

One definition each, used by the pipeline's result, the data generators and the metrics.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from riga.geometry.neighbors import query_workers
from riga.geometry.se3 import transform_points


def overlap_ratio(source: np.ndarray, target: np.ndarray, transform: np.ndarray | None, radius: float) -> float:
    """Fraction of ``source`` points, moved by ``transform``, with a ``target`` point within ``radius``.

    This is Open3D's registration ``fitness`` and the overlap ratio of the 3DMatch protocol.

    Args:
        source: (N, 3); target: (M, 3); transform: (4, 4) or None (the identity).
    Returns:
        a float in [0, 1]; 0 when either cloud is empty.
    """
    src = np.asarray(source, dtype=np.float64)
    tgt = np.asarray(target, dtype=np.float64)
    if len(src) == 0 or len(tgt) == 0:
        return 0.0
    if transform is not None:
        src = transform_points(transform, src)
    d, _ = cKDTree(tgt).query(src, k=1, distance_upper_bound=radius, workers=query_workers())
    return float(np.mean(np.isfinite(d)))


def correspondence_inliers(transform: np.ndarray, source: np.ndarray, target: np.ndarray,
                           threshold: float) -> np.ndarray:
    """(C,) bool: ``‖T x_c − y_c‖ < threshold`` for (C, 3) corresponding rows ``source``, ``target``."""
    return np.linalg.norm(transform_points(transform, source) - np.asarray(target, dtype=np.float64), axis=1) < threshold
