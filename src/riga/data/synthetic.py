"""Synthetic training data: procedural meshes, a virtual Kinect, fragments and pairs.

No real training set is reachable, so riga makes its own: procedurally generated
indoor rooms and objects (:func:`make_room`, :func:`make_object`, or user meshes
through :func:`load_mesh_file`) are ray-cast by a virtual depth camera
(:func:`scan`) with a Kinect-v1-like noise model (:class:`DepthNoise`), consecutive
views are fused into 3DMatch-like fragments (:func:`make_fragment`), and fragments or
object views become :class:`~riga.data.pair.RegistrationPair` (:func:`make_indoor_pair`,
:func:`make_object_pair`, :class:`SyntheticPairs`). Everything is deterministic given
a seed (or a ``numpy.random.Generator``).

Conventions
-----------
* World frame of rooms: z up, floor at z = 0, the room occupies x, y >= 0.
* Cameras are OpenCV/Open3D pinholes: x right, y down, z forward; a ``camera_pose``
  is the (4, 4) camera-to-world transform. ``depth`` is the z coordinate in the
  camera frame (what a Kinect reports), not the range along the ray.
* Transforms follow riga's rule ``x_target = R @ x_source + t``.
* Every mesh is a set of closed solids with outward triangle winding; the free-space
  test for cameras relies on it (a camera is in free space when every probe ray hits
  a surface from its outer side).

Noise model (:class:`DepthNoise`), tuned against 50 real Kinect frames of 7-Scenes
(``compare_with_real``):

* axial noise ``sigma(z) = a + b (z - z0)^2`` (Nguyen, Izadi & Lovell 2012:
  a = 1.2 mm, b = 1.9 mm/m^2, z0 = 0.4 m), Gaussian, optionally spatially correlated
  (the Kinect block matcher smooths its disparity over a window);
* lateral noise: each ray leaves through a pixel position jittered by a Gaussian of
  ``lateral_px`` pixels but its depth is reported at the nominal pixel;
* disparity quantisation: ``1/z`` is rounded to a lattice of step ``quant_k``
  (so that ``dz ~ quant_k z^2``), then depth is rounded to millimetres like the
  16-bit PNGs. The real 7-Scenes frames sit on exactly such a lattice with
  ``quant_k = 2.897e-3 / m`` (11 mm steps at 2 m, 26 mm at 3 m);
* missing returns: the projector shadow (rays from a projector ``shadow_baseline``
  to the side of the camera that cannot reach the surface point, the main source
  of Kinect holes at depth edges), invalidation near depth discontinuities,
  grazing-angle dropout (probability ramps from 0 at ``grazing_start_deg`` to 1 at
  ``grazing_end_deg``), random single-pixel dropout and random hole blobs (dark or
  specular patches); optional flying pixels at edges; range limits 0.4-4.5 m.

Overlap of indoor pairs is the Predator definition: the fraction of *source* points
that have a target point within 3.75 cm after the ground-truth transform
(``meta["overlap_target"]`` holds the same fraction for the target).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, NamedTuple, Sequence

import numpy as np

from riga.data.pair import RegistrationPair
from riga.errors import DataGenerationError, InputError
from riga.geometry.cloud import PointCloud
from riga.geometry.overlap import overlap_ratio
from riga.geometry.sampling import sample_triangles, voxel_downsample
from riga.geometry.se3 import (
    axis_angle_to_matrix,
    euler_to_matrix,
    inverse_transform,
    make_transform,
    random_rotation,
    rotate_vectors,
    transform_points,
)

__all__ = [
    "Intrinsics",
    "KINECT",
    "DepthNoise",
    "Scan",
    "RayScene",
    "as_scene",
    "make_room",
    "make_object",
    "load_mesh_file",
    "normalize_mesh",
    "sample_surface",
    "scan",
    "look_at_pose",
    "camera_pose_from_angles",
    "random_camera_pose",
    "random_trajectory",
    "make_fragment",
    "make_single_view",
    "overlap_ratio",
    "make_indoor_pair",
    "make_object_pair",
    "SyntheticPairs",
    "depth_statistics",
    "synthetic_frames",
    "load_depth_png",
    "compare_with_real",
]

VOXEL = 0.025
OVERLAP_RADIUS = 0.0375


# ----------------------------------------------------------------------------- camera


class Intrinsics(NamedTuple):
    """Pinhole intrinsics (pixels). Pixel (u, v) looks along ((u - cx)/fx, (v - cy)/fy, 1)."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def scaled(self, s: float) -> "Intrinsics":
        """The same field of view at ``s`` times the resolution."""
        w, h = max(1, int(round(self.width * s))), max(1, int(round(self.height * s)))
        sx, sy = w / self.width, h / self.height
        return Intrinsics(self.fx * sx, self.fy * sy, (self.cx + 0.5) * sx - 0.5, (self.cy + 0.5) * sy - 0.5, w, h)


#: Kinect v1 depth camera as in 7-Scenes / 3DMatch (the real frames use these numbers).
KINECT = Intrinsics(585.0, 585.0, 320.0, 240.0, 640, 480)


@dataclass(frozen=True)
class DepthNoise:
    """Kinect-v1-like depth noise and missing returns (see the module docstring).

    Set a field to 0 to switch that effect off; :meth:`none` is a perfect sensor
    (range limits only).
    """

    axial_a: float = 0.0012  # m
    axial_b: float = 0.0019  # m / m^2
    axial_z0: float = 0.4  # m
    axial_scale: float = 0.8  # multiplies sigma(z); 0.8 with the smoothing below matches 7-Scenes
    correlation_px: float = 2.0  # std of the Gaussian smoothing of the noise field (pixels); 0 = white
    lateral_px: float = 0.3  # std of the ray jitter (pixels)
    quant_k: float = 2.897e-3  # disparity lattice step on 1/z (1/m); 0 = no quantisation
    quant_phase: float = 0.80  # lattice offset (fraction of a step), fitted to 7-Scenes
    round_mm: bool = True
    min_depth: float = 0.4
    max_depth: float = 4.5
    grazing_start_deg: float = 65.0
    grazing_end_deg: float = 85.0
    shadow_baseline: float = 0.075  # projector offset along camera +x (m); 0 = no shadows
    edge_threshold: float = 0.04  # relative depth jump (dz / z) that is a discontinuity
    edge_px: int = 1  # half-width of the band invalidated around a discontinuity
    edge_drop: float = 0.3  # probability a pixel of that band is invalid
    flying_pixels: float = 0.0  # probability an edge pixel gets a depth between fg and bg
    dropout: float = 0.004  # random single-pixel dropout probability
    blob_px: float = 4.0  # grazing/edge dropouts come in blobs of about this size (pixels); 0 = per pixel
    invalid_right_px: int = 8  # Kinect v1 frames have no depth in their last 8 columns
    holes_per_frame: float = 8.0  # Poisson mean number of hole blobs per 640x480 frame
    hole_radius_px: tuple[float, float] = (4.0, 30.0)

    @classmethod
    def none(cls, min_depth: float = 0.4, max_depth: float = 4.5) -> "DepthNoise":
        """A perfect sensor: no noise, no quantisation, no dropout (range limits kept)."""
        return cls(
            axial_scale=0.0, lateral_px=0.0, quant_k=0.0, round_mm=False, min_depth=min_depth,
            max_depth=max_depth, grazing_start_deg=90.0, grazing_end_deg=90.0, shadow_baseline=0.0,
            edge_drop=0.0, flying_pixels=0.0, dropout=0.0, holes_per_frame=0.0, invalid_right_px=0,
        )

    def sigma(self, z: np.ndarray) -> np.ndarray:
        """Axial noise std (m) at depth ``z`` (m)."""
        z = np.asarray(z, dtype=np.float64)
        return self.axial_scale * (self.axial_a + self.axial_b * (z - self.axial_z0) ** 2)

    def quantize(self, z: np.ndarray) -> np.ndarray:
        """Disparity-lattice quantisation (and millimetre rounding) of depths ``z`` > 0."""
        z = np.asarray(z, dtype=np.float64)
        out = z
        if self.quant_k > 0:
            with np.errstate(divide="ignore", invalid="ignore"):
                n = np.round(1.0 / z / self.quant_k - self.quant_phase)
                out = 1.0 / ((n + self.quant_phase) * self.quant_k)
        if self.round_mm:
            out = np.round(out * 1000.0) / 1000.0
        return out


@dataclass
class Scan:
    """One rendered depth frame.

    Attributes:
        depth: (H, W) float64 depth in metres, 0 where there is no return.
        points: (N, 3) valid points, in ``frame`` ("camera" or "world").
        normals: (N, 3) true surface normals of the mesh, flipped toward the sensor.
        pixels: (N, 2) int (row, column) of each point.
        cos_incidence: (N,) |cos| of the angle between the viewing ray and the surface.
        ranges: (N,) distance from the sensor to each point.
        sensor: (3,) sensor position in ``frame`` (the origin for "camera").
        pose: (4, 4) camera-to-world.
        frame: "camera" or "world".
    """

    depth: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    pixels: np.ndarray
    cos_incidence: np.ndarray
    ranges: np.ndarray
    sensor: np.ndarray
    pose: np.ndarray
    frame: str = "camera"

    def cloud(self) -> PointCloud:
        return PointCloud(self.points, sensor=self.sensor, extra={"true_normals": self.normals})


# ----------------------------------------------------------------------------- meshes


class _Builder:
    """Accumulates closed triangle solids (numpy arrays) and builds one mesh."""

    def __init__(self) -> None:
        self.V: list[np.ndarray] = []
        self.F: list[np.ndarray] = []
        self.n = 0

    def add(self, V: np.ndarray, F: np.ndarray, T: np.ndarray | None = None) -> None:
        V = np.asarray(V, dtype=np.float64)
        F = np.asarray(F, dtype=np.int64)
        if T is not None:
            T = np.asarray(T, dtype=np.float64)
            V = V @ T[:3, :3].T + T[:3, 3]
            if np.linalg.det(T[:3, :3]) < 0:
                F = F[:, ::-1]
        self.V.append(V)
        self.F.append(F + self.n)
        self.n += len(V)

    def extend(self, other: "_Builder", T: np.ndarray | None = None) -> None:
        for V, F in other.parts():
            self.add(V, F, T)

    def parts(self):
        off = 0
        for V, F in zip(self.V, self.F):
            yield V, F - off
            off += len(V)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        if not self.V:
            return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
        return np.concatenate(self.V), np.concatenate(self.F)

    def mesh(self):
        import open3d as o3d

        V, F = self.arrays()
        m = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(V), o3d.utility.Vector3iVector(F.astype(np.int32)))
        m.compute_triangle_normals()
        return m


_PRIM_CACHE: dict = {}


