"""Data set loaders: ModelNet40, 3DMatch / 3DLoMatch, pairs.json, KITTI, augmentations.

Synthetic fixtures are written in the exact on-disk formats of the real data sets
(HDF5 shards, legacy torch pickles + metadata pickles, KITTI .bin / poses / calib).
"""

from __future__ import annotations

import pickle
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from riga.data import augment
from riga.data.kitti import KittiPairs, select_pairs
from riga.data.modelnet import ModelNet40Pairs, ModelNetMeshPairs, ModelNetProtocol
from riga.data.threedmatch import ThreeDMatchPairs, load_metadata, pairs_from_json
from riga.errors import InputError
from riga.geometry.se3 import transform_points, inverse_transform, make_transform, rotation_angle

# --------------------------------------------------------------------------- helpers


def _nn(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return cKDTree(b).query(a)[0]


def _aligned_median(pair, radius: float = 0.1) -> tuple[float, float]:
    """(median NN distance of the source points within ``radius`` after T, their fraction)."""
    d = _nn(transform_points(pair.transform, pair.source.points), pair.target.points)
    m = d < radius
    return float(np.median(d[m])) if m.any() else np.inf, float(m.mean())


def _shape(kind: int, rng: np.random.Generator, n: int = 2048) -> tuple[np.ndarray, np.ndarray]:
    """Simple closed surfaces with exact normals: sphere, ellipsoid, torus, cylinder."""
    u = rng.uniform(0, 2 * np.pi, n)
    v = rng.uniform(-1, 1, n)
    if kind in (0, 1):
        s = np.sqrt(1 - v**2)
        p = np.stack([s * np.cos(u), s * np.sin(u), v], 1)
        axes = np.array([0.8, 0.8, 0.8]) if kind == 0 else np.array([0.9, 0.5, 0.3])
        pts, nrm = p * axes, p / axes
    elif kind == 2:
        w = np.pi * v
        R, r = 0.6, 0.25
        pts = np.stack([(R + r * np.cos(w)) * np.cos(u), (R + r * np.cos(w)) * np.sin(u), r * np.sin(w)], 1)
        nrm = np.stack([np.cos(w) * np.cos(u), np.cos(w) * np.sin(u), np.sin(w)], 1)
    else:
        pts = np.stack([0.5 * np.cos(u), 0.5 * np.sin(u), 0.8 * v], 1)
        nrm = np.stack([np.cos(u), np.sin(u), np.zeros(n)], 1)
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    return pts.astype(np.float32), nrm.astype(np.float32)


@pytest.fixture(scope="module")
def modelnet_root(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("mn") / "modelnet40_ply_hdf5_2048"
    root.mkdir()
    rng = np.random.default_rng(0)
    names = [f"cat{i:02d}" for i in range(40)]
    (root / "shape_names.txt").write_text("\n".join(names) + "\n")
    for split, labels in (("train", [0, 5, 20, 33]), ("test", [1, 19, 21, 39])):
        shapes = [_shape(k, rng) for k in range(4)]
        with h5py.File(root / f"ply_data_{split}0.h5", "w") as f:
            f.create_dataset("data", data=np.stack([s[0] for s in shapes]))
            f.create_dataset("normal", data=np.stack([s[1] for s in shapes]))
            f.create_dataset("label", data=np.array(labels, dtype=np.uint8).reshape(-1, 1))
    return root


# --------------------------------------------------------------------------- augment


def test_augment_rotations_and_noise():
    rng = np.random.default_rng(1)
    for _ in range(20):
        R, ang = augment.random_euler_rotation(rng, np.pi / 4)
        assert np.all((ang >= 0) & (ang <= np.pi / 4))
        ref = Rotation.from_euler("zyx", ang[::-1]).as_matrix()  # PRNet's scipy equivalent
        np.testing.assert_allclose(R, ref, atol=1e-12)
        Q, e = augment.random_euler_rotation_zyx(rng)
        np.testing.assert_allclose(Q, Rotation.from_euler("zyx", e).as_matrix(), atol=1e-12)
        assert np.all(np.abs(augment.random_translation(rng, 0.5)) <= 0.5)
    pts = rng.normal(size=(500, 3))
    noisy = augment.gaussian_noise(pts, rng, 0.01, 0.05)
    assert noisy.shape == pts.shape and np.abs(noisy - pts).max() <= 0.05 + 1e-12
    assert np.abs(augment.uniform_noise(pts, rng, 0.02) - pts).max() <= 0.02
    idx, vp = augment.partial_crop(rng.normal(size=(1024, 3)), rng, 768)
    assert idx.shape == (768,) and len(set(idx.tolist())) == 768 and np.all(np.abs(np.abs(vp) - 500) <= 1)
    keep, _ = augment.plane_crop(rng.normal(size=(1024, 3)), rng, 0.7)
    assert len(keep) == 717
    with pytest.raises(InputError):
        augment.viewpoint_crop(pts, np.zeros(3), 501)


# --------------------------------------------------------------------------- ModelNet40


def test_modelnet_partial_pairs(modelnet_root):
    proto = ModelNetProtocol(max_angle_deg=45.0)
    ds = ModelNet40Pairs(modelnet_root.parent, split="test", protocol=proto)
    assert len(ds) == 4
    for i in range(len(ds)):
        p = ds[i]
        assert len(p.source) == 768 and len(p.target) == 768
        ang = p.meta["euler_xyz"]
        assert np.all((ang >= 0) & (ang < np.pi / 4 + 1e-12))
        assert rotation_angle(p.transform[:3, :3]) <= np.deg2rad(45) * np.sqrt(3) + 1e-9
        assert np.all(np.abs(p.transform[:3, 3]) <= 0.5)
        # noise-free: points kept by both crops correspond exactly under T
        si, ti = p.meta["source_index"], p.meta["target_index"]
        common, a, b = np.intersect1d(si, ti, return_indices=True)
        assert len(common) > 0 and len(common) < 768  # partial overlap
        np.testing.assert_allclose(transform_points(p.transform, p.source.points[a]), p.target.points[b], atol=1e-6)
        vp = p.meta["viewpoint"]
        for cloud in (p.source, p.target):
            np.testing.assert_allclose(cloud.sensor, vp)
            np.testing.assert_allclose(np.linalg.norm(cloud.normals, axis=1), 1.0, atol=1e-6)
            assert np.all(np.einsum("ij,ij->i", vp - cloud.points, cloud.normals) >= 0)
    # deterministic per index on the test split
    a, b = ds[2], ModelNet40Pairs(modelnet_root, split="test", protocol=proto)[2]
    np.testing.assert_array_equal(a.source.points, b.source.points)
    np.testing.assert_array_equal(a.transform, b.transform)
    assert not np.allclose(ds[1].transform, ds[2].transform)


def test_modelnet_reproduces_prnet_stream(modelnet_root):
    """rng='legacy' draws exactly what PRNet's __getitem__ draws after np.random.seed(item)."""
    proto = ModelNetProtocol(max_angle_deg=180.0, noise=True, normals="none")
    ds = ModelNet40Pairs(modelnet_root, split="test", protocol=proto)
    item = 3
    with h5py.File(modelnet_root / "ply_data_test0.h5", "r") as f:
        pc = f["data"][item][:1024].astype(np.float64)
    rs = np.random.RandomState(item)
    ax, ay, az = (rs.uniform() * np.pi for _ in range(3))
    t = np.array([rs.uniform(-0.5, 0.5) for _ in range(3)])
    pc1 = pc.T
    pc2 = Rotation.from_euler("zyx", [az, ay, ax]).apply(pc1.T).T + t[:, None]
    pc1 = rs.permutation(pc1.T).T
    pc2 = rs.permutation(pc2.T).T
    pc1 = pc1 + np.clip(0.01 * rs.randn(*pc1.shape), -0.05, 0.05)
    pc2 = pc2 + np.clip(0.01 * rs.randn(*pc2.shape), -0.05, 0.05)
    vp = rs.random(size=(1, 3)) + np.array([[500, 500, 500]]) * rs.choice([1, -1, 1, -1])
    i1 = np.argsort(np.linalg.norm(pc1.T - vp, axis=1))[:768]
    i2 = np.argsort(np.linalg.norm(pc2.T - vp, axis=1))[:768]
    p = ds[item]
    np.testing.assert_allclose(p.transform[:3, 3], t)
    np.testing.assert_allclose(p.source.points, pc1.T[i1], atol=1e-9)
    np.testing.assert_allclose(p.target.points, pc2.T[i2], atol=1e-9)
    assert p.source.normals is None


def test_modelnet_unseen_train_epochs_and_plane_crop(modelnet_root):
    unseen = ModelNetProtocol(categories="unseen", max_angle_deg=180.0, normals="none")
    tr = ModelNet40Pairs(modelnet_root, split="train", protocol=unseen)
    te = ModelNet40Pairs(modelnet_root, split="test", protocol=unseen)
    assert sorted(tr.labels.tolist()) == [0, 5] and sorted(te.labels.tolist()) == [21, 39]
    assert te[0].meta["category"] == "cat21"
    a0, a0b = tr[0].transform, tr[0].transform
    np.testing.assert_array_equal(a0, a0b)
    tr.set_epoch(1)
    assert not np.allclose(tr[0].transform, a0)  # train pairs change per epoch
    plane = ModelNet40Pairs(modelnet_root, split="test",
                            protocol=ModelNetProtocol(crop="plane", noise=True, noise_stage="after_crop"))
    p = plane[0]
    assert len(p.source) == 717 and len(p.target) == 717
    np.testing.assert_allclose(np.linalg.norm(p.source.normals, axis=1), 1.0, atol=1e-6)
    with pytest.raises(InputError):
        ModelNetProtocol(crop="sphere")
    with pytest.raises(InputError):
        ModelNet40Pairs(modelnet_root / "missing", split="test")


def test_modelnet_mesh_pairs(tmp_path, data_root):
    glued = tmp_path / "glued.off"  # ModelNet's header quirk
    glued.write_text("OFF8 6 0\n" + "".join(f"{x} {y} {z}\n" for x in (0, 2) for y in (0, 2) for z in (0, 2))
                     + "4 0 1 3 2\n4 4 6 7 5\n4 0 4 5 1\n4 2 3 7 6\n4 0 2 6 4\n4 1 5 7 3\n")
    paths = [data_root / "objects" / "modelnet40-meshes" / "airplane_0627.off", glued]
    ds = ModelNetMeshPairs(paths, ModelNetProtocol(max_angle_deg=180.0), points_per_mesh=1024, seed=0)
    for i in range(len(ds)):
        base = ds.points(i)
        assert base.shape == (1024, 3) and np.linalg.norm(base, axis=1).max() <= 1 + 1e-9
        p = ds[i]
        assert len(p.source) == 768
        si, ti = p.meta["source_index"], p.meta["target_index"]
        _, a, b = np.intersect1d(si, ti, return_indices=True)
        np.testing.assert_allclose(transform_points(p.transform, p.source.points[a]), p.target.points[b], atol=1e-9)
    np.testing.assert_array_equal(ds[0].source.points, ModelNetMeshPairs(paths)[0].source.points)


# --------------------------------------------------------------------------- 3DMatch


def _room(rng: np.random.Generator, n: int = 2000) -> np.ndarray:
    """Points on the floor and two walls of a 4 m room."""
    k = n // 3
    floor = np.c_[rng.uniform(0, 4, k), rng.uniform(0, 4, k), np.zeros(k)]
    wall1 = np.c_[np.zeros(k), rng.uniform(0, 4, k), rng.uniform(0, 3, k)]
    wall2 = np.c_[rng.uniform(0, 4, n - 2 * k), np.zeros(n - 2 * k), rng.uniform(0, 3, n - 2 * k)]
    return np.vstack([floor, wall1, wall2])


@pytest.fixture(scope="module")
def predator_root(tmp_path_factory):
    """Predator layout with two fragments of the same world points and both metadata layouts."""
    root = tmp_path_factory.mktemp("3dm")
    scene = root / "indoor" / "test" / "room"
    scene.mkdir(parents=True)
    rng = np.random.default_rng(3)
    world = _room(rng)
    poses = [make_transform(Rotation.from_euler("zyx", rng.uniform(-1, 1, 3)).as_matrix(), rng.uniform(-2, 2, 3))
             for _ in range(2)]  # fragment -> world
    for k, P in enumerate(poses):
        torch.save(transform_points(inverse_transform(P), world), scene / f"cloud_bin_{k}.pth",
                   _use_new_zipfile_serialization=False)
    T10 = inverse_transform(poses[0]) @ poses[1]  # fragment 1 -> fragment 0
    geo = [{"overlap": np.float64(1.0), "pcd0": "test/room/cloud_bin_0.pth", "pcd1": "test/room/cloud_bin_1.pth",
            "rotation": T10[:3, :3].copy(), "translation": T10[:3, 3].copy(), "scene_name": "room",
            "frag_id0": 0, "frag_id1": 1}]
    pred = {"src": ["test/room/cloud_bin_1.pth"], "tgt": ["test/room/cloud_bin_0.pth"],
            "rot": [T10[:3, :3].copy()], "trans": [T10[:3, 3:4].copy()], "overlap": [1.0]}
    for name, obj in (("geo.pkl", geo), ("pred.pkl", pred)):
        with open(root / name, "wb") as f:
            pickle.dump(obj, f)
    return root, T10


def test_threedmatch_direction_both_layouts(predator_root):
    root, T10 = predator_root
    for meta in ("geo.pkl", "pred.pkl"):
        ds = ThreeDMatchPairs(root, metadata=root / meta, max_points=None)
        p = ds[0]
        np.testing.assert_allclose(p.transform, T10, atol=1e-12)
        np.testing.assert_allclose(transform_points(p.transform, p.source.points), p.target.points, atol=1e-9)
        assert p.meta["source_id"] == 1 and p.meta["target_id"] == 0
        np.testing.assert_array_equal(p.source.sensor, np.zeros(3))
    sub = ThreeDMatchPairs(root, metadata=root / "geo.pkl", max_points=1500)
    a, b = sub[0], sub[0]
    assert len(a.source) == 1500 and len(a.target) == 1500
    np.testing.assert_array_equal(a.source.points, b.source.points)  # seeded
    with pytest.raises(InputError):
        ThreeDMatchPairs(root / "nowhere", metadata=root / "geo.pkl")
    with pytest.raises(InputError):
        ThreeDMatchPairs(root)  # no 3DMatch.pkl found


def test_threedmatch_rotated_consistent(predator_root):
    root, T10 = predator_root
    p = ThreeDMatchPairs(root, metadata=root / "geo.pkl", rotated=True, max_points=None)[0]
    np.testing.assert_allclose(transform_points(p.transform, p.source.points), p.target.points, atol=1e-9)
    # the peers' recipe: np.random.seed(index); rand(3)·2π; from_euler('zyx'); coin rand(1) > 0.5
    rs = np.random.RandomState(0)
    Q = Rotation.from_euler("zyx", rs.rand(3) * 2 * np.pi).as_matrix()
    which = "source" if rs.rand(1)[0] > 0.5 else "target"
    assert p.meta["rotated"] == which
    np.testing.assert_allclose(p.meta["rotation"], Q, atol=1e-12)
    cloud = p.source if which == "source" else p.target
    np.testing.assert_allclose(cloud.sensor, np.zeros(3), atol=1e-12)


def test_threedmatch_real_metadata_direction(tmp_path, data_root):
    frag = data_root / "3dmatch" / "fragments" / "7-scenes-redkitchen"
    scene = tmp_path / "indoor" / "test" / "7-scenes-redkitchen"
    scene.mkdir(parents=True)
    for k in (0, 5):
        (scene / f"cloud_bin_{k}.pth").symlink_to(frag / f"cloud_bin_{k}.pth")
    meta = data_root / "3dmatch" / "metadata" / "3DMatch.pkl"
    assert len(load_metadata(meta)) == 1623
    ds = ThreeDMatchPairs(tmp_path, metadata=meta, skip_missing=True)
    assert len(ds) == 1
    p = ds[0]
    assert (p.meta["target_id"], p.meta["source_id"]) == (0, 5)
    med, frac = _aligned_median(p)
    assert med < 0.03 and frac > 0.3
    wrong = _aligned_median(type(p)(p.source, p.target, inverse_transform(p.transform)))
    assert wrong[1] < frac * 0.7 or wrong[0] > 0.03  # the other direction does not align
    r = ThreeDMatchPairs(tmp_path, metadata=meta, skip_missing=True, rotated=True)[0]
    med_r, frac_r = _aligned_median(r)
    assert med_r < 0.03 and abs(frac_r - frac) < 1e-9


def test_pairs_from_json_real(data_root):
    pairs = pairs_from_json(data_root)
    assert len(pairs) == 16
    for p in pairs:
        med, frac = _aligned_median(p)
        assert med < 0.03, p.name
        assert frac > 0.5 * p.overlap, p.name
        assert len(p.source) < 40000  # raw ones were voxelised
    moved = pairs_from_json(data_root, motions=1, seed=0)
    assert len(moved) == 16
    m, o = moved[0], pairs[0]
    assert rotation_angle(m.meta["A"][:3, :3]) > 1e-3
    np.testing.assert_allclose(m.source.sensor, m.meta["A"][:3, 3])
    np.testing.assert_allclose(transform_points(m.transform, m.source.points),
                               transform_points(m.meta["B"] @ o.transform, o.source.points), atol=1e-9)


# --------------------------------------------------------------------------- KITTI


def _kitti_positions(n: int = 111) -> np.ndarray:
    z = np.where(np.arange(n) < 15, 0.7 * np.arange(n), 10.5 + 0.23 * (np.arange(n) - 15))
    return np.c_[np.zeros(n), np.zeros(n), z]


@pytest.fixture(scope="module")
def kitti_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("kitti")
    seq = root / "velodyne" / "sequences" / "08"
    (seq / "velodyne").mkdir(parents=True)
    (root / "poses").mkdir()
    rng = np.random.default_rng(5)
    Tr = make_transform(Rotation.from_euler("zyx", [-np.pi / 2, 0, -np.pi / 2]).as_matrix() @
                        Rotation.from_euler("z", 0.01).as_matrix(), [0.03, -0.08, -0.27])
    calib = "".join(f"P{k}: " + " ".join(["0.0"] * 12) + "\n" for k in range(4))
    (seq / "calib.txt").write_text(calib + "Tr: " + " ".join(f"{v:.12e}" for v in Tr[:3].reshape(-1)) + "\n")
    pos = _kitti_positions()
    poses = []
    for k, c in enumerate(pos):
        P = make_transform(Rotation.from_euler("y", 0.02 * k).as_matrix(), c)  # camera -> world
        poses.append(P)
    np.savetxt(root / "poses" / "08.txt", np.array([P[:3].reshape(-1) for P in poses]), fmt="%.12e")
    world = np.c_[rng.uniform(-20, 20, 300), rng.uniform(-3, 3, 300), rng.uniform(-10, 45, 300)]
    for k, P in enumerate(poses):
        velo = transform_points(inverse_transform(P @ Tr), world)
        scan = np.c_[velo, rng.uniform(0, 1, len(velo))].astype(np.float32)
        scan.tofile(seq / "velodyne" / f"{k:06d}.bin")
    return root


def test_kitti_pair_rule_and_ground_truth(kitti_root):
    assert select_pairs(_kitti_positions(), range(111)) == [(0, 14), (15, 58), (59, 102)]
    ds = KittiPairs(kitti_root, split="test", sequences=[8], voxel_size=None)
    assert ds.pairs == [(8, 0, 14), (8, 59, 102)]  # (8, 15, 58) dropped
    assert KittiPairs(kitti_root, sequences=[8], drop=()).pairs == [(8, 0, 14), (8, 15, 58), (8, 59, 102)]
    for p in ds:
        # same world points in every scan: T maps source rows onto target rows (float32 files)
        np.testing.assert_allclose(transform_points(p.transform, p.source.points), p.target.points, atol=1e-4)
    p = KittiPairs(kitti_root, sequences=[8], voxel_size=None, icp_refine=True)[0]
    np.testing.assert_allclose(p.transform, p.meta["odometry_transform"], atol=1e-3)
    v = KittiPairs(kitti_root, sequences=[8])[0]
    assert len(v.source) <= 300 and np.array_equal(v.source.sensor, np.zeros(3))
    with pytest.raises(InputError):
        KittiPairs(kitti_root, split="test")  # sequences 09 and 10 are missing
