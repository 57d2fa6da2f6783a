"""From a user's cloud to what the network reads: checks, downsampling, oriented normals."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from riga.errors import InputError
from riga.geometry.cloud import PointCloud
from riga.geometry.normals import check_not_degenerate, estimate_normals, orient_normals
from riga.geometry.sampling import voxel_downsample
from riga.model.config import SamplingConfig


@dataclass
class PreparedCloud:
    """A cloud after preprocessing.

    rows: (N,) rows of the user's input cloud that were kept; points/normals: (N, 3).
    """

    rows: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    sensor: np.ndarray | None


def check_units(points: np.ndarray, cfg: SamplingConfig, name: str) -> None:
    """Refuse clouds whose point spacing says they are in other units than the preset.

    If the median distance to the nearest neighbour exceeds half the support radius, a
    support area holds about one point and every descriptor is meaningless; this is what
    a cloud in millimetres with a metre preset looks like.
    """
    sample = points[:: max(1, len(points) // 2000)]
    d, _ = cKDTree(points).query(sample, k=2)
    spacing = float(np.median(d[:, 1]))
    if spacing > 0.5 * cfg.support_radius:
        extent = float(np.ptp(points, axis=0).max())
        if 1.0 <= extent / cfg.support_radius <= 300.0:  # the size fits the preset's units: too few points
            raise InputError(
                f"{name}: too sparse for this preset: {len(points)} points over an extent of {extent:.4g} "
                f"have a median spacing of {spacing:.4g}, more than half the support radius "
                f"{cfg.support_radius:g}; give a denser cloud"
            )
        raise InputError(
            f"{name}: median point spacing {spacing:.4g} is larger than half the support radius "
            f"{cfg.support_radius:g} (cloud extent {extent:.4g}); the cloud is in other units than the "
            "preset expects (metres for indoor/outdoor, unit sphere for object) or far too sparse"
        )


def preprocess(cloud: PointCloud, cfg: SamplingConfig, name: str = "cloud", use_file_normals: bool = False,
               seed: int = 0) -> PreparedCloud:
    """Voxel-downsample, check, and estimate + orient normals (see :mod:`riga.geometry.normals`).

    Normals from the file (``use_file_normals``) are used as they are. The sensor defaults to the cloud's own origin (right for scanner output and 3DMatch
    fragments) under the ``sensor`` rule; the ``centroid`` rule needs no sensor.
    """
    if len(cloud) == 0:
        raise InputError(f"{name} contains no points")
    if not np.all(np.isfinite(cloud.points)):
        raise InputError(f"{name} has non-finite coordinates")
    if len(cloud) < cfg.min_points:
        raise InputError(f"{name} has only {len(cloud)} points; at least {cfg.min_points} are needed")
    check_not_degenerate(cloud.points, name)
    rows = voxel_downsample(cloud.points, cfg.voxel_size)
    if cfg.max_points is not None and len(rows) > cfg.max_points:
        rng = np.random.default_rng(seed)
        rows = np.sort(rng.choice(rows, cfg.max_points, replace=False))
    pts = cloud.points[rows]
    if len(pts) < cfg.min_points:
        raise InputError(
            f"{name} has {len(pts)} points after voxel downsampling at {cfg.voxel_size:g}; "
            f"at least {cfg.min_points} are needed (use a smaller --voxel-size)"
        )
    check_units(pts, cfg, name)
    if use_file_normals and cloud.normals is not None:
        normals = cloud.normals[rows]
        norm = np.linalg.norm(normals, axis=1, keepdims=True)
        if not np.all(np.isfinite(normals)) or np.any(norm < 1e-6):
            raise InputError(f"{name}: the normals in the file are not all finite and non-zero")
        normals = normals / norm  # trusted as oriented by whoever made the file
    else:
        normals = estimate_normals(pts, k=cfg.normal_k, radius=cfg.normal_radius)
        normals = orient_normals(pts, normals, cfg.normal_orientation, cloud.sensor)
    return PreparedCloud(rows=rows, points=pts, normals=normals, sensor=cloud.sensor)
