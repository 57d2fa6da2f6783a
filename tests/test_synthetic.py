"""Tests of the synthetic data generator (riga.data.synthetic). Small and fast."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial import cKDTree

from riga.data import synthetic as S
from riga.data.synthetic.cameras import _free
from riga.data.synthetic.primitives import _Builder, _box
from riga.data.pair import RegistrationPair
from riga.errors import DataGenerationError, InputError, RigaError
from riga.geometry.normals import estimate_normals, orient_normals
from riga.geometry.overlap import overlap_ratio
from riga.geometry.se3 import axis_angle_to_matrix, inverse_transform, make_transform, transform_points

SMALL = S.KINECT.scaled(0.25)  # 160 x 120, same field of view


@pytest.fixture(scope="module")
def room():
    return S.as_scene(S.make_room(np.random.default_rng(7)))


@pytest.fixture(scope="module")
def indoor_pair():
    return S.make_indoor_pair(11, overlap_range=(0.3, 1.0), n_views=4, resolution_scale=0.5)


def _wall_scene(z: float, tilt_deg: float = 0.0):
    """A large flat slab whose front face is at depth ``z``, tilted about the camera's y axis."""
    b = _Builder()
    R = axis_angle_to_matrix(np.array([0.0, 1.0, 0.0]), np.radians(tilt_deg))
    T = make_transform(R, [0.0, 0.0, z])
    _box(b, (-20, -20, 0.0), (20, 20, 0.1), T)
    return S.as_scene(b.mesh())


def _plane_residual(points: np.ndarray) -> float:
    c = points - points.mean(0)
    return float(np.sqrt(np.linalg.eigvalsh(c.T @ c / len(c))[0]))


def test_room_is_deterministic_and_has_free_space(room):
    a, b = S.make_room(3), S.make_room(3)
    assert np.array_equal(np.asarray(a.vertices), np.asarray(b.vertices))
    assert np.array_equal(np.asarray(a.triangles), np.asarray(b.triangles))
    assert not np.array_equal(np.asarray(a.vertices)[:50], np.asarray(S.make_room(4).vertices)[:50])
    pose, _ = S.random_camera_pose(room, 0)
    assert _free(room, pose[:3, 3], 0.3)[0]
    assert not _free(room, room.bounds[1] + 1.0, 0.0)[0]  # outside the room


def test_pair_determinism_by_seed():
    kw = dict(n_views=2, resolution_scale=0.25, n_candidates=6)
    p, q = S.make_indoor_pair(5, **kw), S.make_indoor_pair(5, **kw)
    assert np.array_equal(p.source.points, q.source.points)
    assert np.array_equal(p.target.points, q.target.points)
    assert np.array_equal(p.transform, q.transform)
    o1, o2 = S.make_object_pair(5), S.make_object_pair(5)
    assert np.array_equal(o1.source.points, o2.source.points) and np.array_equal(o1.transform, o2.transform)
    assert not np.array_equal(o1.source.points, S.make_object_pair(6).source.points)


def test_indoor_pair_overlap_and_ground_truth(indoor_pair):
    p = indoor_pair
    assert isinstance(p, RegistrationPair)
    assert 0.3 <= p.overlap <= 1.0
    assert p.overlap == pytest.approx(overlap_ratio(p.source.points, p.target.points, p.transform, S.OVERLAP_RADIUS), abs=1e-12)
    T = p.transform
    assert np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-9)
    assert np.allclose(T, inverse_transform(p.meta["pose_target"]) @ p.meta["pose_source"])
    moved = transform_points(T, p.source.points)
    d, _ = cKDTree(p.target.points).query(moved)
    near = d < 0.10
    assert near.mean() > 0.25
    assert np.median(d[near]) < 0.02
    # a wrong transform (5 degrees off) aligns much worse
    bad = make_transform(axis_angle_to_matrix(np.array([1.0, 1.0, 0.0]), np.radians(5.0)), [0, 0, 0]) @ T
    assert overlap_ratio(p.source.points, p.target.points, bad, S.OVERLAP_RADIUS) < 0.8 * p.overlap


def test_lomatch_pair_overlap_in_range():
    p = S.make_indoor_pair(2, overlap_range=(0.1, 0.3), n_views=2, resolution_scale=0.25)
    assert 0.1 <= p.overlap <= 0.3
    assert p.meta["benchmark"] == "3DLoMatch-like"


