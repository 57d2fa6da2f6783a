"""Pairs, ground truth and the per-pair cache of the flip analysis (experiments import riga,
never the reverse).

Objects: the shared meshes under the ModelNet / PRNet noise protocol (ModelNetProtocol with
noise, Euler angles in [0, 180°], translation U(-0.5, 0.5), 768-of-1024 viewpoint crops).
Seed s samples each mesh's surface with ModelNetMeshPairs(seed=s) and draws pair k of mesh m
from pair_rng(index = 100000 s + 1000 k + m), so the seeds share no pair.

LiDAR: the BALM hall sequence (evaluation only). A pair (i, j) of list positions j - i in
GAPS; each scan is moved by its own seeded random rotation (uniform on SO(3)) and a
translation of up to 5 m per axis; the moved scan's sensor is where its origin went.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from riga.data.modelnet import ModelNetMeshPairs, ModelNetProtocol, make_modelnet_pair, pair_rng
from riga.data.pair import RegistrationPair
from riga.evaluation.metrics import relative_rotation_error, relative_translation_error
from riga.evaluation.shape_sets import SHARED_MESHES
from riga.geometry.cloud import PointCloud
from riga.geometry.se3 import inverse_transform, make_transform, random_rotation, transform_points

DATA = Path(os.environ.get("RIGA_DATA", "/work/shared/data"))
HERE = Path(__file__).resolve().parent
CACHE = Path(os.environ.get("FLIP_CACHE", HERE / "cache"))

OBJECT_MESHES = list(SHARED_MESHES)  # the shared meshes of riga.evaluation.shape_sets
# trimesh-models/ballA.off is left out: a sphere (radius spread 0.5 %), any rotation fits it
PROTOCOL = ModelNetProtocol(max_angle_deg=180.0, noise=True)

BALM = DATA / "lidar-indoor" / "balm-hall-89-posed"
FAR_GAPS = (24, 32, 40, 48)
FAR_STARTS = (0, 20, 40)  # 4 gaps x 3 starts = 12 far pairs per motion seed
MAX_SHIFT = 5.0


def object_pairs(seed: int, pairs_per_mesh: int = 4, meshes=OBJECT_MESHES) -> list[RegistrationPair]:
    paths = [DATA / "objects" / m for m in meshes]
    ds = ModelNetMeshPairs(paths, PROTOCOL, points_per_mesh=2048, seed=seed)
    out = []
    for m in range(len(ds)):
        for k in range(pairs_per_mesh):
            rng = pair_rng(PROTOCOL, 100000 * seed + 1000 * k + m, train=False)
            out.append(make_modelnet_pair(ds.points(m), rng, PROTOCOL,
                                          name=f"obj-s{seed}-{m:02d}{ds.paths[m].stem}-{k}",
                                          meta=dict(mesh=ds.paths[m].stem, seed=seed, k=k)))
    return out


def balm_poses() -> dict[int, np.ndarray]:
    poses = {}
    for line in (BALM / "poses_lidar_to_world.txt").read_text().splitlines():
        if line.startswith("#") or not line.strip():
            continue
        v = line.split()
        poses[int(v[0])] = np.array([float(x) for x in v[2:18]]).reshape(4, 4)
    return poses


def balm_indices() -> list[int]:
    return sorted(balm_poses())


def _motion(seed: int, scan: int) -> np.ndarray:
    rng = np.random.default_rng([seed, scan])
    return make_transform(random_rotation(rng), rng.uniform(-MAX_SHIFT, MAX_SHIFT, 3))


def lidar_pair(i: int, j: int, seed: int) -> RegistrationPair:
    """Source = list position i, target = position j, each under its motion of ``seed``."""
    idx, poses = balm_indices(), balm_poses()
    a, b = idx[i], idx[j]
    Ms, Mt = _motion(seed, a), _motion(seed, b)
    ps = np.load(BALM / "scans" / f"full{a:03d}.npy").astype(np.float64)
    pt = np.load(BALM / "scans" / f"full{b:03d}.npy").astype(np.float64)
    src = PointCloud(transform_points(Ms, ps), sensor=Ms[:3, 3])
    tgt = PointCloud(transform_points(Mt, pt), sensor=Mt[:3, 3])
    T = Mt @ inverse_transform(poses[b]) @ poses[a] @ inverse_transform(Ms)
    return RegistrationPair(src, tgt, T, name=f"balm-s{seed}-{i:02d}-{j:02d}", meta=dict(i=i, j=j, seed=seed, gap=j - i))


def lidar_far_pairs(seed: int) -> list[RegistrationPair]:
    return [lidar_pair(s, s + g, seed) for g in FAR_GAPS for s in FAR_STARTS]


def errors(T_gt: np.ndarray, T: np.ndarray) -> tuple[float, float]:
    """(RRE degrees, RTE) of pose T against T_gt."""
    return (float(relative_rotation_error(T_gt[:3, :3], T[:3, :3])),
            float(relative_translation_error(T_gt[:3, 3], T[:3, 3])))


def success(kind: str, rre: float, rte: float) -> bool:
    return rre < 5.0 if kind == "object" else (rre < 5.0 and rte < 2.0)
