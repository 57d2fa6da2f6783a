"""Pairs of the LiDAR studies: the BALM hall (evaluation only) as ``riga benchmark --suite lidar``
draws them (riga.data.lidar_sequence), and the KITTI-format / Velodyne scans of ``outdoor/``
(free for tuning) moved the same way.

Experiments import riga, never the reverse.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from riga.data.lidar_sequence import PosedLidarSequence, gap_pairs, moved_pair, scan_motion
from riga.data.pair import RegistrationPair
from riga.geometry.cloud import PointCloud
from riga.geometry.se3 import inverse_transform, transform_points

DATA = Path(os.environ.get("RIGA_DATA", "/work/shared/data"))
BALM = DATA / "lidar-indoor" / "balm-hall-89-posed"
HERE = Path(__file__).resolve().parent
NEAR_GAPS = (2, 4, 8, 12)
FAR_GAPS = (24, 32, 40, 48)
_SEQ: dict = {}


def balm() -> PosedLidarSequence:
    if "balm" not in _SEQ:
        _SEQ["balm"] = PosedLidarSequence.open(BALM)
    return _SEQ["balm"]


def balm_pairs(gaps, seeds=(0, 1, 2), per_gap: int = 3) -> list[RegistrationPair]:
    """The suite's pairs of ``gaps`` (same starts, same motions)."""
    seq, cache = balm(), _SEQ.setdefault("scans", {})
    return [moved_pair(seq, i, j, s, 5.0, cache) for s in seeds for i, j in gap_pairs(len(seq), gaps, per_gap)]


def kitti_velodyne_pairs(seeds=(0, 1, 2)) -> list[RegistrationPair]:
    """Tuning pairs that are not BALM: the two consecutive KITTI-format HDL-64 scans (truth:
    ICP of one onto the other from the identity, they are 0.1 s apart) and the Velodyne pair
    (its reference registration), each scan under the seeded motions."""
    from riga.data.kitti import read_scan
    from riga.geometry.io import load_cloud

    out = []
    k = DATA / "outdoor" / "kitti-format-scans"
    v = DATA / "outdoor" / "velodyne-pair"
    a, b = read_scan(k / "000000.bin"), read_scan(k / "000001.bin")
    T_k = _icp_truth(a, b)
    src_v, tgt_v = load_cloud(v / "source.ply").points, load_cloud(v / "target.ply").points
    T_v = np.loadtxt(v / "T_target_source.txt")
    for s in seeds:
        for name, (ps, pt, T) in {"kitti": (a, b, T_k), "velodyne": (src_v, tgt_v, T_v)}.items():
            Ms, Mt = scan_motion(s, 1000), scan_motion(s, 1001)
            src = PointCloud(transform_points(Ms, ps), sensor=Ms[:3, 3])
            tgt = PointCloud(transform_points(Mt, pt), sensor=Mt[:3, 3])
            out.append(RegistrationPair(src, tgt, Mt @ T @ inverse_transform(Ms), name=f"{name}/s{s}",
                                        meta=dict(seed=s, gap=1, i=0, j=1)))
    return out


# harder tuning pairs: (scan, disc radius, centre offsets) in metres, for cropped_pairs
CROPS = {"kitti": (20.0, (16.0, 22.0, 28.0)), "velodyne": (8.0, (7.0, 9.0, 11.0))}


def cropped_pairs(seeds=(0, 1, 2)) -> list[RegistrationPair]:
    """Harder tuning pairs than :func:`kitti_velodyne_pairs`, still not BALM: the source keeps the
    points of its scan within a disc (``CROPS`` radius) around its sensor, the target the points of
    the other scan within a disc of the same radius whose centre lies ``offset`` metres away in a
    seeded direction, so the two share a lens of the ground and what stands on it (less overlap as
    the offset grows, and a corridor to slide along). Each scan is then moved by the seed's motions."""
    out = []
    for s in seeds:
        rng = np.random.default_rng([int(s), 41])
        for base in kitti_velodyne_pairs((s,)):
            name = base.name.split("/")[0]
            radius, offsets = CROPS[name]
            Ms, Mt = scan_motion(s, 1000), scan_motion(s, 1001)
            src_local = transform_points(inverse_transform(Ms), base.source.points)
            tgt_local = transform_points(inverse_transform(Mt), base.target.points)
            keep_s = np.linalg.norm(src_local[:, :2], axis=1) < radius
            for off in offsets:
                a = rng.uniform(0, 2 * np.pi)
                centre = off * np.array([np.cos(a), np.sin(a)])
                keep_t = np.linalg.norm(tgt_local[:, :2] - centre, axis=1) < radius
                src = PointCloud(base.source.points[keep_s], sensor=base.source.sensor)
                tgt = PointCloud(base.target.points[keep_t], sensor=base.target.sensor)
                out.append(RegistrationPair(src, tgt, base.transform, name=f"{name}-crop{off:g}/s{s}",
                                            meta=dict(seed=s, gap=1, i=0, j=1, offset=off)))
    return out


def _icp_truth(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    import open3d as o3d

    reg = o3d.pipelines.registration
    pa = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(a)).voxel_down_sample(0.2)
    pb = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(b)).voxel_down_sample(0.2)
    pb.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=1.0, max_nn=30))
    T = np.eye(4)
    for r in (1.0, 0.5, 0.2):
        T = reg.registration_icp(pa, pb, r, T, reg.TransformationEstimationPointToPlane(),
                                 reg.ICPConvergenceCriteria(max_iteration=50)).transformation
    return np.asarray(T)


def errors(T_gt: np.ndarray, T: np.ndarray) -> tuple[float, float]:
    from riga.evaluation.metrics import relative_rotation_error, relative_translation_error

    return (float(relative_rotation_error(T_gt[:3, :3], T[:3, :3])),
            float(relative_translation_error(T_gt[:3, 3], T[:3, 3])))


def ok(T_gt: np.ndarray, T: np.ndarray, rre: float = 5.0, rte: float = 2.0) -> bool:
    a, b = errors(T_gt, T)
    return a < rre and b < rte
