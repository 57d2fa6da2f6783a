"""``riga benchmark --suite lidar``: the posed-sequence reader, the moved pairs, the scoring and
the suite end to end on a small synthetic posed sequence; one real BALM pair when the data is there."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from riga.cli import main
from riga.data.lidar_sequence import PosedLidarSequence, gap_pairs, moved_pair, read_lidar_poses, scan_motion
from riga.errors import InputError
from riga.evaluation.lidar_suite import LidarResult, lidar_tables, run_lidar_pairs, summarize_lidar
from riga.evaluation.methods import Method, MethodOutput
from riga.geometry.se3 import inverse_transform, make_transform, transform_points

N_SCANS = 6


def _hall(rng: np.random.Generator) -> np.ndarray:
    """(M, 3) world points of a 20 × 12 × 6 m hall: floor, ceiling, four walls and a few boxes."""
    def plane(n, lo, hi, axis, value):
        p = rng.uniform(lo, hi, size=(n, 3))
        p[:, axis] = value
        return p

    parts = [plane(3000, (0, 0, 0), (20, 12, 6), 2, 0.0), plane(2000, (0, 0, 0), (20, 12, 6), 2, 6.0),
             plane(1500, (0, 0, 0), (20, 12, 6), 1, 0.0), plane(1500, (0, 0, 0), (20, 12, 6), 1, 12.0),
             plane(800, (0, 0, 0), (20, 12, 6), 0, 0.0), plane(800, (0, 0, 0), (20, 12, 6), 0, 20.0)]
    for c, s in (((4, 3, 0), (1, 2, 1.5)), ((11, 8, 0), (2, 1, 2.5)), ((16, 4, 0), (1.5, 1.5, 1.0))):
        c, s = np.asarray(c, dtype=float), np.asarray(s, dtype=float)
        box = rng.uniform(0, 1, size=(600, 3)) * s + c
        face = rng.integers(0, 3, 600)
        box[np.arange(600), face] = c[face] + s[face] * rng.integers(0, 2, 600)
        parts.append(box)
    return np.concatenate(parts)


def _write_sequence(root, n=N_SCANS, lines=None):
    """A posed sequence of n scans: the sensor walks along the hall; each scan is the world points
    within 12 m of it, in its own frame (yaw turning a little). Returns (world points, poses)."""
    rng = np.random.default_rng(7)
    world = _hall(rng)
    (root / "scans").mkdir(parents=True)
    poses = []
    for k in range(n):
        a = np.radians(8.0 * k)
        R = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1.0]])
        P = make_transform(R, np.array([3.0 + 2.0 * k, 6.0, 1.5]))
        keep = np.linalg.norm(world - P[:3, 3], axis=1) < 12.0
        np.save(root / "scans" / f"{k:04d}.npy", transform_points(inverse_transform(P), world[keep]))
        poses.append(P)
    text = "# index timestamp T_world_lidar (row-major)\n"
    text += "".join(f"{k} {0.1 * k:.1f} " + " ".join(f"{v:.17g}" for v in P.ravel()) + "\n"
                    for k, P in enumerate(poses))
    (root / "poses_lidar_to_world.txt").write_text(text if lines is None else lines(text))
    return world, np.stack(poses)


@pytest.fixture(scope="module")
def sequence(tmp_path_factory):
    root = tmp_path_factory.mktemp("seq") / "hall"
    world, poses = _write_sequence(root)
    return root, world, poses


# --------------------------------------------------------------------------- the reader


def test_reader_returns_the_files_poses(sequence):
    root, _, poses = sequence
    seq = PosedLidarSequence.open(root)
    assert len(seq) == N_SCANS
    np.testing.assert_allclose(seq.poses, poses, atol=1e-12)
    np.testing.assert_allclose(seq.timestamps, 0.1 * np.arange(N_SCANS))
    assert seq.indices.tolist() == list(range(N_SCANS))
    # relative(i, j) maps scan i's frame into scan j's: the same world point lands on itself
    np.testing.assert_allclose(seq.relative(1, 3), np.linalg.inv(poses[3]) @ poses[1], atol=1e-12)


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace("\n1 0.1 ", "\n1 0.1 7 ", 1), "expected 'index timestamp' and 16 numbers"),
    (lambda t: t.replace("\n2 0.2 ", "\n2 0.2 x", 1), "not numbers"),
    (lambda t: "\n".join(t.splitlines()[:-1]) + "\n", "5 poses"),
    (lambda t: t.replace("\n0 0.0 1 ", "\n0 0.0 2 ", 1), "not a rigid transform"),
    (lambda t: "# nothing\n", "no poses"),
])
def test_reader_refuses_bad_pose_files(tmp_path, edit, message):
    _write_sequence(tmp_path / "s", lines=edit)
    with pytest.raises(InputError, match=message):
        PosedLidarSequence.open(tmp_path / "s")


def test_reader_refuses_missing_parts(tmp_path):
    with pytest.raises(InputError, match="no scans/ folder"):
        PosedLidarSequence.open(tmp_path)
    (tmp_path / "scans").mkdir()
    with pytest.raises(InputError, match="no readable scans"):
        PosedLidarSequence.open(tmp_path)
    with pytest.raises(InputError, match="not found"):
        read_lidar_poses(tmp_path / "poses_lidar_to_world.txt")


# --------------------------------------------------------------------------- motions and pairs


def test_scan_motion_is_seeded_rigid_and_bounded():
    A, B = scan_motion(0, 5), scan_motion(0, 5)
    np.testing.assert_array_equal(A, B)  # same (seed, scan): same motion in every pair
    assert not np.allclose(scan_motion(1, 5), A) and not np.allclose(scan_motion(0, 6), A)
    shifts = []
    for s in range(200):
        M = scan_motion(s, 3, max_shift=2.5)
        R = M[:3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        shifts.append(np.linalg.norm(M[:3, 3]))
    assert max(shifts) <= 2.5 and max(shifts) > 2.0  # uniform length in [0, 2.5]
    # rotations spread over SO(3): the rotation angles of 200 draws reach past 150°
    angles = [np.degrees(np.arccos(np.clip((np.trace(scan_motion(s, 3)[:3, :3]) - 1) / 2, -1, 1))) for s in range(200)]
    assert max(angles) > 150 and min(angles) < 60


def test_gap_pairs_spread_and_skip_impossible_gaps():
    pairs = gap_pairs(89, (2, 48, 89, 0), 3)
    assert [j - i for i, j in pairs] == [2, 2, 2, 48, 48, 48]
    assert pairs[0] == (0, 2) and pairs[2] == (86, 88) and pairs[5] == (40, 88)
    assert all(0 <= i < j <= 88 for i, j in pairs)
    assert gap_pairs(5, (4,), 3) == [(0, 4)]  # one start only: no duplicates


def test_moved_pair_truth_maps_the_same_world_points(sequence):
    root, world, poses = sequence
    seq = PosedLidarSequence.open(root)
    pair = moved_pair(seq, 1, 4, seed=3)
    assert pair.meta == dict(i=1, j=4, gap=3, seed=3, scene="hall")
    # world points seen by both scans: source row -> target row, the truth maps one onto the other
    ks = np.flatnonzero(np.linalg.norm(world - poses[1][:3, 3], axis=1) < 12.0)
    kt = np.flatnonzero(np.linalg.norm(world - poses[4][:3, 3], axis=1) < 12.0)
    common_pts, rs, rt = np.intersect1d(ks, kt, return_indices=True)
    assert len(common_pts) > 1000
    mapped = transform_points(pair.transform, pair.source.points[rs])
    np.testing.assert_allclose(mapped, pair.target.points[rt], atol=1e-9)
    # the motion moved each scan: its sensor is where its origin went
    np.testing.assert_allclose(pair.source.sensor, scan_motion(3, 1)[:3, 3])
    np.testing.assert_allclose(pair.target.sensor, scan_motion(3, 4)[:3, 3])
    with pytest.raises(InputError, match="two different numbers"):
        moved_pair(seq, 2, 2, seed=0)
    with pytest.raises(InputError, match="two different numbers"):
        moved_pair(seq, 0, N_SCANS, seed=0)


# --------------------------------------------------------------------------- scoring


class _Oracle(Method):
    """The truth, off by a fixed rotation about z of ``deg`` degrees and a shift of ``shift`` m."""

    def __init__(self, name, deg=0.0, shift=0.0):
        self.name = self.label = name
        self.deg, self.shift = deg, shift

    def run(self, pair):
        a = np.radians(self.deg)
        E = make_transform(np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1.0]]),
                           np.array([self.shift, 0.0, 0.0]))
        t0 = time.perf_counter()
        T = pair.transform @ E  # on the source side: RRE = deg, RTE = shift exactly
        return MethodOutput(T, np.zeros((0, 3)), np.zeros((0, 3)), 0.0, time.perf_counter() - t0,
                            extra={"stages": {"estimation_s": 0.25}})


def test_run_lidar_pairs_scores_normal_and_strict(sequence):
    root, _, _ = sequence
    seq = PosedLidarSequence.open(root)
    jobs = [moved_pair(seq, i, j, 0) for i, j in gap_pairs(len(seq), (1, 3), 2)]
    # truth: both rates; 3° off: normal only; 10° off: neither; 1 m off: normal only (RTE 1 m < 2 m)
    methods = [_Oracle("truth"), _Oracle("3deg", 3.0), _Oracle("10deg", 10.0), _Oracle("1m", 0.0, 1.0)]
    rs = run_lidar_pairs(jobs, methods, progress=False)
    assert len(rs) == len(jobs) * len(methods)
    by = {m.name: [r for r in rs if r.method == m.name] for m in methods}
    assert all(r.success and r.strict and r.rre < 1e-4 for r in by["truth"])
    assert all(r.success and not r.strict and r.rre == pytest.approx(3.0, abs=1e-6) for r in by["3deg"])
    assert not any(r.success for r in by["10deg"])
    assert all(r.success and not r.strict and r.rte == pytest.approx(1.0, abs=1e-6) for r in by["1m"])
    assert sorted({r.gap for r in rs}) == [1, 3]
    s = summarize_lidar(by["3deg"])
    assert (s["n"], s["success"], s["strict"], s["rr"], s["rr_strict"]) == (4, 4, 0, 1.0, 0.0)
    assert s["rre_median"] == pytest.approx(3.0, abs=1e-6)
    assert s["stages"] == {"estimation_s": 0.25}
    md, summary = lidar_tables(rs, methods)
    assert summary["2–12 apart"]["10deg"]["success"] == 0
    assert summary["3 apart"]["truth"]["n"] == 2
    assert "| 2–12 apart | 4 | 4/4 (strict 4)" in md


def test_summary_of_mixed_results():
    def r(gap, rre, rte):
        return LidarResult("m", f"p{gap}", 0, 0, gap, gap, rre, rte, rre < 5 and rte < 2, rre < 1.5 and rte < 0.6,
                           1.0, 0.5)

    s = summarize_lidar([r(2, 0.5, 0.1), r(2, 2.0, 0.1), r(30, 179.0, 0.3), r(30, 0.2, 7.0)])
    assert (s["success"], s["strict"]) == (2, 1)
    assert s["rre_median"] == pytest.approx(1.25) and s["rte_median"] == pytest.approx(0.1)
    assert np.isnan(summarize_lidar([r(30, 179.0, 0.3)])["rre_median"])


# --------------------------------------------------------------------------- the command


def test_benchmark_suite_lidar_end_to_end(sequence, tmp_path, capsys, monkeypatch):
    import riga.evaluation.lidar_methods as lm

    monkeypatch.setattr(lm, "kiss_matcher_available", lambda: False)  # the row that says it is missing
    root, _, _ = sequence
    rc = main(["benchmark", "--quiet", "--weights", "none", "--suite", "lidar", "--root", str(root),
               "--methods", "fpfh-sc2", "kiss-matcher", "--gaps", "1", "2", "9", "--per-gap", "2",
               "--motion-seeds", "0", "--max-shift", "2", "--no-warmup", "--out", str(tmp_path)])
    assert rc == 0
    md = (tmp_path / "lidar.md").read_text()
    assert "KISS-Matcher skipped" in md
    doc = json.loads((tmp_path / "lidar.json").read_text())
    assert doc["gaps"] == [1, 2, 9] and doc["max_shift"] == 2.0
    assert len(doc["pairs"]) == 4  # gap 9 does not fit 6 scans; kiss-matcher left out
    assert {p["method"] for p in doc["pairs"]} == {"fpfh-sc2"}
    # neighbouring scans of a structured hall: FPFH + SC² gets them under a 2 m / any-rotation motion
    near = [p for p in doc["pairs"] if p["gap"] == 1]
    assert all(p["success"] for p in near), [(p["rre"], p["rte"]) for p in near]


def test_benchmark_suite_lidar_refuses_bad_options(tmp_path, capsys):
    assert main(["benchmark", "--suite", "lidar", "--root", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    assert "no scans/ folder" in capsys.readouterr().err
    assert main(["benchmark", "--suite", "lidar", "--gaps", "0", "--out", str(tmp_path / "o")]) == 2
    assert main(["benchmark", "--suite", "real-scans", "--methods", "kiss-matcher", "--out", str(tmp_path / "o")]) == 2


# --------------------------------------------------------------------------- real data


def test_balm_sequence_reads_and_a_near_pair_registers(data_root):
    root = data_root / "lidar-indoor" / "balm-hall-89-posed"
    if not root.is_dir():
        pytest.skip(f"no BALM sequence under {data_root}")
    from riga.evaluation.lidar_suite import build_lidar_methods
    from riga.pipeline import Registrator

    seq = PosedLidarSequence.open(root)
    assert len(seq) == 89
    steps = np.linalg.norm(np.diff(seq.poses[:, :3, 3], axis=0), axis=1)
    assert 40 < steps.sum() < 110 and steps.max() < 5  # 74 m walked in small steps
    pair = moved_pair(seq, 10, 12, seed=0)
    assert 20_000 < len(pair.source.points) < 80_000
    reg = Registrator("outdoor", seed=0)
    (method,), _ = build_lidar_methods(["riga"], reg, 0.3, 0)
    (r,) = run_lidar_pairs([pair], [method], progress=False)
    assert r.success and r.rre < 1.5 and r.rte < 0.6, (r.rre, r.rte)
    assert {"network_s", "estimation_s"} <= set(r.stages)
