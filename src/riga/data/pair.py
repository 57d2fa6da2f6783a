"""A registration pair with known ground truth, as every data set yields it."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from riga.geometry.cloud import PointCloud


@dataclass
class RegistrationPair:
    """Two clouds and the ground-truth motion between them.

    Attributes:
        source: the cloud to move (points, optional oriented normals, optional sensor).
        target: the fixed cloud.
        transform: (4, 4) float64 ground truth, ``x_target = R @ x_source + t``.
        overlap: fraction of overlap if known (data-set definition), else None.
        name: a readable identifier (scene, fragment ids, index...).
        meta: anything else a loader knows (benchmark, scene, indices).
    """

    source: PointCloud
    target: PointCloud
    transform: np.ndarray
    overlap: float | None = None
    name: str = ""
    meta: dict = field(default_factory=dict)
