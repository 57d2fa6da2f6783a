"""A virtual-scanner sequence: a procedural room scanned along a closed trajectory into
fragments with ground-truth poses, for tests and benchmarks of ``riga map``.

The camera stands at a free spot of a :func:`~riga.data.synthetic.make_room` room and
turns a full circle (with a small sideways wobble), so fragment ``k`` overlaps ``k±1``
strongly, ``k±2`` a little, and the last one closes the loop with the first. Each
fragment fuses ``views`` frames in its first camera's frame (3DMatch style) and is then
moved by an unknown random rigid motion; the ground truth keeps track of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from riga.data.synthetic import (
    ROOM_SHELL_TRIANGLES,
    as_scene,
    camera_pose_from_angles,
    make_fragment,
    make_room,
    random_camera_pose,
)
from riga.errors import InputError
from riga.geometry.cloud import PointCloud
from riga.geometry.se3 import inverse_transform, make_transform, random_rotation, transform_points


@dataclass
class ScanSequence:
    """``clouds[k]``: fragment k in its own (moved) frame; ``poses``: (n, 4, 4) ground-truth
    fragment-to-world poses of those clouds; ``motions``: (n, 4, 4) the motion each fragment
    was given (camera frame -> cloud frame); ``sensors``: (n, 3) each fragment's first
    camera centre in its cloud's frame."""

    clouds: list[PointCloud]
    poses: np.ndarray
    motions: np.ndarray
    sensors: np.ndarray
    seed: int

    def __len__(self) -> int:
        return len(self.clouds)

    def relative(self, i: int, j: int) -> np.ndarray:
        """(4, 4) ground truth mapping fragment ``j`` into fragment ``i`` (a gt.log record ``i j``)."""
        return inverse_transform(self.poses[i]) @ self.poses[j]

    def save(self, folder: str | Path) -> list[Path]:
        """``cloud_bin_k.ply`` per fragment and ``gt_poses.log`` (3DMatch format, record ``k k n``
        then the ground-truth pose of fragment k) into ``folder``."""
        from riga.geometry.io import save_cloud

        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        paths = [save_cloud(folder / f"cloud_bin_{k}.ply", PointCloud(c.points)) for k, c in enumerate(self.clouds)]
        from riga.data.logio import LogRecord, write_log

        n = len(self.poses)
        write_log(folder / "gt_poses.log", [LogRecord(k, k, n, P) for k, P in enumerate(self.poses)])
        return paths


def make_scan_sequence(
    seed: int = 0,
    n_fragments: int = 12,
    views: int = 5,
    view_span_deg: float = 50.0,
    wobble: float = 0.15,
    max_points: int = 20000,
    resolution_scale: float = 0.5,
    max_translation: float = 1.0,
    move: bool = True,
    step_deg: float | None = None,
    room_kwargs: dict | None = None,
) -> ScanSequence:
    """A closed loop of ``n_fragments`` fragments (see the module docstring).

    Fragment k's cameras look at yaw ``step·k + [0, view_span]`` (``step_deg``, default
    360/n: a closed loop; smaller gives an open arc) from points on a circle of
    radius ``wobble`` m around a free spot of the room (``room_kwargs`` go to
    :func:`~riga.data.synthetic.make_room`; the default is a furnished 4-6 m room). With ``move``, each fragment is moved by a
    random rotation (uniform on SO(3)) and a translation U(-max_translation, max_translation)³.
    """
    if n_fragments < 3:
        raise InputError(f"n_fragments must be >= 3, got {n_fragments}")
    if views < 1:
        raise InputError(f"views must be >= 1, got {views}")
    rng = np.random.default_rng(seed)
    kw = {"size_range": (4.0, 6.0), "n_furniture": (8, 12), "clutter_density": 10.0} | (room_kwargs or {})
    sc = as_scene(make_room(rng, **kw), ROOM_SHELL_TRIANGLES)
    pose, (yaw0, pitch, roll) = random_camera_pose(sc, rng, pitch_range_deg=(-25.0, 0.0))
    centre = pose[:3, 3]
    clouds, poses, motions, sensors = [], [], [], []
    for k in range(n_fragments):
        cams = []
        for v in range(views):
            step = math.radians(step_deg) if step_deg is not None else 2 * math.pi / n_fragments
            a = yaw0 + step * k + math.radians(view_span_deg) * v / max(1, views - 1)
            eye = centre + wobble * np.array([math.cos(a + 1.0), math.sin(a + 1.0), 0.0])
            cams.append(camera_pose_from_angles(eye, a, pitch, roll))
        frag = make_fragment(sc, np.stack(cams), rng=rng, max_points=max_points, resolution_scale=resolution_scale)
        M = np.eye(4)
        if move:
            M = make_transform(random_rotation(rng), rng.uniform(-max_translation, max_translation, 3))
        clouds.append(PointCloud(transform_points(M, frag.points), sensor=M[:3, 3].copy()))
        poses.append(cams[0] @ inverse_transform(M))
        motions.append(M)
        sensors.append(M[:3, 3].copy())
    return ScanSequence(clouds, np.stack(poses), np.stack(motions), np.stack(sensors), int(seed))
