"""The point cloud container passed between riga's layers."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from riga.errors import InputError
from riga.geometry.se3 import rotate_vectors, transform_points


@dataclass(frozen=True)
class PointCloud:
    """Points with optional normals and an optional sensor position.

    Attributes:
        points: (N, 3) float64 coordinates, in the data's own units (metres for scans).
        normals: (N, 3) float64 unit normals, or None when not known.
        sensor: (3,) float64 position of the sensor that saw the points, in the same
            frame, or None when unknown. Used to orient normals consistently.
        colors: (N, 3) float64 in [0, 1], or None. Carried, never used by the method.
    """

    points: np.ndarray
    normals: np.ndarray | None = None
    sensor: np.ndarray | None = None
    colors: np.ndarray | None = None
    extra: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        pts = np.asarray(self.points)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise InputError(f"points must have shape (N, 3), got {pts.shape}")
        if not np.issubdtype(pts.dtype, np.number) or np.issubdtype(pts.dtype, np.complexfloating):
            raise InputError(f"points must be real numbers, got dtype {pts.dtype}")
        object.__setattr__(self, "points", np.ascontiguousarray(pts, dtype=np.float64))
        for name in ("normals", "colors"):
            value = getattr(self, name)
            if value is not None:
                arr = np.ascontiguousarray(np.asarray(value, dtype=np.float64))
                if arr.shape != self.points.shape:
                    raise InputError(f"{name} must have shape {self.points.shape}, got {arr.shape}")
                object.__setattr__(self, name, arr)
        if self.sensor is not None:
            s = np.asarray(self.sensor, dtype=np.float64).reshape(-1)
            if s.shape != (3,) or not np.all(np.isfinite(s)):
                raise InputError(f"sensor must be 3 finite numbers, got {self.sensor!r}")
            object.__setattr__(self, "sensor", s)

    def __len__(self) -> int:
        return int(self.points.shape[0])

    def select(self, index: np.ndarray) -> "PointCloud":
        """The cloud restricted to rows ``index`` (an int array or a boolean mask)."""
        return replace(
            self,
            points=self.points[index],
            normals=None if self.normals is None else self.normals[index],
            colors=None if self.colors is None else self.colors[index],
        )

    def transformed(self, transform: np.ndarray) -> "PointCloud":
        """The cloud moved by the 4x4 rigid ``transform`` (normals rotated, sensor moved).

        An unknown sensor stands for the cloud's own origin (see :mod:`riga.geometry.normals`),
        so the moved cloud's sensor is set to where that origin went.
        """
        T = np.asarray(transform, dtype=np.float64)
        sensor = np.zeros(3) if self.sensor is None else self.sensor
        return replace(
            self,
            points=transform_points(T, self.points),
            normals=None if self.normals is None else rotate_vectors(T[:3, :3], self.normals),
            sensor=transform_points(T, sensor[None])[0],
        )

    def with_normals(self, normals: np.ndarray | None) -> "PointCloud":
        return replace(self, normals=normals)

    def with_sensor(self, sensor: np.ndarray | None) -> "PointCloud":
        return replace(self, sensor=sensor)
