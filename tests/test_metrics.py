"""Metrics on hand-built cases, and .log/.info round trips."""

from __future__ import annotations

import math

import numpy as np
import pytest

from riga.errors import InputError
from riga.data.logio import (
    InfoRecord,
    LogRecord,
    detect_format,
    read_gt_overlap,
    read_info,
    read_log,
    write_info,
    write_log,
)
from riga.evaluation.metrics import (
    feature_match_recall,
    inlier_ratio,
    kitti_success,
    registration_success,
    relative_rotation_error,
    relative_translation_error,
    rmse_mean,
    rmse_rms,
    rotated_registration_success,
    rotation_to_quaternion,
    transformation_residual,
)
from riga.geometry.se3 import (
    transform_points,
    axis_angle_to_matrix,
    make_transform,
    quaternion_to_matrix,
    random_rotation,
)

RNG = np.random.default_rng(0)


def _random_T(rng=RNG):
    return make_transform(random_rotation(rng), rng.normal(size=3))


# ------------------------------------------------------------------ RRE / RTE


def test_identity_has_zero_errors():
    T = _random_T()
    pts = RNG.normal(size=(20, 3))
    assert relative_rotation_error(T[:3, :3], T[:3, :3]) == pytest.approx(0.0, abs=1e-6)
    assert relative_translation_error(T[:3, 3], T[:3, 3]) == 0.0
    assert rmse_rms(pts, T, T) == 0.0
    assert rmse_mean(pts, T, T) == 0.0
    assert transformation_residual(T, T, np.diag([5000.0] * 3 + [2e4] * 3)) == pytest.approx(0.0, abs=1e-20)


@pytest.mark.parametrize("deg", [30.0, 1.0, 179.0])
def test_rre_known_angle(deg):
    R_gt = random_rotation(RNG)
    dR = axis_angle_to_matrix(np.array([1.0, 2.0, -0.5]), math.radians(deg))
    assert relative_rotation_error(R_gt, R_gt @ dR) == pytest.approx(deg, abs=1e-9 if deg == 30 else 1e-6)
    assert relative_rotation_error(R_gt, dR @ R_gt) == pytest.approx(deg, abs=1e-6)


def test_rre_batched_and_clipped():
    Rs = np.stack([axis_angle_to_matrix(np.array([0, 0, 1.0]), math.radians(a)) for a in (0, 30, 90)])
    out = relative_rotation_error(np.broadcast_to(np.eye(3), Rs.shape), Rs)
    np.testing.assert_allclose(out, [0, 30, 90], atol=1e-6)
    # an argument slightly above 1 is clipped, not NaN
    assert relative_rotation_error(np.eye(3), np.eye(3) * (1 + 1e-9)) == 0.0


def test_rte_known_translation():
    assert relative_translation_error([1.0, 2.0, 3.0], [4.0, 6.0, 3.0]) == pytest.approx(5.0)
    # (3, 1) columns as in Predator
    assert relative_translation_error(np.zeros((3, 1)), np.array([[0.0], [0.0], [2.0]])) == 2.0
    np.testing.assert_allclose(relative_translation_error(np.zeros((2, 3)), np.eye(3)[:2] * 3), [3, 3])


# ------------------------------------------------------------------ RMSE


def test_rmse_rms_vs_mean_hand_computed():
    pts = np.array([[1.0, 0, 0], [3.0, 0, 0]])
    T_est = make_transform(axis_angle_to_matrix(np.array([0, 0, 1.0]), math.pi), np.zeros(3))
    # images (-1,0,0), (-3,0,0): distances 2 and 6
    assert rmse_rms(pts, np.eye(4), T_est) == pytest.approx(math.sqrt((4 + 36) / 2))
    assert rmse_mean(pts, np.eye(4), T_est) == pytest.approx(4.0)


def test_rotated_benchmark_rmse_against_direct_computation():
    pts = RNG.uniform(-1, 1, size=(500, 3))
    T_gt = _random_T()
    T_est = T_gt @ make_transform(axis_angle_to_matrix(RNG.normal(size=3), 0.05), RNG.normal(size=3) * 0.05)
    d = np.linalg.norm(pts @ T_est[:3, :3].T + T_est[:3, 3] - (pts @ T_gt[:3, :3].T + T_gt[:3, 3]), axis=1)
    assert rmse_rms(pts, T_gt, T_est) == pytest.approx(np.sqrt(np.mean(d**2)), rel=1e-12)
    assert rmse_mean(pts, T_gt, T_est) == pytest.approx(np.mean(d), rel=1e-12)
    assert rmse_mean(pts, T_gt, T_est) <= rmse_rms(pts, T_gt, T_est)
    assert rotated_registration_success(pts, T_gt, T_est) == (np.sqrt(np.mean(d**2)) < 0.2)
    assert rotated_registration_success(pts, T_gt, T_gt)
    off = T_gt.copy()
    off[:3, 3] += [0.2, 0, 0]  # every point moves 0.2 m: RMSE = 0.2
    assert not rotated_registration_success(pts, T_gt, off, threshold=0.1999)
    assert rotated_registration_success(pts, T_gt, off, threshold=0.2001)