def _prim(kind: str, res: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """Unit primitives with outward winding: box [-.5,.5]^3, cylinder / cone radius 1
    height 1 centred on z in [-.5, .5], sphere radius 1, torus (R=1, r=0.3)."""
    key = (kind, res)
    if key not in _PRIM_CACHE:
        import open3d as o3d

        G = o3d.geometry.TriangleMesh
        if kind == "box":
            m = G.create_box(1.0, 1.0, 1.0)
            shift = np.array([0.5, 0.5, 0.5])
        elif kind == "cylinder":
            m = G.create_cylinder(1.0, 1.0, res, 1)
            shift = np.zeros(3)
        elif kind == "cone":
            m = G.create_cone(1.0, 1.0, res, 1)
            shift = np.array([0.0, 0.0, 0.5])
        elif kind == "sphere":
            m = G.create_sphere(1.0, max(res // 2, 4))
            shift = np.zeros(3)
        elif kind == "torus":
            m = G.create_torus(1.0, 0.3, res, max(res // 2, 6))
            shift = np.zeros(3)
        else:  # pragma: no cover - internal
            raise ValueError(kind)
        _PRIM_CACHE[key] = (np.asarray(m.vertices) - shift, np.asarray(m.triangles, dtype=np.int64))
    return _PRIM_CACHE[key]


def _rz(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _T(center=(0.0, 0.0, 0.0), size=(1.0, 1.0, 1.0), R=None) -> np.ndarray:
    """Affine: scale by ``size`` then rotate by ``R`` then move to ``center``."""
    A = np.diag(np.asarray(size, dtype=np.float64))
    if R is not None:
        A = np.asarray(R) @ A
    T = np.eye(4)
    T[:3, :3] = A
    T[:3, 3] = center
    return T


def _box(b: _Builder, lo, hi, T: np.ndarray | None = None) -> None:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    V, F = _prim("box")
    M = _T((lo + hi) / 2, np.maximum(hi - lo, 1e-4))
    b.add(V, F, M if T is None else T @ M)


def _cyl(b: _Builder, center, radius, height, T=None, res=20, kind="cylinder") -> None:
    V, F = _prim(kind, res)
    M = _T(center, (radius, radius, height))
    b.add(V, F, M if T is None else T @ M)


def _sphere(b: _Builder, center, radius, T=None, res=16) -> None:
    V, F = _prim("sphere", res)
    M = _T(center, (radius, radius, radius))
    b.add(V, F, M if T is None else T @ M)


def _place(x: float, y: float, yaw: float, z: float = 0.0) -> np.ndarray:
    return make_transform(_rz(yaw), (x, y, z))


# Furniture builders: local frame, footprint [-w/2, w/2] x [-d/2, d/2] on the floor,
# back side at -y. They return (builder, support surfaces [(x0, x1, y0, y1, z)]).


def _table(rng, w=None, d=None, h=None):
    b = _Builder()
    w = w or rng.uniform(0.7, 1.8)
    d = d or rng.uniform(0.6, 1.0)
    h = h or rng.uniform(0.70, 0.78)
    th = rng.uniform(0.025, 0.05)
    _box(b, (-w / 2, -d / 2, h - th), (w / 2, d / 2, h))
    leg = rng.uniform(0.04, 0.07)
    inset = rng.uniform(0.02, 0.1)
    round_legs = rng.random() < 0.4
    for sx in (-1, 1):
        for sy in (-1, 1):
            cx, cy = sx * (w / 2 - inset - leg / 2), sy * (d / 2 - inset - leg / 2)
            if round_legs:
                _cyl(b, (cx, cy, (h - th) / 2), leg / 2, h - th)
            else:
                _box(b, (cx - leg / 2, cy - leg / 2, 0), (cx + leg / 2, cy + leg / 2, h - th))
    if rng.random() < 0.5:  # apron
        a = 0.08
        _box(b, (-w / 2 + inset, -d / 2 + inset, h - th - a), (w / 2 - inset, -d / 2 + inset + 0.02, h - th))
        _box(b, (-w / 2 + inset, d / 2 - inset - 0.02, h - th - a), (w / 2 - inset, d / 2 - inset, h - th))
    return b, [(-w / 2, w / 2, -d / 2, d / 2, h)]


def _chair(rng):
    b = _Builder()
    s = rng.uniform(0.4, 0.5)
    h = rng.uniform(0.42, 0.48)
    _box(b, (-s / 2, -s / 2, h - 0.04), (s / 2, s / 2, h))
    leg = 0.035
    for sx in (-1, 1):
        for sy in (-1, 1):
            cx, cy = sx * (s / 2 - leg), sy * (s / 2 - leg)
            _box(b, (cx - leg / 2, cy - leg / 2, 0), (cx + leg / 2, cy + leg / 2, h - 0.04))
    bh = rng.uniform(0.35, 0.5)
    _box(b, (-s / 2, -s / 2, h), (s / 2, -s / 2 + 0.04, h + bh))
    return b, []


def _shelf(rng):
    b = _Builder()
    w = rng.uniform(0.6, 1.6)
    d = rng.uniform(0.28, 0.42)
    h = rng.uniform(1.0, 2.1)
    t = 0.025
    _box(b, (-w / 2, -d / 2, 0), (-w / 2 + t, d / 2, h))
    _box(b, (w / 2 - t, -d / 2, 0), (w / 2, d / 2, h))
    _box(b, (-w / 2, -d / 2, 0), (w / 2, -d / 2 + 0.01, h))  # back
    n = int(rng.integers(2, 6))
    surfaces = []
    for i in range(n + 1):
        z = 0.05 + i * (h - 0.05 - t) / n
        _box(b, (-w / 2 + t, -d / 2, z), (w / 2 - t, d / 2, z + t))
        if i < n:
            surfaces.append((-w / 2 + t, w / 2 - t, -d / 2 + 0.01, d / 2, z + t))
        else:
            surfaces.append((-w / 2, w / 2, -d / 2, d / 2, z + t))
    _box(b, (-w / 2, -d / 2, 0), (w / 2, d / 2, 0.05))
    return b, surfaces


def _cabinet(rng):
    b = _Builder()
    w = rng.uniform(0.5, 1.6)
    d = rng.uniform(0.4, 0.6)
    h = rng.uniform(0.6, 1.1)
    _box(b, (-w / 2, -d / 2, 0.08), (w / 2, d / 2, h))
    _box(b, (-w / 2 + 0.03, -d / 2 + 0.03, 0), (w / 2 - 0.03, d / 2 - 0.05, 0.08))  # plinth
    ndoor = max(1, int(round(w / rng.uniform(0.35, 0.6))))
    dw = w / ndoor
    drawers = rng.random() < 0.4
    for i in range(ndoor):
        x0 = -w / 2 + i * dw + 0.005
        x1 = x0 + dw - 0.01
        rows = int(rng.integers(2, 5)) if drawers else 1
        for r in range(rows):
            z0 = 0.1 + r * (h - 0.12) / rows
            z1 = z0 + (h - 0.12) / rows - 0.01
            _box(b, (x0, d / 2, z0), (x1, d / 2 + 0.015, z1))
            hx = (x0 + x1) / 2 if drawers else (x1 - 0.05 if i % 2 == 0 else x0 + 0.05)
            hz = (z0 + z1) / 2 if drawers else z1 - 0.12
            _box(b, (hx - 0.04, d / 2 + 0.015, hz - 0.01), (hx + 0.04, d / 2 + 0.04, hz + 0.01))
    top = rng.random() < 0.5
    if top:
        _box(b, (-w / 2 - 0.01, -d / 2, h), (w / 2 + 0.01, d / 2 + 0.03, h + 0.03))
    return b, [(-w / 2, w / 2, -d / 2, d / 2, h + (0.03 if top else 0.0))]


def _sofa(rng):
    b = _Builder()
    w = rng.uniform(1.4, 2.4)
    d = rng.uniform(0.8, 1.0)
    sh = rng.uniform(0.38, 0.45)
    arm = rng.uniform(0.12, 0.22)
    ah = sh + rng.uniform(0.1, 0.25)
    bh = rng.uniform(0.75, 0.95)
    _box(b, (-w / 2, -d / 2, 0.08), (w / 2, d / 2, sh - 0.1))
    _box(b, (-w / 2, -d / 2, 0.08), (w / 2, -d / 2 + 0.2, bh))
    _box(b, (-w / 2, -d / 2, 0.08), (-w / 2 + arm, d / 2, ah))
    _box(b, (w / 2 - arm, -d / 2, 0.08), (w / 2, d / 2, ah))
    nc = int(rng.integers(2, 4))
    cw = (w - 2 * arm) / nc
    for i in range(nc):
        x0 = -w / 2 + arm + i * cw + 0.01
        _box(b, (x0, -d / 2 + 0.2, sh - 0.1), (x0 + cw - 0.02, d / 2, sh))
        _box(b, (x0, -d / 2 + 0.2, sh), (x0 + cw - 0.02, -d / 2 + 0.32, bh - 0.05))
    for sx in (-1, 1):
        for sy in (-1, 1):
            _cyl(b, (sx * (w / 2 - 0.06), sy * (d / 2 - 0.06), 0.04), 0.025, 0.08)
    return b, []


def _bed(rng):
    b = _Builder()
    w = rng.uniform(0.9, 1.8)
    L = rng.uniform(1.9, 2.1)
    _box(b, (-w / 2, -L / 2, 0), (w / 2, L / 2, 0.3))
    _box(b, (-w / 2 + 0.02, -L / 2 + 0.02, 0.3), (w / 2 - 0.02, L / 2 - 0.02, 0.5))
    _box(b, (-w / 2, -L / 2, 0), (w / 2, -L / 2 + 0.06, rng.uniform(0.8, 1.1)))
    _box(b, (-w / 2 + 0.1, -L / 2 + 0.1, 0.5), (-0.03, -L / 2 + 0.5, 0.62))  # pillows
    _box(b, (0.03, -L / 2 + 0.1, 0.5), (w / 2 - 0.1, -L / 2 + 0.5, 0.62))
    return b, []


def _lamp(rng):
    b = _Builder()
    h = rng.uniform(1.2, 1.8)
    _cyl(b, (0, 0, 0.015), 0.15, 0.03)
    _cyl(b, (0, 0, h / 2), 0.015, h, res=10)
    r = rng.uniform(0.15, 0.25)
    _cyl(b, (0, 0, h + 0.1), r, 0.25, kind="cone")
    return b, []


def _bin(rng):
    b = _Builder()
    r = rng.uniform(0.12, 0.3)
    h = rng.uniform(0.3, 1.0)
    _cyl(b, (0, 0, h / 2), r, h, res=24)
    return b, [(-r * 0.6, r * 0.6, -r * 0.6, r * 0.6, h)]


def _plant(rng):
    b = _Builder()
    r = rng.uniform(0.12, 0.25)
    h = rng.uniform(0.2, 0.45)
    _cyl(b, (0, 0, h / 2), r, h, res=20)
    _sphere(b, (0, 0, h + r * 1.2), r * rng.uniform(1.2, 2.0))
    return b, []


def _crates(rng):
    b = _Builder()
    z = 0.0
    surfaces = []
    for _ in range(int(rng.integers(1, 4))):
        w, d, h = rng.uniform(0.25, 0.7, size=3)
        yaw = rng.uniform(-0.3, 0.3)
        M = _place(rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), yaw, z)
        _box(b, (-w / 2, -d / 2, 0), (w / 2, d / 2, h), M)
        z += h
        surfaces = [(-w / 4, w / 4, -d / 4, d / 4, z)]
    return b, surfaces


def _ball(rng):
    b = _Builder()
    r = rng.uniform(0.1, 0.35)
    _sphere(b, (0, 0, r), r, res=24)
    return b, []


def _column(rng, height):
    b = _Builder()
    r = rng.uniform(0.12, 0.3)
    _cyl(b, (0, 0, height / 2), r, height, res=32)
    return b, []


_WALL_FURNITURE = {"shelf": _shelf, "cabinet": _cabinet, "sofa": _sofa, "bed": _bed, "table": _table}
_FREE_FURNITURE = {"table": _table, "chair": _chair, "lamp": _lamp, "bin": _bin, "plant": _plant,
                   "crates": _crates, "ball": _ball}


def _clutter(rng, b: _Builder, surf, T: np.ndarray, density: float) -> None:
    x0, x1, y0, y1, z = surf
    area = max(x1 - x0, 0) * max(y1 - y0, 0)
    n = rng.poisson(density * area + 0.3)
    for _ in range(int(min(n, 12))):
        kind = rng.choice(["box", "box", "book", "cyl", "sphere", "cone", "monitor"], p=[0.25, 0.1, 0.2, 0.2, 0.1, 0.05, 0.1])
        x, y = rng.uniform(x0, x1), rng.uniform(y0, y1)
        M = T @ _place(x, y, rng.uniform(-math.pi, math.pi), z)
        if kind == "box":
            s = rng.uniform(0.05, 0.3, size=3) * np.array([1, 1, 0.8])
            _box(b, (-s[0] / 2, -s[1] / 2, 0), (s[0] / 2, s[1] / 2, s[2]), M)
        elif kind == "book":
            M = T @ _place(x, y, rng.uniform(-0.2, 0.2), z)
            for k in range(int(rng.integers(2, 8))):
                th, hh, dd = rng.uniform(0.02, 0.05), rng.uniform(0.15, 0.3), rng.uniform(0.12, 0.22)
                _box(b, (k * 0.05, -dd / 2, 0), (k * 0.05 + th, dd / 2, hh), M)
        elif kind == "cyl":
            r, h = rng.uniform(0.03, 0.08), rng.uniform(0.06, 0.3)
            _cyl(b, (0, 0, h / 2), r, h, M, res=16)
        elif kind == "sphere":
            r = rng.uniform(0.03, 0.1)
            _sphere(b, (0, 0, r), r, M, res=12)
        elif kind == "cone":
            r, h = rng.uniform(0.04, 0.1), rng.uniform(0.08, 0.25)
            _cyl(b, (0, 0, h / 2), r, h, M, res=16, kind="cone")
        else:  # monitor
            w = rng.uniform(0.4, 0.6)
            _box(b, (-0.1, -0.08, 0), (0.1, 0.08, 0.02), M)
            _box(b, (-0.02, -0.02, 0.02), (0.02, 0.02, 0.12), M)
            _box(b, (-w / 2, -0.03, 0.12), (w / 2, 0.0, 0.12 + w * 0.6), M)


def _overlaps(rect, rects, margin=0.05) -> bool:
    x0, x1, y0, y1 = rect
    for a0, a1, b0, b1 in rects:
        if x0 < a1 + margin and a0 < x1 + margin and y0 < b1 + margin and b0 < y1 + margin:
            return True
    return False


def _footprint(b: _Builder, T: np.ndarray) -> tuple[float, float, float, float]:
    V, _ = b.arrays()
    P = transform_points(T, V)
    return float(P[:, 0].min()), float(P[:, 0].max()), float(P[:, 1].min()), float(P[:, 1].max())


def _room_builder(
    rng: np.random.Generator,
    size_range: tuple[float, float] = (3.0, 8.0),
    height_range: tuple[float, float] = (2.4, 3.2),
    n_furniture: tuple[int, int] | None = None,
    l_shape_prob: float = 0.35,
    interior_wall_prob: float = 0.3,
    clutter_density: float = 6.0,
    details: bool = True,
) -> _Builder:
    b = _Builder()
    W, D = rng.uniform(*size_range, size=2)
    H = rng.uniform(*height_range)
    t = 0.1
    _box(b, (-t, -t, -t), (W + t, D + t, 0))  # floor
    _box(b, (-t, -t, H), (W + t, D + t, H + t))  # ceiling
    _box(b, (-t, -t, 0), (0, D + t, H))
    _box(b, (W, -t, 0), (W + t, D + t, H))
    _box(b, (0, -t, 0), (W, 0, H))
    _box(b, (0, D, 0), (W, D + t, H))
    occupied: list[tuple[float, float, float, float]] = []
    # wall segments: (x0, y0, x1, y1, inward yaw) where furniture may stand with its back
    walls = [(0, 0, W, 0, 0.0), (W, 0, W, D, math.pi / 2), (W, D, 0, D, math.pi), (0, D, 0, 0, -math.pi / 2)]
    if rng.random() < l_shape_prob:  # a solid block in one corner -> L-shaped room
        a, c = W * rng.uniform(0.3, 0.5), D * rng.uniform(0.3, 0.5)
        cx, cy = int(rng.integers(2)), int(rng.integers(2))
        x0, x1 = (0, a) if cx == 0 else (W - a, W)
        y0, y1 = (0, c) if cy == 0 else (D - c, D)
        _box(b, (x0, y0, 0), (x1, y1, H))
        occupied.append((x0, x1, y0, y1))
        # its two faces into the room
        fx = x1 if cx == 0 else x0
        fy = y1 if cy == 0 else y0
        walls.append((fx, y0, fx, y1, -math.pi / 2 if cx == 0 else math.pi / 2))
        walls.append((x0, fy, x1, fy, 0.0 if cy == 0 else math.pi))
    if rng.random() < interior_wall_prob:  # a partition wall with a doorway
        along_x = rng.random() < 0.5
        L, S = (W, D) if along_x else (D, W)
        pos = S * rng.uniform(0.35, 0.65)
        length = L * rng.uniform(0.4, 0.8)
        start = 0.0 if rng.random() < 0.5 else L - length
        door0 = start + rng.uniform(0.1, max(length - 1.0, 0.11))
        for s0, s1 in ((start, door0), (door0 + 0.9, start + length)):
            if s1 - s0 > 0.05:
                if along_x:
                    _box(b, (s0, pos - 0.05, 0), (s1, pos + 0.05, H))
                    occupied.append((s0, s1, pos - 0.05, pos + 0.05))
                else:
                    _box(b, (pos - 0.05, s0, 0), (pos + 0.05, s1, H))
                    occupied.append((pos - 0.05, pos + 0.05, s0, s1))
        if along_x:
            _box(b, (door0, pos - 0.05, 2.05), (door0 + 0.9, pos + 0.05, H))
        else:
            _box(b, (pos - 0.05, door0, 2.05), (pos + 0.05, door0 + 0.9, H))
    if details:
        for x0, y0, x1, y1, yaw in walls:  # skirting boards, door/window frames, pictures, radiators
            L = math.hypot(x1 - x0, y1 - y0)
            if L < 0.3:
                continue
            M = _place(x0, y0, math.atan2(y1 - y0, x1 - x0))  # local x along the wall, +y into the room
            _box(b, (0, 0, 0), (L, 0.012, 0.08), M)
            for _ in range(int(rng.poisson(0.35 * L + 0.5))):
                kind = rng.choice(["picture", "window", "door", "radiator", "switch"], p=[0.35, 0.25, 0.15, 0.15, 0.1])
                if kind == "picture":
                    w, h = rng.uniform(0.2, 1.2), rng.uniform(0.2, 0.9)
                    s, z = rng.uniform(0, max(L - w, 0.01)), rng.uniform(1.0, max(H - h - 0.2, 1.01))
                    _box(b, (s, 0, z), (s + w, rng.uniform(0.01, 0.04), z + h), M)
                elif kind in ("window", "door"):
                    w = rng.uniform(0.7, 1.6) if kind == "window" else rng.uniform(0.8, 1.0)
                    z0, z1 = (rng.uniform(0.7, 1.0), min(H - 0.2, 2.3)) if kind == "window" else (0.0, 2.05)
                    s = rng.uniform(0, max(L - w, 0.01))
                    f, p = 0.06, rng.uniform(0.015, 0.03)
                    _box(b, (s, 0, z0), (s + f, p, z1), M)
                    _box(b, (s + w - f, 0, z0), (s + w, p, z1), M)
                    _box(b, (s, 0, z1 - f), (s + w, p, z1), M)
                    if kind == "window":
                        _box(b, (s - 0.05, 0, z0 - 0.03), (s + w + 0.05, 0.15, z0), M)  # sill
                        _box(b, (s + w / 2 - 0.02, 0, z0), (s + w / 2 + 0.02, p * 0.6, z1), M)
                    else:
                        _box(b, (s + 0.8 * w, 0, 1.0), (s + 0.8 * w + 0.12, 0.06, 1.03), M)  # handle
                elif kind == "radiator":
                    w = rng.uniform(0.5, 1.4)
                    s = rng.uniform(0, max(L - w, 0.01))
                    for k in range(int(w / 0.06)):
                        _box(b, (s + k * 0.06, 0.03, 0.15), (s + k * 0.06 + 0.04, 0.11, 0.75), M)
                else:
                    s = rng.uniform(0, max(L - 0.1, 0.01))
                    _box(b, (s, 0, 1.05), (s + 0.08, 0.015, 1.13), M)
        for _ in range(int(rng.integers(0, 3))):  # ceiling lamps
            x, y = rng.uniform(0.5, W - 0.5), rng.uniform(0.5, D - 0.5)
            r = rng.uniform(0.1, 0.35)
            if rng.random() < 0.5:
                _cyl(b, (x, y, H - 0.04), r, 0.08)
            else:
                _cyl(b, (x, y, H - 0.3), 0.01, 0.6, res=8)
                _sphere(b, (x, y, H - 0.6 - r * 0.5), r * 0.6)
    area = W * D
    n_lo, n_hi = n_furniture if n_furniture is not None else (3, int(4 + area / 3.5))
    n = int(rng.integers(n_lo, max(n_hi, n_lo) + 1))
    for _ in range(n):
        for _try in range(15):
            if rng.random() < 0.55:
                name = str(rng.choice(list(_WALL_FURNITURE)))
                fb, surfs = _WALL_FURNITURE[name](rng)
                x0, y0, x1, y1, yaw = walls[int(rng.integers(len(walls)))]
                V, _ = fb.arrays()
                dmin = -V[:, 1].min()
                s = rng.uniform(0.0, 1.0)
                px, py = x0 + s * (x1 - x0), y0 + s * (y1 - y0)
                nrm = np.array([-math.sin(yaw), math.cos(yaw)])
                gap = rng.uniform(0.0, 0.03)
                px, py = px + nrm[0] * (dmin + gap), py + nrm[1] * (dmin + gap)
                M = _place(px, py, yaw + rng.normal(0, 0.01))
            else:
                name = str(rng.choice(list(_FREE_FURNITURE)))
                fb, surfs = _FREE_FURNITURE[name](rng)
                M = _place(rng.uniform(0.3, W - 0.3), rng.uniform(0.3, D - 0.3), rng.uniform(-math.pi, math.pi))
            fp = _footprint(fb, M)
            if fp[0] < -0.01 or fp[2] < -0.01 or fp[1] > W + 0.01 or fp[3] > D + 0.01 or _overlaps(fp, occupied):
                continue
            occupied.append(fp)
            b.extend(fb, M)
            if name == "table" and rng.random() < 0.6:  # chairs around a table
                V, _ = fb.arrays()
                hw, hd = V[:, 0].max(), V[:, 1].max()
                for side in range(4):
                    if rng.random() < 0.5:
                        continue
                    cb, _ = _chair(rng)
                    off = [(0, hd + 0.25, math.pi), (0, -hd - 0.25, 0.0), (hw + 0.25, 0, math.pi / 2), (-hw - 0.25, 0, -math.pi / 2)][side]
                    Mc = M @ _place(off[0], off[1], off[2] + rng.normal(0, 0.2))
                    fpc = _footprint(cb, Mc)
                    if fpc[0] > 0 and fpc[2] > 0 and fpc[1] < W and fpc[3] < D and not _overlaps(fpc, occupied[:-1], 0.0):
                        b.extend(cb, Mc)
            for sf in surfs:
                _clutter(rng, b, sf, M, clutter_density)
            break
    if rng.random() < 0.15:
        cb, _ = _column(rng, H)
        M = _place(rng.uniform(0.5, W - 0.5), rng.uniform(0.5, D - 0.5), 0.0)
        if not _overlaps(_footprint(cb, M), occupied):
            b.extend(cb, M)
    return b


def make_room(
    rng: np.random.Generator | int | None = None,
    size_range: tuple[float, float] = (3.0, 8.0),
    height_range: tuple[float, float] = (2.4, 3.2),
    n_furniture: tuple[int, int] | None = None,
    l_shape_prob: float = 0.35,
    interior_wall_prob: float = 0.3,
    clutter_density: float = 6.0,
    details: bool = True,
):
    """A random indoor room as one ``open3d.geometry.TriangleMesh`` (metres, z up).

    A box room of ``size_range`` x ``size_range`` x ``height_range`` (floor, ceiling and
    walls are 10 cm solid slabs), optionally L-shaped (a solid block in one corner)
    and/or split by a partition wall with a doorway; wall details (skirting boards,
    door and window frames, pictures, radiators, switches, ceiling lamps); furniture
    made of boxes, cylinders, cones and spheres (tables with chairs, chairs,
    shelves, cabinets, sofas, beds, lamps, bins, plants, crates, balls, columns),
    against the walls or free-standing; clutter (boxes, books, cups, balls,
    monitors) on tables, shelves and cabinets. Deterministic given ``rng``.
    """
    rng = np.random.default_rng(rng)
    return _room_builder(
        rng, size_range, height_range, n_furniture, l_shape_prob, interior_wall_prob, clutter_density, details
    ).mesh()


def make_object(rng: np.random.Generator | int | None = None, n_parts: tuple[int, int] = (1, 4), shear: float = 0.25):
    """A random closed object from primitives, normalised into the unit sphere.

    Parts (boxes, cylinders, cones, frusta, spheres/ellipsoids, tori) with random
    anisotropic sizes, rotations and offsets are united (overlapping solids; the
    inner faces are invisible to scans and culled by :func:`sample_surface`), and
    the whole is randomly sheared and scaled. The result is centred on its bounding
    box and scaled so that its farthest vertex lies on the unit sphere.
    """
    rng = np.random.default_rng(rng)
    b = _Builder()
    k = int(rng.integers(n_parts[0], n_parts[1] + 1))
    anchor = np.zeros(3)
    for i in range(k):
        kind = str(rng.choice(["box", "box", "cylinder", "cone", "frustum", "sphere", "torus"]))
        size = rng.uniform(0.2, 1.0, size=3)
        if rng.random() < 0.4:
            size[1] = size[0]
        R = random_rotation(rng) if rng.random() < 0.7 else np.eye(3)
        center = anchor + (rng.normal(0, 0.35, size=3) if i else 0.0)
        if kind == "frustum":
            # a cylinder whose top ring is shrunk: build explicitly
            V, F = _prim("cylinder", 24)
            V = V.copy()
            top = V[:, 2] > 0
            V[top, :2] *= rng.uniform(0.2, 0.8)
            b.add(V, F, _T(center, size, R))
        elif kind == "torus":
            V, F = _prim("torus", 24)
            s = rng.uniform(0.3, 0.7)
            b.add(V, F, _T(center, (s, s * rng.uniform(0.6, 1.0), s * rng.uniform(0.6, 2.0)), R))
        else:
            V, F = _prim(kind, 24)
            b.add(V, F, _T(center, size * (0.5 if kind == "sphere" else 1.0), R))
        if rng.random() < 0.5:
            anchor = center
    A = np.eye(3) + rng.uniform(-shear, shear, size=(3, 3)) * (1 - np.eye(3))
    A = A @ np.diag(rng.uniform(0.6, 1.4, size=3))
    T = np.eye(4)
    T[:3, :3] = A
    out = _Builder()
    out.extend(b, T)
    return normalize_mesh(out.mesh())


def normalize_mesh(mesh):
    """Centre a mesh on its bounding box and scale it so its farthest vertex has norm 1."""
    import open3d as o3d

    V = np.asarray(mesh.vertices, dtype=np.float64)
    if len(V) == 0:
        raise InputError("mesh has no vertices")
    c = (V.min(0) + V.max(0)) / 2
    r = np.linalg.norm(V - c, axis=1).max()
    if not np.isfinite(r) or r <= 0:
        raise InputError("mesh is degenerate (all vertices coincide)")
    out = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector((V - c) / r), mesh.triangles)
    out.compute_triangle_normals()
    return out


def load_mesh_file(path: str | Path, normalize: bool = False):
    """Read a user mesh (.obj, .off, .stl, .ply) as an ``open3d.geometry.TriangleMesh``.

    Raises :class:`~riga.errors.InputError` when the file is missing, of an unknown
    type, unreadable, or holds no triangles / non-finite vertices. With
    ``normalize`` the mesh is centred and scaled into the unit sphere.
    """
    import open3d as o3d

    from riga.geometry.io import read_mesh

    p = Path(path)
    V, F = read_mesh(p)
    if len(F) == 0:
        raise InputError(f"{p}: no triangles could be read")
    mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(V), o3d.utility.Vector3iVector(F.astype(np.int32)))
    mesh.compute_triangle_normals()
    return normalize_mesh(mesh) if normalize else mesh


# ----------------------------------------------------------------------------- ray casting


ROOM_SHELL_TRIANGLES = 72  # make_room meshes start with floor, ceiling and 4 walls (6 boxes)


class RayScene:
    """An Open3D ``RaycastingScene`` plus the mesh's bounding box (reuse it across scans).

    ``shell_triangles``: the number of leading triangles that are bare room shell
    (floor, ceiling, walls); when > 0, random cameras are made to look at enough
    other geometry (furniture, details) so that views are not bare walls.
    """

    def __init__(self, mesh, shell_triangles: int = 0) -> None:
        import open3d as o3d

        if isinstance(mesh, o3d.geometry.TriangleMesh):
            tmesh = o3d.t.geometry.TriangleMesh.from_legacy(mesh)
            V = np.asarray(mesh.vertices)
        elif isinstance(mesh, o3d.t.geometry.TriangleMesh):
            tmesh = mesh
            V = mesh.vertex.positions.numpy()
        else:
            raise InputError(f"expected an Open3D TriangleMesh, got {type(mesh).__name__}")
        if len(V) == 0:
            raise InputError("cannot ray-cast an empty mesh")
        self.mesh = mesh
        self.shell_triangles = int(shell_triangles)
        self.scene = o3d.t.geometry.RaycastingScene()
        self.scene.add_triangles(tmesh)
        self.bounds = np.stack([V.min(0), V.max(0)])

    def cast(self, origins: np.ndarray, dirs: np.ndarray, ids: bool = False):
        """float32 t_hit (in units of |dir|, inf for a miss), (unit) primitive normals
        and, with ``ids``, the triangle ids."""
        import open3d.core as o3c

        rays = np.empty((len(dirs), 6), dtype=np.float32)
        rays[:, :3] = origins
        rays[:, 3:] = dirs
        ans = self.scene.cast_rays(o3c.Tensor.from_numpy(rays))
        if ids:
            return ans["t_hit"].numpy(), ans["primitive_normals"].numpy(), ans["primitive_ids"].numpy()
        return ans["t_hit"].numpy(), ans["primitive_normals"].numpy()

    def occluded(self, origins: np.ndarray, dirs: np.ndarray, tfar: float = 1.0) -> np.ndarray:
        import open3d.core as o3c

        rays = np.empty((len(dirs), 6), dtype=np.float32)
        rays[:, :3] = origins
        rays[:, 3:] = dirs
        return self.scene.test_occlusions(o3c.Tensor.from_numpy(rays), tnear=0.0, tfar=float(tfar)).numpy().astype(bool)


def as_scene(mesh_or_scene, shell_triangles: int = 0) -> RayScene:
    """A :class:`RayScene` from a legacy/tensor TriangleMesh (or the scene itself)."""
    if isinstance(mesh_or_scene, RayScene):
        return mesh_or_scene
    return RayScene(mesh_or_scene, shell_triangles)


def _noise_field(rng: np.random.Generator, shape: tuple[int, int], corr_px: float) -> np.ndarray:
    e = rng.standard_normal(shape, dtype=np.float32)
    if corr_px > 0.3:
        from scipy.ndimage import gaussian_filter

        e = gaussian_filter(e, corr_px, mode="reflect")
        # unit variance again: the smoothing kernel's energy is 1 / (4 pi s^2) in 2-D
        e *= math.sqrt(4 * math.pi) * corr_px
    return e


def _smooth_uniform(rng: np.random.Generator, H: int, W: int, scale_px: float) -> np.ndarray:
    """(H, W) values uniform on [0, 1] and spatially correlated over ~``scale_px``."""
    if scale_px < 1.0:
        return rng.random((H, W), dtype=np.float32)
    from scipy.ndimage import zoom
    from scipy.special import ndtr

    h, w = int(math.ceil(H / scale_px)) + 1, int(math.ceil(W / scale_px)) + 1
    g = zoom(rng.standard_normal((h, w), dtype=np.float32), (H / h * (h / (h - 1)) , W / w * (w / (w - 1))), order=1,
             grid_mode=False)[:H, :W]
    if g.shape != (H, W):
        g = np.pad(g, ((0, H - g.shape[0]), (0, W - g.shape[1])), mode="edge")
    g = (g - g.mean()) / max(float(g.std()), 1e-6)
    return ndtr(g).astype(np.float32)


def _holes(rng: np.random.Generator, H: int, W: int, mean: float, rad: tuple[float, float]) -> np.ndarray:
    mask = np.zeros((H, W), dtype=bool)
    n = rng.poisson(mean * (H * W) / (640 * 480))
    for _ in range(int(n)):
        cy, cx = rng.uniform(0, H), rng.uniform(0, W)
        ry, rx = rng.uniform(*rad), rng.uniform(*rad)
        ang = rng.uniform(0, math.pi)
        r = int(math.ceil(max(rx, ry))) + 1
        y0, y1 = max(int(cy) - r, 0), min(int(cy) + r + 1, H)
        x0, x1 = max(int(cx) - r, 0), min(int(cx) + r + 1, W)
        if y0 >= y1 or x0 >= x1:
            continue
        yy, xx = np.mgrid[y0:y1, x0:x1]
        dy, dx = yy - cy, xx - cx
        c, s = math.cos(ang), math.sin(ang)
        a, bb = c * dx + s * dy, -s * dx + c * dy
        mask[y0:y1, x0:x1] |= (a / rx) ** 2 + (bb / ry) ** 2 <= 1.0
    return mask


_GRID_CACHE: dict = {}


def _pixel_rays(K: Intrinsics) -> np.ndarray:
    """(H*W, 3) float64 camera-frame ray directions with z = 1 (cached per intrinsics)."""
    key = tuple(float(x) for x in K)
    if key not in _GRID_CACHE:
        v, u = np.mgrid[0 : int(K.height), 0 : int(K.width)].astype(np.float64)
        d = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u)], -1).reshape(-1, 3)
        d.setflags(write=False)
        if len(_GRID_CACHE) > 8:
            _GRID_CACHE.clear()
        _GRID_CACHE[key] = d
    return _GRID_CACHE[key]