def test_fragments_voxelised_sensor_at_origin_and_normals_face_it(indoor_pair):
    for frag in (indoor_pair.source, indoor_pair.target):
        assert len(frag) <= 30000
        keys = np.floor(frag.points / 0.025).astype(np.int64)
        assert len(np.unique(keys, axis=0)) == len(frag)
        assert np.array_equal(frag.sensor, np.zeros(3))
        assert np.allclose(frag.extra["poses"][0], np.eye(4))
        true_n = frag.extra["true_normals"]
        assert np.mean(np.einsum("ij,ij->i", -frag.points, true_n) > 0) > 0.97
        n = orient_normals(frag.points, estimate_normals(frag.points, k=20), rule="sensor", sensor=frag.sensor)
        agree = np.einsum("ij,ij->i", n, true_n)
        assert np.mean(agree > 0) > 0.9
        assert np.median(agree) > 0.9


def test_fragment_is_capped_at_max_points():
    frag = S.make_fragment(_wall_scene(1.5), np.eye(4)[None], SMALL, S.DepthNoise.none(), 0, max_points=500)
    assert len(frag) == 500


def test_noise_std_grows_with_depth():
    nz = replace(S.DepthNoise.none(), axial_scale=1.0, correlation_px=0.0, quant_k=2.897e-3, round_mm=True)
    res = {}
    for z in (1.0, 3.0):
        s = S.scan(_wall_scene(z), np.eye(4), SMALL, nz, rng=0)
        assert len(s.points) == SMALL.width * SMALL.height
        res[z] = _plane_residual(s.points)
        expected = np.hypot(nz.sigma(z), nz.quant_k * z**2 / np.sqrt(12))
        assert 0.6 * expected < res[z] < 1.5 * expected
    assert res[3.0] > 4 * res[1.0]
    clean = S.scan(_wall_scene(2.0), np.eye(4), SMALL, S.DepthNoise.none(), rng=0)
    assert _plane_residual(clean.points) < 1e-5
    assert np.allclose(clean.points[:, 2], 2.0, atol=1e-5)


def test_grazing_angle_dropout_on_tilted_plane():
    nz = replace(S.DepthNoise.none(), grazing_start_deg=65.0, grazing_end_deg=85.0, blob_px=0.0)
    flat = S.scan(_wall_scene(2.0, 0.0), np.eye(4), SMALL, nz, rng=0)
    tilted = S.scan(_wall_scene(2.0, 78.0), np.eye(4), SMALL, nz, rng=0)
    tilted_clean = S.scan(_wall_scene(2.0, 78.0), np.eye(4), SMALL, S.DepthNoise.none(), rng=0)
    assert len(flat.points) == SMALL.width * SMALL.height
    kept = len(tilted.points) / len(tilted_clean.points)
    assert kept < 0.8
    assert np.degrees(np.arccos(tilted.cos_incidence)).max() < 85.0 + 1e-6


def test_kinect_noise_scan_basics(room):
    pose, _ = S.random_camera_pose(room, 1)
    s = S.scan(room, pose, SMALL, rng=0)
    valid = s.depth > 0
    assert 0.0 < 1 - valid.mean() < 0.5
    assert s.depth[valid].min() >= 0.4 and s.depth[valid].max() <= 4.5
    assert np.allclose(np.round(s.depth[valid] * 1000), s.depth[valid] * 1000)  # millimetres
    w = S.scan(room, pose, SMALL, rng=0, frame="world")
    assert np.allclose(w.points, transform_points(pose, s.points))
    assert np.allclose(w.sensor, pose[:3, 3])


def test_object_pairs_in_unit_sphere():
    m = S.make_object(0)
    assert np.linalg.norm(np.asarray(m.vertices), axis=1).max() == pytest.approx(1.0)
    for mode in ("crop", "scan"):
        p = S.make_object_pair(1, mode=mode, max_angle_deg=45.0)
        assert len(p.source) == len(p.target) == 768
        lim = 1.0 + 0.05 * np.sqrt(3) + 1e-9
        assert np.linalg.norm(p.source.points, axis=1).max() <= lim
        back = transform_points(inverse_transform(p.transform), p.target.points)
        assert np.linalg.norm(back, axis=1).max() <= lim
        assert p.source.sensor is not None and p.target.sensor is not None
        assert 0.0 < p.overlap <= 1.0
        angles = np.degrees(np.arccos(np.clip((np.trace(p.transform[:3, :3]) - 1) / 2, -1, 1)))
        assert angles <= 45.0 * np.sqrt(3) + 1e-6


