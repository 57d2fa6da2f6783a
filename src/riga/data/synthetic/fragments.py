"""3DMatch-like fragments: consecutive views fused on a voxel grid.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from riga.data.synthetic.raycast import as_scene
from riga.data.synthetic.sensor import DepthNoise, Intrinsics, KINECT, scan
from riga.geometry.cloud import PointCloud
from riga.geometry.sampling import voxel_downsample
from riga.geometry.se3 import inverse_transform, rotate_vectors, transform_points


VOXEL = 0.025
OVERLAP_RADIUS = 0.0375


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
