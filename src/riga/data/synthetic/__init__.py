"""Synthetic data: procedural meshes, a virtual Kinect, fragments and pairs.

No real training set is reachable, so riga makes its own, one module per step:

* :mod:`.primitives`, :mod:`.rooms`, :mod:`.objects`: procedural indoor rooms
  (:func:`make_room`) and objects (:func:`make_object`), or user meshes (:func:`load_mesh_file`);
* :mod:`.raycast`: ray casting against them (:class:`RayScene`);
* :mod:`.sensor`: a virtual depth camera with a Kinect-v1-like noise model
  (:func:`scan`, :class:`DepthNoise`);
* :mod:`.cameras`: camera poses in a room's free space and hand-held trajectories;
* :mod:`.fragments`: consecutive views fused into 3DMatch-like fragments (:func:`make_fragment`);
* :mod:`.pairs`: :class:`~riga.data.pair.RegistrationPair` of fragments or object views
  (:func:`make_indoor_pair`, :func:`make_object_pair`, :class:`SyntheticPairs`);
* :mod:`.calibration`: the scanner held against real depth frames (:func:`compare_with_real`).

Everything is deterministic given a seed (or a ``numpy.random.Generator``). Transforms
follow riga's rule ``x_target = R @ x_source + t``.
"""

from __future__ import annotations

from riga.data.synthetic.calibration import (
    compare_with_real,
    depth_statistics,
    load_depth_png,
    synthetic_frames,
)
from riga.data.synthetic.cameras import (
    camera_pose_from_angles,
    look_at_pose,
    random_camera_pose,
    random_trajectory,
)
from riga.data.synthetic.fragments import OVERLAP_RADIUS, VOXEL, make_fragment, make_single_view
from riga.data.synthetic.objects import load_mesh_file, make_object, normalize_mesh
from riga.data.synthetic.pairs import SyntheticPairs, make_indoor_pair, make_object_pair
from riga.data.synthetic.raycast import RayScene, as_scene, sample_surface
from riga.data.synthetic.rooms import ROOM_SHELL_TRIANGLES, make_room
from riga.data.synthetic.sensor import DepthNoise, Intrinsics, KINECT, Scan, scan

__all__ = [
    "VOXEL",
    "OVERLAP_RADIUS",
    "ROOM_SHELL_TRIANGLES",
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
    "make_indoor_pair",
    "make_object_pair",
    "SyntheticPairs",
    "depth_statistics",
    "synthetic_frames",
    "load_depth_png",
    "compare_with_real",
]