def test_rmse_rejects_bad_shapes():
    with pytest.raises(InputError):
        rmse_rms(np.zeros((3, 2)), np.eye(4), np.eye(4))
    with pytest.raises(InputError):
        rmse_rms(np.zeros((3, 3)), np.eye(3), np.eye(4))


# ------------------------------------------------------------------ IR / FMR


def test_inlier_ratio_known_count():
    T = make_transform(axis_angle_to_matrix(np.array([0, 1.0, 0]), 0.7), [1.0, -2.0, 0.5])
    src = RNG.normal(size=(8, 3))
    tgt = transform_points(T, src)
    offsets = np.array([0.0, 0.05, 0.099, 0.101, 0.5, 0.0, 2.0, 0.09])
    dirs = RNG.normal(size=(8, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    tgt = tgt + offsets[:, None] * dirs
    assert inlier_ratio(src, tgt, T) == pytest.approx(5 / 8)
    assert inlier_ratio(src, tgt, T, threshold=1.0) == pytest.approx(7 / 8)
    assert inlier_ratio(np.zeros((0, 3)), np.zeros((0, 3)), T) == 0.0
    with pytest.raises(InputError):
        inlier_ratio(src, tgt[:3], T)


def test_fmr_inclusive_exclusive():
    irs = [0.05, 0.06, 0.01, 0.2]
    assert feature_match_recall(irs) == 0.5  # IR > 0.05 (paper / Predator)
    assert feature_match_recall(irs, inclusive=True) == 0.75  # IR >= 0.05 (GeoTransformer)
    assert feature_match_recall([]) == 0.0


# ------------------------------------------------------------------ 3DMatch residual


def test_quaternion_w_nonnegative_and_roundtrip():
    for _ in range(20):
        R = random_rotation(RNG)
        q = rotation_to_quaternion(R)
        assert q[0] >= 0
        assert np.linalg.norm(q) == pytest.approx(1.0)
        np.testing.assert_allclose(quaternion_to_matrix(q), R, atol=1e-12)


def test_residual_pure_translation_identity_info():
    delta = np.array([0.03, -0.04, 0.12])
    T_gt = _random_T()
    T_est = T_gt.copy()
    T_est[:3, 3] += delta  # E = T_gt^-1 T_est = [I, R^T delta]; |R^T delta| = |delta|
    expected = 0.03**2 + 0.04**2 + 0.12**2  # = 0.0169
    assert transformation_residual(T_gt, T_est, np.eye(6)) == pytest.approx(expected, rel=1e-9)
    assert transformation_residual(T_gt, T_est, 5000 * np.eye(6)) == pytest.approx(expected, rel=1e-9)
    assert transformation_residual(np.eye(4), make_transform(np.eye(3), delta), np.eye(6)) == pytest.approx(0.0169)


def test_residual_direction_is_inv_gt_times_est():
    # T_gt = 90 deg about z; T_est = T_gt with its translation shifted by delta = (0.1, 0, 0).
    # E = T_gt^-1 T_est has t_E = R^T delta = (0, -0.1, 0); with Info = diag(1, 4, 9, 1, 1, 1)
    # the error is 4 * 0.01 = 0.04 (T_est T_gt^-1 would give 1 * 0.01).
    T_gt = make_transform(axis_angle_to_matrix(np.array([0, 0, 1.0]), math.pi / 2), [1.0, 2.0, 3.0])
    T_est = T_gt.copy()
    T_est[:3, 3] += [0.1, 0.0, 0.0]
    info = np.diag([1.0, 4.0, 9.0, 1.0, 1.0, 1.0])
    assert transformation_residual(T_gt, T_est, info) == pytest.approx(0.04, rel=1e-9)


@pytest.mark.parametrize("deg,half", [(10.0, 5.0), (350.0, 5.0), (-20.0, 10.0)])
def test_residual_pure_rotation(deg, half):
    # q_E = (cos(a/2), ±sin(a/2), 0, 0) with w >= 0 -> error = sin^2(a/2)
    R = axis_angle_to_matrix(np.array([1.0, 0, 0]), math.radians(deg))
    err = transformation_residual(np.eye(4), make_transform(R, np.zeros(3)), np.eye(6))
    assert err == pytest.approx(math.sin(math.radians(half)) ** 2, rel=1e-9)


def test_residual_zero_info_is_nan_and_fails():
    err = transformation_residual(np.eye(4), np.eye(4), np.zeros((6, 6)))
    assert math.isnan(err)
    assert not registration_success(err) and not registration_success(err, inclusive=False)


def test_registration_success_boundary():
    assert registration_success(0.2**2)  # <= (Predator, official)
    assert not registration_success(0.2**2, inclusive=False)  # < (GeoTransformer)
    assert registration_success(0.039) and not registration_success(0.041)


def test_kitti_success():
    assert kitti_success(4.99, 1.99)
    assert not kitti_success(5.0, 0.1)
    assert not kitti_success(0.1, 2.0)


# ------------------------------------------------------------------ log / info I/O


def test_log_info_roundtrip_synthetic(tmp_path):
    recs = [LogRecord(0, 2, 5, _random_T()), LogRecord(1, 4, 5, np.eye(4))]
    infos = [InfoRecord(0, 2, 5, RNG.normal(size=(6, 6)) * 1e3), InfoRecord(1, 4, 5, np.zeros((6, 6)))]
    for fmt in ("3dmatch", "predator"):
        p, q = tmp_path / f"a_{fmt}.log", tmp_path / f"a_{fmt}.info"
        write_log(p, recs, fmt)
        write_info(q, infos, fmt)
        assert detect_format(p) == fmt
        back, iback = read_log(p), read_info(q)
        assert [(r.i, r.j, r.n) for r in back] == [(0, 2, 5), (1, 4, 5)]
        tol = 1e-8 if fmt == "3dmatch" else 1e-9
        for a, b in zip(recs, back):
            np.testing.assert_allclose(b.matrix, a.matrix, rtol=tol, atol=1e-12)
        for a, b in zip(infos, iback):
            np.testing.assert_allclose(b.info, a.info, rtol=tol, atol=1e-9)
        # a second write of what was read is byte-identical
        write_log(tmp_path / "b.log", back, fmt)
        assert (tmp_path / "b.log").read_bytes() == p.read_bytes()
    assert (tmp_path / "a_3dmatch.log").read_text().splitlines()[0] == "0\t 2\t 5\t"
    assert (tmp_path / "a_predator.log").read_text().splitlines()[0] == "0\t2\t5"


def test_real_files_roundtrip_byte_exact(data_root, tmp_path):
    d = data_root / "3dmatch"
    scene = "sun3d-hotel_umd-maryland_hotel3"
    files = [
        d / "benchmarks/3DMatch" / scene / "gt.log",
        d / "benchmarks/3DMatch" / scene / "gt.info",
        d / "benchmarks/3DLoMatch" / scene / "gt.log",
        d / "benchmarks/3DLoMatch" / scene / "gt.info",
        d / "reference-results/cofinet/3DMatch/5000" / scene / "est.log",
    ]
    for f in files:
        fmt = detect_format(f)
        out = tmp_path / f.name
        if f.suffix == ".info":
            write_info(out, read_info(f), fmt)
        else:
            write_log(out, read_log(f), fmt)
        assert out.read_bytes() == f.read_bytes(), f
    recs = read_log(files[0])
    assert (recs[0].i, recs[0].j, recs[0].n) == (0, 1, 37) and recs[0].matrix.shape == (4, 4)
    ov = read_gt_overlap(d / "benchmarks/3DMatch" / scene / "gt_overlap.log")
    assert ov and 0 <= ov[0].overlap <= 1


def test_log_errors(tmp_path):
    with pytest.raises(InputError, match="not found"):
        read_log(tmp_path / "nope.log")
    bad = tmp_path / "bad.log"
    bad.write_text("0\t1\t3\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0\n")
    with pytest.raises(InputError, match="line 5"):
        read_log(bad)
    bad.write_text("0\t1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n")
    with pytest.raises(InputError, match="header"):
        read_log(bad)
    bad.write_text("0\t1\t3\n1 0 0 0\n0 1 0 0\n")
    with pytest.raises(InputError, match="whole number"):
        read_log(bad)
    bad.write_text("0 1 3\n" + "1 0 0 0\n" * 4)
    with pytest.raises(InputError):
        read_info(bad)
    with pytest.raises(InputError):
        write_log(tmp_path / "x.log", [LogRecord(0, 1, 2, np.eye(3))])