def test_user_mesh_can_be_scanned(data_root, tmp_path):
    path = data_root / "objects" / "scanned-and-cad-models" / "teapot.obj"
    if not path.is_file():
        pytest.skip(f"{path} missing")
    mesh = S.load_mesh_file(path, normalize=True)
    assert np.linalg.norm(np.asarray(mesh.vertices), axis=1).max() == pytest.approx(1.0)
    pose = S.look_at_pose([0.0, -3.0, 0.5], [0.0, 0.0, 0.0])
    K = S.Intrinsics(150.0, 150.0, 79.5, 59.5, 160, 120)
    s = S.scan(mesh, pose, K, S.DepthNoise.none(min_depth=0.0), rng=0)
    assert len(s.points) > 500
    assert np.all(np.einsum("ij,ij->i", -s.points, s.normals) >= -1e-6)
    p = S.make_object_pair(0, mode="scan", mesh=mesh)
    assert len(p.source) == 768
    with pytest.raises(InputError):
        S.load_mesh_file(tmp_path / "missing.obj")
    odd = tmp_path / "x.xyz"
    odd.write_text("0 0 0\n")
    with pytest.raises(InputError, match="unsupported"):
        S.load_mesh_file(odd)
    bad = tmp_path / "bad.ply"
    bad.write_bytes(b"not a mesh at all")
    with pytest.raises(InputError):
        S.load_mesh_file(bad)


def test_glued_off_header(tmp_path):
    f = tmp_path / "tet.off"
    f.write_text("OFF4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n")
    m = S.load_mesh_file(f)
    assert len(m.triangles) == 4


def test_generation_failures_are_riga_errors(room):
    # the trainer skips pairs whose generation raises a RigaError (deterministically); a
    # bare RuntimeError from a boxed-in camera used to stop a training run
    assert issubclass(DataGenerationError, RigaError)
    with pytest.raises(DataGenerationError, match="trajectory"):
        S.random_trajectory(room, np.random.default_rng(0), 5, max_tries=0)
    with pytest.raises(DataGenerationError, match="overlap"):
        S.make_indoor_pair(3, room=room, overlap_range=(0.3, 1.0), n_views=2, resolution_scale=0.25, max_rounds=0)


def test_synthetic_pairs_lazy_and_indexable():
    ds = S.SyntheticPairs("object", n=5, seed=3, mode="crop")
    assert len(ds) == 5
    a, b = ds[2], ds[2]
    assert np.array_equal(a.source.points, b.source.points) and a.meta["index"] == 2
    assert not np.array_equal(ds[1].source.points, a.source.points)
    assert np.array_equal(ds[-1].source.points, ds[4].source.points)
    with pytest.raises(IndexError):
        ds[5]
    indoor = S.SyntheticPairs("indoor", n=2, seed=0, pairs_per_room=2, n_views=2, resolution_scale=0.25)
    p0 = indoor[0]
    assert 0.3 <= p0.overlap <= 1.0 and p0.meta["index"] == 0
    with pytest.raises(InputError):
        S.SyntheticPairs("outdoor", n=1)


def test_depth_statistics_sees_quantisation():
    nz = replace(S.DepthNoise.none(), quant_k=2.897e-3, round_mm=True)
    s = S.scan(_wall_scene(2.0, 30.0), np.eye(4), S.KINECT.scaled(0.5), nz, rng=0)
    st = S.depth_statistics(s.depth, S.KINECT.scaled(0.5))
    assert st["invalid_fraction"] < 0.05
    assert 2.5e-3 < st["quant_k"] < 3.3e-3
    assert set(st) >= {"invalid_at_edges", "invalid_off_edges", "plane_residual_mm", "quant_step_mm"}


def test_compare_with_real_runs(data_root):
    frames = data_root / "rgbd" / "redkitchen-kinect-frames"
    if not frames.is_dir():
        pytest.skip("no real Kinect frames")
    table = S.compare_with_real(frames, n_synthetic=1, max_frames=2)
    assert "invalid_fraction" in table and "plane resid" in table
