"""Camera poses in a room's free space: looking at a point, random views, hand-held trajectories.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from riga.data.synthetic.raycast import RayScene, as_scene
from riga.data.synthetic.sensor import Intrinsics, KINECT, _pixel_rays
from riga.errors import DataGenerationError
from riga.geometry.se3 import axis_angle_to_matrix, make_transform, rotate_vectors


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