def _rowdot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", a, b)


def scan(
    mesh_or_scene,
    camera_pose: np.ndarray,
    intrinsics: Sequence[float] = KINECT,
    noise: DepthNoise | None = None,
    rng: np.random.Generator | int | None = None,
    frame: str = "camera",
) -> Scan:
    """Render one depth frame of a mesh with the virtual depth camera.

    Args:
        mesh_or_scene: an Open3D TriangleMesh or a :class:`RayScene` (faster when reused).
        camera_pose: (4, 4) camera-to-world (OpenCV axes: x right, y down, z forward).
        intrinsics: (fx, fy, cx, cy, width, height); Kinect v1 by default.
        noise: :class:`DepthNoise` (default Kinect-like); ``DepthNoise.none()`` for exact depth.
        rng: seed or generator for the noise.
        frame: "camera" (points and sensor in the camera frame, sensor at the origin)
            or "world".
    Returns:
        a :class:`Scan` (depth image with 0 = no return, and the valid points with
        their true normals, pixels, incidence and range).
    """
    if frame not in ("camera", "world"):
        raise InputError(f"frame must be 'camera' or 'world', got {frame!r}")
    sc = as_scene(mesh_or_scene)
    K = Intrinsics(*intrinsics)
    nz = DepthNoise() if noise is None else noise
    rng = np.random.default_rng(rng)
    P = np.asarray(camera_pose, dtype=np.float64)
    R, t = P[:3, :3], P[:3, 3]
    H, W = int(K.height), int(K.width)
    ps = K.fx / KINECT.fx  # pixel-unit noise parameters refer to the Kinect's native pixels
    d_cam = _pixel_rays(K)
    if nz.lateral_px > 0:
        d_cam = d_cam.copy()
        jit = rng.standard_normal((2, H * W), dtype=np.float32) * np.float32(nz.lateral_px * ps)
        d_cam[:, 0] += jit[0] / K.fx
        d_cam[:, 1] += jit[1] / K.fy
    d_w = rotate_vectors(R, d_cam).astype(np.float32)
    z_all, n_all = sc.cast(np.broadcast_to(t, d_w.shape), d_w)
    hit = np.isfinite(z_all) & (z_all > 0)
    if hit.all():
        idx = np.arange(H * W)
        z, d, n = z_all.astype(np.float64), d_w, n_all
    else:
        idx = np.flatnonzero(hit)  # hit pixels (flat index)
        z, d, n = z_all[idx].astype(np.float64), d_w[idx], n_all[idx]
    cos_inc = np.abs(_rowdot(n, d)) / np.sqrt(_rowdot(d, d))
    keep = np.ones(len(idx), dtype=bool)
    blob = None
    if nz.grazing_start_deg < 90 or nz.edge_drop > 0:
        blob = _smooth_uniform(rng, H, W, nz.blob_px * ps).reshape(-1)[idx]
    # grazing-angle dropout: probability ramps linearly in angle from start to end
    if nz.grazing_start_deg < 90:
        c0 = math.cos(math.radians(nz.grazing_start_deg))
        g = np.flatnonzero(cos_inc < c0)
        if len(g):
            ang = np.degrees(np.arccos(np.clip(cos_inc[g], 0.0, 1.0)))
            span = max(nz.grazing_end_deg - nz.grazing_start_deg, 1e-6)
            p = np.clip((ang - nz.grazing_start_deg) / span, 0.0, 1.0)
            keep[g[blob[g] < p]] = False
    # projector shadow: the pattern cannot reach the point from the projector
    if nz.shadow_baseline != 0:
        k = np.flatnonzero(keep)
        if len(k):
            dk = d if len(k) == len(d) else d[k]
            zk = z_all if len(k) == len(z_all) else z[k].astype(np.float32)
            proj = (R[:, 0] * nz.shadow_baseline).astype(np.float32)
            # ray from the projector to the surface point: (t + d z) - (t + proj)
            occ = sc.occluded(np.broadcast_to(t + proj, dk.shape), dk * zk[:, None] - proj, tfar=0.995)
            keep[k[occ]] = False
    zimg = np.zeros(H * W)
    zimg[idx] = z
    zimg = zimg.reshape(H, W)
    # axial noise (optionally spatially correlated like the block matcher's output)
    if nz.axial_scale > 0:
        e = _noise_field(rng, (H, W), nz.correlation_px * ps).reshape(-1)[idx]
        zn = z + nz.sigma(z) * e
    else:
        zn = z.copy()
    # depth discontinuities: the Kinect block matcher fails around them
    if nz.edge_drop > 0 or nz.flying_pixels > 0:
        from scipy.ndimage import maximum_filter, minimum_filter

        hit_img = zimg > 0
        zmin = minimum_filter(np.where(hit_img, zimg, np.inf), size=3, mode="nearest")
        zmax = maximum_filter(zimg, size=3, mode="nearest")
        edge = hit_img & (zmax - zmin > nz.edge_threshold * np.minimum(zmin, 10.0))
        if nz.edge_px > 1:
            edge = maximum_filter(edge, size=2 * nz.edge_px - 1)
        e_idx = np.flatnonzero(edge.reshape(-1)[idx])
        if nz.flying_pixels > 0 and len(e_idx):
            fly = e_idx[rng.random(len(e_idx)) < nz.flying_pixels]
            lam = rng.random(len(fly))
            fi = idx[fly]
            zn[fly] = lam * zmin.reshape(-1)[fi] + (1 - lam) * zmax.reshape(-1)[fi]
        if nz.edge_drop > 0 and len(e_idx):
            keep[e_idx[(1.0 - blob[e_idx]) < nz.edge_drop]] = False
    if nz.dropout > 0:
        keep &= rng.random(len(idx)) >= nz.dropout
    if nz.holes_per_frame > 0:
        keep &= ~_holes(rng, H, W, nz.holes_per_frame, (nz.hole_radius_px[0] * ps, nz.hole_radius_px[1] * ps)).reshape(-1)[idx]
    if nz.invalid_right_px > 0:
        keep &= (idx % W) < W - int(round(nz.invalid_right_px * ps))
    zq = nz.quantize(np.where(keep, zn, 1.0))
    keep &= (zq >= nz.min_depth) & (zq <= nz.max_depth) & np.isfinite(zq)
    sel = np.flatnonzero(keep)
    flat, zz = idx[sel], zq[sel]
    depth = np.zeros(H * W)
    depth[flat] = zz
    depth = depth.reshape(H, W)
    pts = _pixel_rays(K)[flat] * zz[:, None]  # reported at the nominal pixel
    nrm = n[sel].astype(np.float64)
    nrm[_rowdot(nrm, d[sel]) > 0] *= -1.0  # face the sensor
    ranges = np.sqrt(_rowdot(pts, pts))
    if frame == "world":
        pts, nrm_out, sensor = rotate_vectors(R, pts) + t, nrm, t.copy()
    else:
        nrm_out, sensor = rotate_vectors(R.T, nrm), np.zeros(3)
    rows, cols = np.divmod(flat, W)
    return Scan(
        depth=depth, points=pts, normals=nrm_out, pixels=np.stack([rows, cols], -1), cos_incidence=cos_inc[sel],
        ranges=ranges, sensor=sensor, pose=P.copy(), frame=frame,
    )


# ----------------------------------------------------------------------------- cameras


def camera_pose_from_angles(position: np.ndarray, yaw: float, pitch: float, roll: float = 0.0) -> np.ndarray:
    """Camera-to-world pose looking along (cos p cos y, cos p sin y, sin p) in a z-up world."""
    f = np.array([math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), math.sin(pitch)])
    right = np.cross(f, [0.0, 0.0, 1.0])
    nr = np.linalg.norm(right)
    right = np.array([math.sin(yaw), -math.cos(yaw), 0.0]) if nr < 1e-9 else right / nr
    down = np.cross(f, right)
    R = np.stack([right, down, f], 1)
    if roll:
        R = R @ axis_angle_to_matrix(np.array([0.0, 0.0, 1.0]), roll)
    return make_transform(R, position)


def look_at_pose(eye: np.ndarray, target: np.ndarray, up: np.ndarray = (0.0, 0.0, 1.0)) -> np.ndarray:
    """Camera-to-world pose at ``eye`` looking at ``target``."""
    eye, target, up = (np.asarray(a, dtype=np.float64) for a in (eye, target, up))
    f = target - eye
    f /= np.linalg.norm(f)
    right = np.cross(f, up)
    if np.linalg.norm(right) < 1e-6:
        right = np.cross(f, [1.0, 0.0, 0.0] if abs(f[0]) < 0.9 else [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    return make_transform(np.stack([right, np.cross(f, right), f], 1), eye)


_PROBE_DIRS = None


def _probe_dirs() -> np.ndarray:
    global _PROBE_DIRS
    if _PROBE_DIRS is None:
        g = np.array([(x, y, z) for x in (-1, 0, 1) for y in (-1, 0, 1) for z in (-1, 0, 1) if (x, y, z) != (0, 0, 0)], float)
        _PROBE_DIRS = g / np.linalg.norm(g, axis=1, keepdims=True)
    return _PROBE_DIRS


def _free(sc: RayScene, positions: np.ndarray, clearance: float) -> np.ndarray:
    """True where a position is in free space: every probe ray hits an outer side of a
    surface (so we are inside the room and outside all solids), farther than ``clearance``."""
    positions = np.atleast_2d(positions)
    D = _probe_dirs()
    o = np.repeat(positions, len(D), axis=0)
    d = np.tile(D, (len(positions), 1))
    th, n = sc.cast(o, d)
    ok = np.isfinite(th) & (th > clearance) & (np.einsum("ij,ij->i", n, d) < 0)
    return ok.reshape(len(positions), len(D)).all(1)


def _view_ok(sc: RayScene, pose: np.ndarray, K: Intrinsics, min_valid: float, min_median: float, max_depth: float,
             min_content: float = 0.3) -> bool:
    Kp = K.scaled(24 / K.width)
    d = rotate_vectors(pose[:3, :3], _pixel_rays(Kp))
    z, _, ids = sc.cast(np.broadcast_to(pose[:3, 3], d.shape), d, ids=True)
    good = np.isfinite(z) & (z > 0.45) & (z < max_depth)
    ok = good.mean() >= min_valid and np.median(np.where(np.isfinite(z), z, 1e3)) >= min_median
    if ok and sc.shell_triangles > 0:  # not a bare wall: enough furniture / details in view
        ok = np.mean(good & (ids >= sc.shell_triangles)) >= min_content
    return bool(ok)


def random_camera_pose(
    scene,
    rng: np.random.Generator | int | None = None,
    height_range: tuple[float, float] = (1.0, 2.0),
    pitch_range_deg: tuple[float, float] = (-40.0, 5.0),
    roll_std_deg: float = 3.0,
    clearance: float = 0.4,
    intrinsics: Sequence[float] = KINECT,
    max_tries: int = 200,
) -> tuple[np.ndarray, tuple[float, float, float]]:
    """A camera in the room's free space looking at something within Kinect range.

    Returns the pose and its (yaw, pitch, roll).
    """
    sc = as_scene(scene)
    rng = np.random.default_rng(rng)
    lo, hi = sc.bounds
    K = Intrinsics(*intrinsics)
    for i in range(max_tries):
        p = np.array([rng.uniform(lo[0], hi[0]), rng.uniform(lo[1], hi[1]),
                      min(lo[2] + rng.uniform(*height_range), hi[2] - 0.2)])
        if not _free(sc, p, clearance)[0]:
            continue
        yaw = rng.uniform(-math.pi, math.pi)
        pitch = math.radians(rng.uniform(*pitch_range_deg))
        roll = math.radians(rng.normal(0, roll_std_deg))
        pose = camera_pose_from_angles(p, yaw, pitch, roll)
        if _view_ok(sc, pose, K, 0.8, 1.0, 4.5, 0.3 if i < max_tries // 2 else 0.0):
            return pose, (yaw, pitch, roll)
    raise DataGenerationError("could not place a camera in free space; is the mesh a closed room?")


def random_trajectory(
    scene,
    rng: np.random.Generator | int | None = None,
    n_views: int = 10,
    start: tuple[np.ndarray, tuple[float, float, float]] | None = None,
    length_range: tuple[float, float] = (0.15, 0.6),
    turn_range_deg: tuple[float, float] = (5.0, 35.0),
    clearance: float = 0.3,
    intrinsics: Sequence[float] = KINECT,
    max_tries: int = 50,
) -> np.ndarray:
    """(n_views, 4, 4) camera-to-world poses along a smooth hand-held-like path.

    The camera moves ``length_range`` metres and turns ``turn_range_deg`` (yaw, plus a
    smaller pitch change) from ``start`` (a pose and its yaw/pitch/roll, or random),
    with a gentle sinusoidal wobble; all poses stay in free space.
    """
    sc = as_scene(scene)
    rng = np.random.default_rng(rng)
    for _ in range(max_tries):
        p0, (y0, pi0, r0) = start if start is not None else random_camera_pose(sc, rng, intrinsics=intrinsics)
        p0 = np.asarray(p0)[:3, 3] if np.ndim(p0) == 2 else np.asarray(p0, dtype=np.float64)
        L = rng.uniform(*length_range)
        heading = rng.uniform(-math.pi, math.pi)
        elev = rng.normal(0, 0.2)
        move = L * np.array([math.cos(elev) * math.cos(heading), math.cos(elev) * math.sin(heading), math.sin(elev)])
        dyaw = math.radians(rng.uniform(*turn_range_deg)) * rng.choice([-1, 1])
        dpitch = math.radians(rng.normal(0, 6))
        s = np.linspace(0.0, 1.0, max(n_views, 1))
        ph = rng.uniform(0, 2 * math.pi, size=4)
        wob = 0.02 * np.stack([np.sin(2 * math.pi * s + ph[0]), np.sin(2 * math.pi * s + ph[1]), np.sin(2 * math.pi * s + ph[2])], 1)
        pos = p0 + s[:, None] * move + wob * np.sin(math.pi * s)[:, None]
        if n_views > 1 and not _free(sc, pos[1:], clearance).all():
            continue  # bumped into something: draw another motion
        ease = 0.5 - 0.5 * np.cos(math.pi * s)
        poses = np.stack([
            camera_pose_from_angles(pos[i], y0 + dyaw * ease[i], pi0 + dpitch * ease[i] + 0.02 * math.sin(2 * math.pi * s[i] + ph[3]), r0)
            for i in range(len(s))
        ])
        return poses
    raise DataGenerationError("could not find a free camera trajectory")


# ----------------------------------------------------------------------------- fragments


def _fuse(scans_pts: list[np.ndarray], scans_nrm: list[np.ndarray], voxel: float, rng, max_points: int):
    # voxelise per view first (same result as voxelising the concatenation, cheaper)
    P, N = [], []
    for p, n in zip(scans_pts, scans_nrm):
        if len(p):
            i = voxel_downsample(p, voxel)
            P.append(p[i])
            N.append(n[i])
    if not P:
        return np.zeros((0, 3)), np.zeros((0, 3))
    P, N = np.concatenate(P), np.concatenate(N)
    i = voxel_downsample(P, voxel)
    P, N = P[i], N[i]
    if max_points and len(P) > max_points:
        keep = np.sort(rng.choice(len(P), max_points, replace=False))
        P, N = P[keep], N[keep]
    return P, N


def make_fragment(
    scene,
    trajectory_poses: np.ndarray,
    intrinsics: Sequence[float] = KINECT,
    noise: DepthNoise | None = None,
    rng: np.random.Generator | int | None = None,
    voxel: float = VOXEL,
    max_points: int = 30000,
    with_normals: bool = False,
    resolution_scale: float = 1.0,
) -> PointCloud:
    """Fuse the views along ``trajectory_poses`` into one 3DMatch-like fragment.

    Each pose's frame is ray-cast (with noise), all points are expressed in the frame
    of the *first* camera (so the sensor sits at the origin, as in 3DMatch), then
    voxelised at ``voxel`` keeping the first point per occupied voxel of
    floor(p / voxel) (Predator style) and randomly subsampled to ``max_points``.
    ``resolution_scale`` renders the views at that fraction of the camera's
    resolution (same field of view; the noise model's pixel-unit parameters scale
    along): 0.5 is ~3x faster and, after 2.5 cm voxelisation, statistically alike
    (a 320x240 Kinect pixel still covers < 1.6 cm at 4.5 m).

    Returns a ``PointCloud(points, sensor=zeros(3))``; ``extra`` holds
    ``true_normals`` (mesh normals facing the cameras), ``pose`` (first camera to
    world) and ``poses`` (all cameras, in the fragment frame). With
    ``with_normals`` the true normals are also set as ``normals``.
    """
    sc = as_scene(scene)
    rng = np.random.default_rng(rng)
    K = Intrinsics(*intrinsics)
    if resolution_scale != 1.0:
        K = K.scaled(resolution_scale)
    poses = np.asarray(trajectory_poses, dtype=np.float64).reshape(-1, 4, 4)
    inv0 = inverse_transform(poses[0])
    pts, nrm = [], []
    rel = []
    for P in poses:
        s = scan(sc, P, K, noise, rng, frame="camera")
        T = inv0 @ P
        rel.append(T)
        pts.append(transform_points(T, s.points))
        nrm.append(rotate_vectors(T[:3, :3], s.normals))
    P, N = _fuse(pts, nrm, voxel, rng, max_points)
    return PointCloud(
        P, normals=N if with_normals else None, sensor=np.zeros(3),
        extra={"true_normals": N, "pose": poses[0].copy(), "poses": np.stack(rel), "n_views": len(poses)},
    )


def make_single_view(
    scene, camera_pose, intrinsics=KINECT, noise=None, rng=None, voxel: float | None = VOXEL,
    max_points: int = 30000, with_normals: bool = False,
) -> PointCloud:
    """One frame as a sensor-centred cloud (optionally voxelised / subsampled)."""
    return make_fragment(scene, np.asarray(camera_pose)[None], intrinsics, noise, rng,
                         voxel=voxel if voxel else 1e-9, max_points=max_points, with_normals=with_normals)


# ----------------------------------------------------------------------------- pairs


def _seed_rng(seed) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, (tuple, list)):
        return np.random.default_rng(np.random.SeedSequence([int(s) for s in seed]))
    return np.random.default_rng(seed)


def _proxy(sc: RayScene, poses: np.ndarray, K: Intrinsics, voxel: float) -> np.ndarray:
    """Cheap noise-free low-resolution world-frame version of a fragment (3 views at 1/4 res)."""
    Kp = K.scaled(0.25)
    sel = sorted({0, len(poses) // 2, len(poses) - 1})
    nz = DepthNoise.none()
    pts = [scan(sc, poses[i], Kp, nz, 0, frame="world").points for i in sel]
    P = np.concatenate(pts)
    return P[voxel_downsample(P, voxel)]


def make_indoor_pair(
    seed=0,
    overlap_range: tuple[float, float] = (0.3, 1.0),
    n_views: int = 10,
    room=None,
    intrinsics: Sequence[float] = KINECT,
    noise: DepthNoise | None = None,
    voxel: float = VOXEL,
    max_points: int = 30000,
    overlap_radius: float = OVERLAP_RADIUS,
    n_candidates: int = 12,
    max_rounds: int = 12,
    with_normals: bool = False,
    room_kwargs: dict | None = None,
    resolution_scale: float = 0.5,
) -> RegistrationPair:
    """A 3DMatch-like pair of fused fragments from one synthetic room.

    Two camera trajectories of ``n_views`` frames are drawn in the room (``room``: a
    mesh or :class:`RayScene`, else :func:`make_room` from the seed); each becomes a
    fragment in its own first-camera frame (sensor at the origin). The second
    trajectory's start is drawn near the first one; among ``n_candidates`` such draws
    the one whose cheap proxy overlap is nearest a target drawn uniformly in
    ``overlap_range`` is rendered, and it is kept only when the measured overlap
    (Predator definition, see the module docstring) falls in ``overlap_range``.
    Use ``(0.1, 0.3)`` for 3DLoMatch-like pairs. Views are rendered at
    ``resolution_scale`` of the camera resolution (see :func:`make_fragment`).

    The source is the second fragment, the target the first; ``transform`` maps
    source into target. ``meta`` records the seed, the camera poses, both overlap
    fractions and the number of views.
    """
    rng = _seed_rng(seed)
    lo_ov, hi_ov = overlap_range
    if not 0 <= lo_ov < hi_ov <= 1:
        raise InputError(f"overlap_range must satisfy 0 <= lo < hi <= 1, got {overlap_range}")
    K = Intrinsics(*intrinsics)
    sc = as_scene(room) if room is not None else as_scene(make_room(rng, **(room_kwargs or {})), ROOM_SHELL_TRIANGLES)
    spread = 1.0 if lo_ov >= 0.3 else 1.8
    for _round in range(max_rounds):
        pose_a, angles_a = random_camera_pose(sc, rng, intrinsics=K)
        try:
            traj_a = random_trajectory(sc, rng, n_views, start=(pose_a, angles_a), intrinsics=K)
        except DataGenerationError:  # boxed-in start pose: draw another one in the next round
            continue
        proxy_a = _proxy(sc, traj_a, K, voxel)
        want = rng.uniform(lo_ov, hi_ov)
        cands = []
        for _c in range(n_candidates):
            pa = pose_a[:3, 3]
            r = abs(rng.normal(0, spread))
            hd = rng.uniform(-math.pi, math.pi)
            pb = pa + np.array([r * math.cos(hd), r * math.sin(hd), rng.normal(0, 0.15)])
            yaw = angles_a[0] + rng.normal(0, math.radians(35 * spread))
            pitch = float(np.clip(angles_a[1] + rng.normal(0, math.radians(10)), math.radians(-50), math.radians(10)))
            roll = math.radians(rng.normal(0, 3))
            if not _free(sc, pb, 0.4)[0]:
                continue
            pose_b = camera_pose_from_angles(pb, yaw, pitch, roll)
            if not _view_ok(sc, pose_b, K, 0.8, 1.0, 4.5):
                continue
            try:
                traj_b = random_trajectory(sc, rng, n_views, start=(pose_b, (yaw, pitch, roll)), intrinsics=K, max_tries=5)
            except DataGenerationError:
                continue
            proxy_b = _proxy(sc, traj_b, K, voxel)
            ov = overlap_ratio(proxy_b, proxy_a, None, overlap_radius)
            cands.append((abs(ov - want), ov, traj_b))
        cands.sort(key=lambda c: c[0])
        margin = 0.1 * (hi_ov - lo_ov) + 0.03
        tgt = None
        for _score, ov_proxy, traj_b in cands[:3]:
            if not (lo_ov - margin <= ov_proxy <= hi_ov + margin):
                continue
            if tgt is None:  # the target fragment is rendered once per round
                tgt = make_fragment(sc, traj_a, K, noise, rng, voxel, max_points, with_normals, resolution_scale)
            src = make_fragment(sc, traj_b, K, noise, rng, voxel, max_points, with_normals, resolution_scale)
            T = inverse_transform(traj_a[0]) @ traj_b[0]
            ov = overlap_ratio(src.points, tgt.points, T, overlap_radius)
            if lo_ov <= ov <= hi_ov and len(src) > 100 and len(tgt) > 100:
                ov_t = overlap_ratio(tgt.points, src.points, inverse_transform(T), overlap_radius)
                name = f"synthetic-indoor-{seed if not isinstance(seed, np.random.Generator) else 'rng'}"
                return RegistrationPair(
                    source=src, target=tgt, transform=T, overlap=ov, name=name,
                    meta={"kind": "indoor", "seed": seed if not isinstance(seed, np.random.Generator) else None,
                          "n_views": n_views, "overlap_source": ov, "overlap_target": ov_t,
                          "overlap_definition": f"fraction of source points with a target point within {overlap_radius} m",
                          "overlap_proxy": ov_proxy, "pose_source": traj_b[0], "pose_target": traj_a[0],
                          "benchmark": "3DLoMatch-like" if hi_ov <= 0.3 else "3DMatch-like"},
                )
    raise DataGenerationError(f"no pair with overlap in {overlap_range} after {max_rounds} rounds")


def sample_surface(mesh, n: int, rng: np.random.Generator | int | None = None, exterior_only: bool = True,
                   scene: RayScene | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``n`` points uniformly on a mesh's area with their face normals.

    With ``exterior_only`` points on faces buried inside other solids (united
    primitives) are rejected: a point is kept when at least one of 8 rays from it
    into its normal's hemisphere escapes the mesh.
    """
    rng = np.random.default_rng(rng)
    V = np.asarray(mesh.vertices, dtype=np.float64)
    F = np.asarray(mesh.triangles, dtype=np.int64)
    sc = scene if scene is not None else (as_scene(mesh) if exterior_only else None)
    out_p, out_n, have = [], [], 0
    for _ in range(8):
        m = max(2 * (n - have), 64)
        p, nn, _f = sample_triangles(V, F, m, rng)
        if exterior_only:
            k = 8
            d = rng.standard_normal((m, k, 3))
            d /= np.linalg.norm(d, axis=2, keepdims=True)
            dot = np.einsum("mkj,mj->mk", d, nn)
            d = np.where((dot < 0)[..., None], -d, d) + 0.3 * nn[:, None, :]
            o = np.repeat(p + 1e-4 * nn, k, axis=0)
            th, _ = sc.cast(o, d.reshape(-1, 3))
            keep = (~np.isfinite(th)).reshape(m, k).any(1)
            p, nn = p[keep], nn[keep]
        out_p.append(p)
        out_n.append(nn)
        have += len(p)
        if have >= n:
            break
    P, N = np.concatenate(out_p)[:n], np.concatenate(out_n)[:n]
    if len(P) < n:
        raise InputError(f"could only sample {len(P)} exterior points of {n}")
    return P, N


def _random_motion(rng, max_angle_deg: float, rotation: str, translation: float) -> np.ndarray:
    if rotation == "euler":  # the paper's ModelNet protocol: each axis in [0, max]
        R = euler_to_matrix(np.radians(rng.uniform(0, max_angle_deg, size=3)), "zyx")
    elif rotation == "axis":
        ax = rng.standard_normal(3)
        R = axis_angle_to_matrix(ax, math.radians(rng.uniform(0, max_angle_deg)))
    elif rotation == "haar":
        R = random_rotation(rng)
    else:
        raise InputError(f"rotation must be 'euler', 'axis' or 'haar', got {rotation!r}")
    return make_transform(R, rng.uniform(-translation, translation, size=3))


def make_object_pair(
    seed=0,
    mode: str = "crop",
    mesh=None,
    n_points: int = 1024,
    n_keep: int = 768,
    max_angle_deg: float = 45.0,
    rotation: str = "euler",
    translation: float = 0.5,
    noise_std: float = 0.01,
    noise_clip: float = 0.05,
    resample: bool = True,
    viewpoint_distance: float = 500.0,
    scan_distance: tuple[float, float] = (2.5, 3.5),
    scan_resolution: int = 160,
    max_view_angle_deg: float = 80.0,
    overlap_radius: float = 0.05,
    with_normals: bool = False,
) -> RegistrationPair:
    """An object pair (ModelNet40-like) from a random object or a user ``mesh``.

    Modes:
        "crop": ``n_points`` are sampled on the exterior surface (independently for
            source and target with ``resample``), and each view keeps the ``n_keep``
            points nearest a random far viewpoint (``viewpoint_distance`` from the
            centre; RPM-Net / PRNet style partiality). ``sensor`` is that viewpoint.
        "scan": each view is ray-cast by a pinhole camera ``scan_distance`` away looking
            at the object (``scan_resolution`` pixels wide, noise-free depth), and
            ``n_keep`` of its returns are drawn at random. ``sensor`` is the camera centre.
            The two viewing directions are at most ``max_view_angle_deg`` apart.

    Both clouds get Gaussian noise ``N(0, noise_std)`` clipped to ``±noise_clip``
    (the paper's protocol). The source stays in the object frame (inside the unit
    sphere up to the noise); the target is moved by a random motion (rotation up to
    ``max_angle_deg``: per-axis Euler angles in [0, max] for "euler", one axis for
    "axis", uniform for "haar"; translation in ±``translation``), which is
    ``transform``. The overlap is the fraction of noise-free source points with a
    noise-free target point within ``overlap_radius``. True outward normals are in
    ``extra["true_normals"]`` (and ``normals`` with ``with_normals``).
    """
    rng = _seed_rng(seed)
    if mode not in ("crop", "scan"):
        raise InputError(f"mode must be 'crop' or 'scan', got {mode!r}")
    if not 0 < n_keep <= n_points:
        raise InputError(f"need 0 < n_keep <= n_points, got {n_keep}, {n_points}")
    m = make_object(rng) if mesh is None else normalize_mesh(mesh)
    sc = as_scene(m)
    T = _random_motion(rng, max_angle_deg, rotation, translation)

    def view(near=None):
        d = rng.standard_normal(3)
        d /= np.linalg.norm(d)
        if near is not None and mode == "scan":  # a direction within max_view_angle_deg of ``near``
            a = near / np.linalg.norm(near)
            perp = d - a * (d @ a)
            perp /= max(np.linalg.norm(perp), 1e-12)
            cmin = math.cos(math.radians(max_view_angle_deg))
            c = rng.uniform(cmin, 1.0)
            d = c * a + math.sqrt(max(1 - c * c, 0.0)) * perp
        if mode == "crop":
            P, N = sample_surface(m, n_points, rng, scene=sc)
            vp = d * viewpoint_distance
            keep = np.sort(np.argsort(np.linalg.norm(P - vp, axis=1), kind="stable")[:n_keep])
            return P[keep], N[keep], vp
        eye = d * rng.uniform(*scan_distance)
        pose = look_at_pose(eye, rng.normal(0, 0.05, size=3))
        dist = np.linalg.norm(eye)
        w = int(scan_resolution)
        h = int(round(w * 0.75))
        half = math.asin(min(1.0 / dist, 0.999)) * 1.1
        f = (h / 2) / math.tan(half)
        K = Intrinsics(f, f, (w - 1) / 2, (h - 1) / 2, w, h)
        s = scan(sc, pose, K, DepthNoise.none(min_depth=0.0, max_depth=1e6), rng, frame="world")
        if len(s.points) < n_keep:
            raise DataGenerationError("object scan returned too few points")
        keep = np.sort(rng.choice(len(s.points), n_keep, replace=False))
        return s.points[keep], s.normals[keep], eye

    Ps, Ns, vs = view()
    if mode == "crop" and not resample:
        P_all, N_all = sample_surface(m, n_points, rng, scene=sc)
        Ps_idx = np.sort(np.argsort(np.linalg.norm(P_all - vs, axis=1), kind="stable")[:n_keep])
        Ps, Ns = P_all[Ps_idx], N_all[Ps_idx]
        d = rng.standard_normal(3)
        vt = d / np.linalg.norm(d) * viewpoint_distance
        keep = np.sort(np.argsort(np.linalg.norm(P_all - vt, axis=1), kind="stable")[:n_keep])
        Pt, Nt = P_all[keep], N_all[keep]
    else:
        Pt, Nt, vt = view(near=vs)
    ov = overlap_ratio(Ps, Pt, None, overlap_radius)

    def noisy(P):
        if noise_std <= 0:
            return P
        return P + np.clip(rng.normal(0, noise_std, size=P.shape), -noise_clip, noise_clip)

    Ps_n, Pt_n = noisy(Ps), noisy(Pt)
    R, t = T[:3, :3], T[:3, 3]
    src = PointCloud(Ps_n, normals=Ns if with_normals else None, sensor=vs, extra={"true_normals": Ns})
    Nt_w = Nt @ R.T
    tgt = PointCloud(transform_points(T, Pt_n), normals=Nt_w if with_normals else None, sensor=R @ vt + t,
                     extra={"true_normals": Nt_w})
    name = f"synthetic-object-{seed if not isinstance(seed, np.random.Generator) else 'rng'}"
    return RegistrationPair(src, tgt, T, overlap=ov, name=name,
                            meta={"kind": "object", "mode": mode, "max_angle_deg": max_angle_deg,
                                  "rotation": rotation, "noise_std": noise_std})


class SyntheticPairs:
    """A lazy, indexable set of synthetic pairs: ``pairs[i]`` is deterministic in (seed, i).

    Args:
        kind: "indoor" (:func:`make_indoor_pair`) or "object" (:func:`make_object_pair`).
        n: number of pairs.
        seed: base seed; pair i uses ``SeedSequence([seed, i])``.
        pairs_per_room: indoor only; consecutive indices share one room (built from
            ``(seed, room index)``) to save mesh building; the last room is cached.
        **kwargs: passed to the pair maker (overlap_range, n_views, mode, max_angle_deg...).
    """

    def __init__(self, kind: str = "indoor", n: int = 1000, seed: int = 0, pairs_per_room: int = 1, **kwargs) -> None:
        if kind not in ("indoor", "object"):
            raise InputError(f"kind must be 'indoor' or 'object', got {kind!r}")
        if n < 0 or pairs_per_room < 1:
            raise InputError("n must be >= 0 and pairs_per_room >= 1")
        self.kind, self.n, self.seed, self.pairs_per_room, self.kwargs = kind, int(n), int(seed), int(pairs_per_room), kwargs
        self._room_cache: tuple[int, RayScene] | None = None

    def __len__(self) -> int:
        return self.n

    def _room(self, i: int) -> RayScene | None:
        if self.pairs_per_room <= 1:
            return None
        r = i // self.pairs_per_room
        if self._room_cache is None or self._room_cache[0] != r:
            rng = np.random.default_rng(np.random.SeedSequence([self.seed, 1_000_003, r]))
            room = make_room(rng, **(self.kwargs.get("room_kwargs") or {}))
            self._room_cache = (r, as_scene(room, ROOM_SHELL_TRIANGLES))
        return self._room_cache[1]

    def __getitem__(self, i: int) -> RegistrationPair:
        if not isinstance(i, (int, np.integer)):
            raise TypeError("SyntheticPairs indices must be integers")
        i = int(i)
        if i < 0:
            i += self.n
        if not 0 <= i < self.n:
            raise IndexError(i)
        seed = (self.seed, i)
        if self.kind == "object":
            pair = make_object_pair(seed, **self.kwargs)
        else:
            pair = make_indoor_pair(seed, room=self._room(i), **self.kwargs)
        pair.name = f"synthetic-{self.kind}-{self.seed}-{i}"
        pair.meta["index"] = i
        return pair

    def __iter__(self) -> Iterator[RegistrationPair]:
        for i in range(self.n):
            yield self[i]


# ----------------------------------------------------------------------------- realism check


def load_depth_png(path: str | Path, scale: float = 1000.0, max_valid: float = 10.0) -> np.ndarray:
    """A 16-bit depth PNG (millimetres, 0 = invalid) as float64 metres (0 = invalid)."""
    from PIL import Image

    p = Path(path)
    if not p.is_file():
        raise InputError(f"depth image not found: {p}")
    try:
        d = np.asarray(Image.open(p)).astype(np.float64) / scale
    except Exception as exc:
        raise InputError(f"{p}: cannot read depth image ({exc})") from exc
    if d.ndim != 2:
        raise InputError(f"{p}: expected a single-channel depth image, got shape {d.shape}")
    d[(d > max_valid) | ~np.isfinite(d)] = 0.0
    return d


DEPTH_BINS = (0.75, 1.25, 1.75, 2.25, 2.75, 3.25)


def depth_statistics(depth_m: np.ndarray, intrinsics: Sequence[float] = KINECT, patch: int = 8,
                     bins: Sequence[float] = DEPTH_BINS, half_width: float = 0.25) -> dict:
    """Realism statistics of one depth image (metres, 0 or non-finite = invalid).

    Returns a dict with:
        invalid_fraction: fraction of pixels without depth.
        edge_fraction: fraction of pixels in the depth-edge zone (their 15 x 15 window
            holds valid depths differing by more than max(10 cm, 5 % of depth)).
        invalid_at_edges / invalid_off_edges: invalid fraction inside / outside that zone.
        plane_residual_mm: {bin centre: median over fully valid ``patch`` x ``patch``
            blocks of the RMS distance to their least-squares plane} (mm).
        quant_step_mm: {bin centre: median gap between consecutive distinct depth
            values within ±2 % of the centre} (mm; only where >= 3 values occur).
        quant_k: median of step / z^2 over the bins (1/m).
        depth_p5, depth_p50, depth_p95: depth percentiles of valid pixels (m).
    """
    from scipy.ndimage import maximum_filter, minimum_filter

    K = Intrinsics(*intrinsics)
    d = np.asarray(depth_m, dtype=np.float64)
    valid = np.isfinite(d) & (d > 0)
    H, W = d.shape
    out: dict = {"invalid_fraction": float(1 - valid.mean())}
    zmax = maximum_filter(np.where(valid, d, -np.inf), size=15, mode="nearest")
    zmin = minimum_filter(np.where(valid, d, np.inf), size=15, mode="nearest")
    jump = np.isfinite(zmax) & np.isfinite(zmin) & (zmax - zmin > np.maximum(0.1, 0.05 * np.where(np.isfinite(zmin), zmin, 0)))
    out["edge_fraction"] = float(jump.mean())
    out["invalid_at_edges"] = float((~valid[jump]).mean()) if jump.any() else float("nan")
    out["invalid_off_edges"] = float((~valid[~jump]).mean()) if (~jump).any() else float("nan")
    # local plane fits
    hp, wp = H // patch, W // patch
    dz = d[: hp * patch, : wp * patch].reshape(hp, patch, wp, patch).transpose(0, 2, 1, 3).reshape(hp * wp, patch * patch)
    vv, uu = np.mgrid[0 : hp * patch, 0 : wp * patch].astype(np.float64)
    blk = lambda a: a.reshape(hp, patch, wp, patch).transpose(0, 2, 1, 3).reshape(hp * wp, patch * patch)  # noqa: E731
    U, Vv = blk(uu), blk(vv)
    full = np.all(np.isfinite(dz) & (dz > 0), axis=1)
    res: dict = {}
    if full.any():
        z = dz[full]
        X = np.stack([(U[full] - K.cx) / K.fx * z, (Vv[full] - K.cy) / K.fy * z, z], -1)
        Xc = X - X.mean(1, keepdims=True)
        C = np.einsum("pni,pnj->pij", Xc, Xc) / X.shape[1]
        lam = np.linalg.eigvalsh(C)[:, 0]
        r = np.sqrt(np.maximum(lam, 0)) * 1000
        zc = z.mean(1)
        for c in bins:
            sel = np.abs(zc - c) < half_width
            if sel.sum() >= 20:
                res[float(c)] = float(np.median(r[sel]))
    out["plane_residual_mm"] = res
    steps: dict = {}
    vals = d[valid]
    for c in bins:
        u = np.unique(np.round(vals[np.abs(vals - c) < 0.02 * c] * 1e4) / 1e4)
        if len(u) >= 3:
            steps[float(c)] = float(np.median(np.diff(u)) * 1000)
    out["quant_step_mm"] = steps
    ks = [steps[c] / 1000 / c**2 for c in steps]
    out["quant_k"] = float(np.median(ks)) if ks else float("nan")
    if valid.any():
        out["depth_p5"], out["depth_p50"], out["depth_p95"] = (float(x) for x in np.percentile(d[valid], [5, 50, 95]))
    return out


def _merge_stats(stats: list[dict]) -> dict:
    out: dict = {}
    for key in stats[0]:
        if isinstance(stats[0][key], dict):
            keys = sorted({k for s in stats for k in s[key]})
            out[key] = {k: float(np.nanmedian([s[key][k] for s in stats if k in s[key]])) for k in keys}
        else:
            out[key] = float(np.nanmean([s.get(key, np.nan) for s in stats]))
    return out


def synthetic_frames(n: int = 8, seed: int = 0, noise: DepthNoise | None = None,
                     intrinsics: Sequence[float] = KINECT) -> list[np.ndarray]:
    """``n`` depth images rendered in random rooms from random hand-held-like poses."""
    scene_ss, noise_ss = np.random.SeedSequence(seed).spawn(2)
    rng, nrng = np.random.default_rng(scene_ss), np.random.default_rng(noise_ss)  # noise never moves the cameras
    frames = []
    sc = None
    for i in range(n):
        if i % 2 == 0:
            sc = as_scene(make_room(rng, size_range=(3.0, 6.0)), ROOM_SHELL_TRIANGLES)
        pose, _ = random_camera_pose(sc, rng, intrinsics=intrinsics)
        frames.append(scan(sc, pose, intrinsics, noise, nrng).depth)
    return frames


def compare_with_real(frames_dir: str | Path, n_synthetic: int = 8, seed: int = 0, noise: DepthNoise | None = None,
                      max_frames: int = 50) -> str:
    """A table of :func:`depth_statistics` on real Kinect frames vs synthetic frames.

    ``frames_dir`` holds ``*.depth.png`` (16-bit mm) files, searched recursively.
    Scalars are averaged over frames, per-depth values are medians over frames.
    """
    files = sorted(Path(frames_dir).rglob("*.depth.png"))[:max_frames]
    if not files:
        raise InputError(f"no *.depth.png under {frames_dir}")
    real = _merge_stats([depth_statistics(load_depth_png(f)) for f in files])
    synth = _merge_stats([depth_statistics(d) for d in synthetic_frames(n_synthetic, seed, noise)])
    lines = [f"{'statistic':<28}{'real (' + str(len(files)) + ')':>14}{'synthetic (' + str(n_synthetic) + ')':>18}"]

    def row(name, a, b, fmt="{:.4f}"):
        fa = "-" if a is None or not np.isfinite(a) else fmt.format(a)
        fb = "-" if b is None or not np.isfinite(b) else fmt.format(b)
        lines.append(f"{name:<28}{fa:>14}{fb:>18}")

    for k in ("invalid_fraction", "edge_fraction", "invalid_at_edges", "invalid_off_edges", "depth_p5", "depth_p50", "depth_p95"):
        row(k, real.get(k), synth.get(k), "{:.3f}")
    row("quant_k (1/m)", real["quant_k"], synth["quant_k"], "{:.2e}")
    for c in DEPTH_BINS:
        row(f"quant step @{c:.2f} m (mm)", real["quant_step_mm"].get(c), synth["quant_step_mm"].get(c), "{:.1f}")
    for c in DEPTH_BINS:
        row(f"plane resid @{c:.2f} m (mm)", real["plane_residual_mm"].get(c), synth["plane_residual_mm"].get(c), "{:.2f}")
    return "\n".join(lines)
