"""``riga benchmark``: suites end to end on tiny runs, the sampling rule, the aggregation."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from riga.cli import main
from riga.data.pair import RegistrationPair
from riga.evaluation.methods import MethodOutput
from riga.evaluation.scoring import (
    GtInfo,
    PairResult,
    frame_motions,
    sample_by_confidence,
    score_pair,
    summarize,
    summarize_samples,
)
from riga.data.logio import InfoRecord, LogRecord, write_info, write_log
from riga.geometry.cloud import PointCloud
from riga.geometry.se3 import inverse_transform, make_transform, transform_points

JSON_KEYS = {"suite", "seed", "config_name", "config", "weights", "weights_sha256", "versions", "machine",
             "pairs", "summary"}


def _check_markdown(path):
    text = path.read_text()
    lines = text.splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith("| "))
    header, sep = lines[k], lines[k + 1]
    assert sep.startswith("|") and set(sep.replace("|", "").replace(":", "")) == {"-"}
    assert header.count("|") == sep.count("|")
    assert lines[k + 2].count("|") == header.count("|")  # at least one data row
    return text


def _check_json(path, suite):
    doc = json.loads(path.read_text())
    assert JSON_KEYS <= set(doc), JSON_KEYS - set(doc)
    assert doc["suite"] == suite
    assert {"riga", "torch", "open3d", "numpy"} <= set(doc["versions"])
    assert doc["pairs"] and {"method", "ir", "rre", "rte", "rmse", "success", "description_s"} <= set(doc["pairs"][0])
    return doc


def _run(args, capsys):
    rc = main(["benchmark", "--quiet", "--weights", "none", *args])
    out = capsys.readouterr().out
    assert rc == 0
    return out


# --------------------------------------------------------------------------- end to end


@pytest.fixture(scope="module")
def real_scans(tmp_path_factory, data_root):
    out = tmp_path_factory.mktemp("bench")
    rc = main(["benchmark", "--suite", "real-scans", "--limit", "2", "--motions", "1", "--weights", "none",
               "--samples", "1000", "100", "--out", str(out), "--quiet", "--data-root", str(data_root)])
    assert rc == 0
    return out


@pytest.mark.slow
def test_real_scans_outputs(real_scans):
    text = _check_markdown(real_scans / "real-scans.md")
    for word in ("3DMatch", "3DLoMatch", "original", "rotated", "RIGA + RANSAC", "RIGA + LGR", "RIGA + SVD",
                 "RIGA + SC² + ICP", "FPFH + RANSAC", "FPFH + RANSAC + ICP", "FPFH + SC²", "ICP"):
        assert word in text, word
    assert "| 1000 | 100 |" in text  # the #samples table
    doc = _check_json(real_scans / "real-scans.json", "real-scans")
    assert doc["config_name"] == "indoor" and doc["weights"] is None
    assert len(doc["pairs"]) == 2 * 2 * 8  # 2 gt pairs x (original, rotated) x 8 methods
    assert doc["method_labels"]["riga-ransac"] == "RIGA + RANSAC + ICP + FPFH 2nd pose"  # the tables' labels, for pooled_rr
    assert doc["method_labels"]["fpfh-ransac-icp"] == "FPFH + RANSAC + ICP"
    riga = [p for p in doc["pairs"] if p["method"] == "riga-ransac"]
    assert all(set(p["samples"]) == {"1000", "100"} for p in riga)
    # every RIGA estimator runs its own second pose on the one shared description (the record
    # exists, estimated or skipped by its own inlier count); untrained weights trigger it somewhere
    records = [p["choice"] for p in doc["pairs"] if p["method"].startswith("riga-")]
    assert len(records) == 2 * 2 * 4 and all("estimated" in r for r in records)
    assert any(r["estimated"] for r in records)
    assert all(p["samples"]["100"]["n"] == min(100, p["num_correspondences"]) for p in riga)
    # every RIGA row has its own pose judged beside the pipeline's (the same pose where no second
    # pose was estimated, or where RIGA's was kept) and the table that sums them up
    rows = [p for p in doc["pairs"] if p["method"].startswith("riga-")]
    assert all(p["own"] and p["oracle_success"] is not None for p in rows)
    for p in rows:
        if not p["choice"]["estimated"] or not p["choice"]["chosen"]:
            assert p["own"]["rmse"] == pytest.approx(p["rmse"], abs=1e-12) and p["own"]["success"] == p["success"]
            assert not p["fpfh_kept"]
        assert p["oracle_success"] >= max(p["success"], p["own"]["success"])
    assert all(not p["own"] and p["oracle_success"] is None for p in doc["pairs"] if not p["method"].startswith("riga-"))
    assert "## RIGA's own pose beside the pipeline's" in text and "RR oracle (%)" in text
    assert len(doc["own_pose"]) == 4 * 2 * 2 and {r["method"] for r in doc["own_pose"]} == {
        "riga-ransac", "riga-lgr", "riga-svd", "riga-sc2"}
    for r in doc["own_pose"]:
        mine = [p for p in rows if (p["method"], p["benchmark"], p["variant"]) == (r["method"], r["benchmark"], r["variant"])]
        assert r["n"] == len(mine) and r["fpfh_kept"] == sum(p["fpfh_kept"] for p in mine)
        assert r["second_pose_estimated"] == sum(p["choice"]["estimated"] for p in mine)
    fpfh = [p for p in doc["pairs"] if p["method"] == "fpfh-ransac" and p["benchmark"] == "3DMatch"
            and p["variant"] == "original"]
    assert fpfh and fpfh[0]["success"] and fpfh[0]["success_info"]  # the baseline aligns the easy pair
    assert fpfh[0]["rre"] < 5 and fpfh[0]["residual_info"] < 0.04
    # the same FPFH + RANSAC estimate, refined by the RIGA preset's coarse-to-fine ICP
    fpfh_icp = [p for p in doc["pairs"] if p["method"] == "fpfh-ransac-icp" and p["pair"] == fpfh[0]["pair"]
                and p["variant"] == "original"]
    assert fpfh_icp and fpfh_icp[0]["num_correspondences"] == fpfh[0]["num_correspondences"]
    assert fpfh_icp[0]["success"] and fpfh_icp[0]["rmse"] < 0.1 and fpfh_icp[0]["rre"] < 5
    # FPFH + SC² on the most distinctive of those feature matches aligns the easy pair too
    fpfh_sc2 = [p for p in doc["pairs"] if p["method"] == "fpfh-sc2" and p["pair"] == fpfh[0]["pair"]
                and p["variant"] == "original"]
    assert fpfh_sc2 and fpfh_sc2[0]["num_correspondences"] == min(2500, fpfh[0]["num_correspondences"])
    assert fpfh_sc2[0]["success"] and fpfh_sc2[0]["rre"] < 5
    assert set(doc["samples"]["summary"]) == {"3DMatch/original", "3DMatch/rotated", "3DLoMatch/original",
                                              "3DLoMatch/rotated"}


@pytest.mark.slow  # shares the real_scans benchmark run (~2.5 min here) with test_real_scans_outputs
def test_real_scans_png(real_scans):
    import matplotlib.image as mpimg

    img = mpimg.imread(real_scans / "ir_vs_samples.png")
    assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100
    assert float(img[..., :3].std()) > 0.01  # not blank


@pytest.mark.slow
def test_objects_suite(tmp_path, data_root, capsys):
    out = _run(["--suite", "objects", "--limit", "1", "--pairs-per-mesh", "1", "--out", str(tmp_path),
                "--data-root", str(data_root), "--methods", "riga-ransac", "riga-lgr", "fpfh-ransac", "icp"],
               capsys)
    assert "RMSE (rms)" in out
    text = _check_markdown(tmp_path / "objects.md")
    for word in ("[0, 45°]", "[0, 180°]", "noise", "unseen"):
        assert word in text
    doc = _check_json(tmp_path / "objects.json", "objects")
    assert doc["config_name"] == "object" and doc["rmse_kind"] == "rms"
    assert len(doc["pairs"]) == 4 * 4  # 4 settings x 1 mesh x 4 methods
    assert {(s["setting"], s["rotation"]) for s in doc["summary"]} == {
        ("unseen (no noise)", "[0, 45°]"), ("unseen (no noise)", "[0, 180°]"), ("noise", "[0, 45°]"),
        ("noise", "[0, 180°]")}


@pytest.mark.slow
def test_runtime_suite(tmp_path, data_root, capsys):
    _run(["--suite", "runtime", "--limit", "1", "--no-warmup", "--out", str(tmp_path), "--data-root",
          str(data_root), "--methods", "riga-ransac", "fpfh-ransac", "icp", "--json"], capsys)
    text = _check_markdown(tmp_path / "runtime.md")
    assert "Total / FPFH+RANSAC" in text and "Machine:" in text
    doc = _check_json(tmp_path / "runtime.json", "runtime")
    by = {s["method"]: s for s in doc["summary"]}
    assert set(by) == {"riga-ransac", "fpfh-ransac", "icp"}
    # the summary and the table come from the measured per-pair seconds
    for name, s in by.items():
        rows = [p for p in doc["pairs"] if p["method"] == name]
        assert s["pairs"] == len(rows) == 1
        assert s["description_s"] == pytest.approx(rows[0]["description_s"]) and s["description_s"] > 0
        assert s["registration_s"] == pytest.approx(rows[0]["registration_s"]) and s["registration_s"] >= 0
    riga_ratio = by["riga-ransac"]["total_s"] / by["fpfh-ransac"]["total_s"]
    assert by["riga-ransac"]["total_ratio_to_fpfh_ransac"] == pytest.approx(riga_ratio)
    assert f"| {riga_ratio:.2f}×" in text


def _room(rng, n=1500):
    k = n // 3
    floor = np.c_[rng.uniform(0, 3, k), rng.uniform(0, 3, k), np.zeros(k)]
    wall1 = np.c_[np.zeros(k), rng.uniform(0, 3, k), rng.uniform(0, 2, k)]
    wall2 = np.c_[rng.uniform(0, 3, n - 2 * k), np.zeros(n - 2 * k), rng.uniform(0, 2, n - 2 * k)]
    return np.vstack([floor, wall1, wall2])


@pytest.fixture(scope="module")
def tiny_3dmatch(tmp_path_factory):
    """Predator layout (GeoTransformer metadata) + benchmarks/3DMatch/<scene>/gt.log, gt.info."""
    root = tmp_path_factory.mktemp("3dm")
    scene = root / "indoor" / "test" / "room"
    scene.mkdir(parents=True)
    rng = np.random.default_rng(1)
    world = _room(rng)
    poses = {0: np.eye(4), 2: make_transform(Rotation.from_euler("z", 0.3).as_matrix(), [0.2, -0.1, 0.05])}
    for k, P in poses.items():
        torch.save(transform_points(inverse_transform(P), world), scene / f"cloud_bin_{k}.pth",
                   _use_new_zipfile_serialization=False)
    T = inverse_transform(poses[0]) @ poses[2]  # fragment 2 -> fragment 0
    meta = [{"overlap": 1.0, "pcd0": "test/room/cloud_bin_0.pth", "pcd1": "test/room/cloud_bin_2.pth",
             "rotation": T[:3, :3].copy(), "translation": T[:3, 3].copy(), "scene_name": "room",
             "frag_id0": 0, "frag_id1": 2}]
    (root / "metadata").mkdir()
    with open(root / "metadata" / "3DMatch.pkl", "wb") as f:
        pickle.dump(meta, f)
    gt = root / "benchmarks" / "3DMatch" / "room"
    gt.mkdir(parents=True)
    write_log(gt / "gt.log", [LogRecord(0, 2, 3, T)])
    info = np.eye(6) * len(world)
    write_info(gt / "gt.info", [InfoRecord(0, 2, 3, info)])
    return root


@pytest.mark.parametrize("rotated", [False, True])
def test_threedmatch_suite_tiny_layout(tiny_3dmatch, tmp_path, capsys, rotated):
    args = ["--suite", "threedmatch", "--root", str(tiny_3dmatch), "--benchmark", "3DMatch", "--out",
            str(tmp_path), "--methods", "riga-svd", "icp", "--samples"]
    # no #samples sweep: '--samples' alone, or '--samples none'
    _run(args + (["none", "--rotated"] if rotated else []), capsys)
    _check_markdown(tmp_path / "threedmatch.md")
    doc = _check_json(tmp_path / "threedmatch.json", "threedmatch")
    assert doc["gt_dir"] and len(doc["pairs"]) == 2
    assert all(not p.get("samples") for p in doc["pairs"])
    icp = next(p for p in doc["pairs"] if p["method"] == "icp")
    assert icp["variant"] == ("rotated" if rotated else "original")
    assert icp["residual_info"] is not None  # the pair was found in gt.log
    if not rotated:  # a 17° turn of identical clouds: ICP from the identity gets it
        assert icp["success"] and icp["success_info"]


@pytest.fixture(scope="module")
def tiny_kitti(tmp_path_factory):
    root = tmp_path_factory.mktemp("kitti")
    seq = root / "sequences" / "08"
    (seq / "velodyne").mkdir(parents=True)
    (root / "poses").mkdir()
    rng = np.random.default_rng(2)
    Tr = make_transform(Rotation.from_euler("zyx", [-np.pi / 2, 0, -np.pi / 2]).as_matrix(), [0.0, -0.08, -0.27])
    (seq / "calib.txt").write_text("Tr: " + " ".join(f"{v:.12e}" for v in Tr[:3].reshape(-1)) + "\n")
    n = 14
    poses = [make_transform(np.eye(3), [0, 0, 0.8 * k]) for k in range(n)]  # 10 m after 13 frames
    np.savetxt(root / "poses" / "08.txt", np.array([P[:3].reshape(-1) for P in poses]), fmt="%.12e")
    # a street: ground and two facades, 0.3 m voxels keep ~1-2 thousand points
    m = 1800
    ground = np.c_[rng.uniform(-8, 8, m), np.full(m, 1.7), rng.uniform(-10, 30, m)]
    left = np.c_[np.full(m, -8.0), rng.uniform(-4, 1.7, m), rng.uniform(-10, 30, m)]
    right = np.c_[np.full(m, 8.0) + 0.5 * np.sin(rng.uniform(-10, 30, m)), rng.uniform(-4, 1.7, m),
                  rng.uniform(-10, 30, m)]
    world = np.vstack([ground, left, right])  # camera frame of frame 0 (y down, z forward)
    for k, P in enumerate(poses):
        velo = transform_points(inverse_transform(P @ Tr), world)
        np.c_[velo, np.zeros(len(velo))].astype(np.float32).tofile(seq / "velodyne" / f"{k:06d}.bin")
    return root


def test_kitti_suite_tiny_layout(tiny_kitti, tmp_path, capsys):
    _run(["--suite", "kitti", "--root", str(tiny_kitti), "--sequences", "8", "--out", str(tmp_path),
          "--methods", "riga-svd", "icp"], capsys)
    text = _check_markdown(tmp_path / "kitti.md")
    assert "KITTI" in text and "RRE < 5°" in text
    doc = _check_json(tmp_path / "kitti.json", "kitti")
    assert {p["method"] for p in doc["pairs"]} == {"riga-svd", "icp"}
    assert all(p["pair"].startswith("kitti/08/") for p in doc["pairs"])


def test_bad_arguments_exit_2(tmp_path, capsys):
    assert main(["benchmark", "--suite", "ablations", "--out", str(tmp_path), "--quiet"]) == 2
    assert "--checkpoints" in capsys.readouterr().err
    assert main(["benchmark", "--suite", "threedmatch", "--out", str(tmp_path), "--quiet"]) == 2
    assert main(["benchmark", "--limit", "0", "--out", str(tmp_path), "--quiet"]) == 2


# --------------------------------------------------------------------------- units


def test_sample_by_confidence_without_replacement():
    rng = np.random.default_rng(0)
    conf = np.array([0.9, 0.05, 0.5, 0.0, 0.3, 0.01, 0.7])
    for n in (0, 1, 3, 6):
        idx = sample_by_confidence(conf, n, rng)
        assert len(idx) == n and len(np.unique(idx)) == n
        assert np.all((idx >= 0) & (idx < len(conf)))
    np.testing.assert_array_equal(sample_by_confidence(conf, 7, rng), np.arange(7))  # all when fewer
    np.testing.assert_array_equal(sample_by_confidence(conf, 50, rng), np.arange(7))
    # the zero-confidence one only when everything positive is taken
    assert 3 not in sample_by_confidence(conf, 6, rng)
    assert 3 in sample_by_confidence(conf, 7, rng)
    # probability ∝ confidence: first draw frequencies
    counts = np.zeros(len(conf))
    for k in range(4000):
        counts[sample_by_confidence(conf, 1, np.random.default_rng(k))[0]] += 1
    np.testing.assert_allclose(counts / counts.sum(), conf / conf.sum(), atol=0.03)
    # a 2-sample draw matches sequential sampling without replacement
    w = np.array([3.0, 1.0, 1.0])
    pairs = {}
    for k in range(6000):
        key = tuple(sample_by_confidence(w, 2, np.random.default_rng(k)))
        pairs[key] = pairs.get(key, 0) + 1
    # P({1,2}) = P(1 then 2) + P(2 then 1) = 1/5·1/4 · 2 = 0.1
    assert abs(pairs.get((1, 2), 0) / 6000 - 0.1) < 0.02
    with pytest.raises(Exception):
        sample_by_confidence(conf, -1, rng)


def _r(method, scene, bench, ir, success, rre=1.0, rte=0.1, info=None, samples=None):
    return PairResult(method=method, pair=f"{scene}/{ir}", scene=scene, benchmark=bench, variant="original",
                      num_correspondences=100, ir=ir, rre=rre, rte=rte, rmse=0.1 if success else 1.0,
                      success=success, description_s=1.0, registration_s=0.5, success_info=info,
                      samples=samples or {})


def test_summarize_per_scene_then_mean():
    rs = [
        _r("m", "a", "3DMatch", 0.5, True, rre=1.0, rte=0.10, info=True),
        _r("m", "a", "3DMatch", 0.01, False, rre=90.0, rte=2.0, info=False),
        _r("m", "a", "3DMatch", 0.3, True, rre=3.0, rte=0.30, info=None),
        _r("m", "b", "3DMatch", 0.2, True, rre=2.0, rte=0.05, info=True),
    ]
    s = summarize(rs)
    assert s["n"] == 4
    assert s["ir"] == pytest.approx(((0.5 + 0.01 + 0.3) / 3 + 0.2) / 2)
    assert s["fmr"] == pytest.approx((2 / 3 + 1) / 2)
    assert s["rr"] == pytest.approx((2 / 3 + 1) / 2)
    assert s["rr_info"] == pytest.approx((1 / 2 + 1) / 2) and s["n_info"] == 3
    assert s["rre_median"] == pytest.approx((2.0 + 2.0) / 2)  # scene a: median(1, 3) = 2
    assert s["rte_median"] == pytest.approx((0.2 + 0.05) / 2)
    assert s["rre_mean"] == pytest.approx((1 + 90 + 3 + 2) / 4)
    assert s["total_s"] == pytest.approx(1.5)
    e = summarize([])
    assert e["n"] == 0 and np.isnan(e["ir"])
    samp = summarize_samples([
        _r("m", "a", "3DMatch", 0.5, True, samples={250: {"n": 250, "ir": 0.6, "success": True, "rmse": 0.1}}),
        _r("m", "b", "3DMatch", 0.5, True, samples={250: {"n": 100, "ir": 0.02, "success": False, "rmse": 1}}),
    ], [250, 500])
    assert set(samp) == {250}
    assert samp[250]["ir"] == pytest.approx(0.31) and samp[250]["fmr"] == pytest.approx(0.5)
    assert samp[250]["rr"] == pytest.approx(0.5) and samp[250]["mean_samples"] == pytest.approx(175)


def test_score_pair_maps_moved_estimate_back():
    rng = np.random.default_rng(4)
    pts = rng.uniform(-1, 1, (200, 3))
    T = make_transform(Rotation.from_euler("xyz", [0.1, 0.2, 0.3]).as_matrix(), [0.1, 0.0, 0.2])
    A = make_transform(Rotation.random(random_state=1).as_matrix(), [0.5, 0.1, -0.2])
    B = make_transform(Rotation.random(random_state=2).as_matrix(), [-0.3, 0.2, 0.4])
    Tm = B @ T @ inverse_transform(A)
    pair = RegistrationPair(PointCloud(transform_points(A, pts)), PointCloud(transform_points(Tm @ A, pts)), Tm,
                            name="p", meta={"scene": "s", "A": A, "B": B})
    np.testing.assert_allclose(frame_motions(pair)[0], A)
    src = pair.source.points[:50]
    out = MethodOutput(Tm, src, transform_points(Tm, src), 0.2, 0.1)
    r = score_pair(pair, out, method="x", benchmark="3DMatch", variant="rotated", gt=GtInfo(T, np.eye(6) * 100))
    assert r.ir == 1.0 and r.success and r.rre < 1e-4 and r.rmse < 1e-9
    assert r.residual_info == pytest.approx(0.0, abs=1e-12) and r.success_info
    bad = MethodOutput(np.eye(4), src, src, 0.2, 0.1)
    r2 = score_pair(pair, bad, method="x", benchmark="3DMatch", variant="rotated", gt=GtInfo(T, np.eye(6) * 100))
    assert not r2.success and not r2.success_info and r2.ir < 1.0


def _moved_pair(seed=4):
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-1, 1, (200, 3))
    T = make_transform(Rotation.from_euler("xyz", [0.1, 0.2, 0.3]).as_matrix(), [0.1, 0.0, 0.2])
    return RegistrationPair(PointCloud(pts), PointCloud(transform_points(T, pts)), T, name="p",
                            meta={"scene": "s"}), T


def test_score_pair_judges_rigas_own_pose_and_the_oracle_beside_the_final_one():
    """A RIGA row whose second pose replaced a wrong own pose by a right FPFH one: the final pose
    registers, the own pose does not (its RRE is that of the identity), the oracle does; a row
    without a second pose has its final pose as its own; a baseline has no own pose."""
    pair, T = _moved_pair()
    src = pair.source.points[:50]
    kept = MethodOutput(T, src, transform_points(T, src), 0.2, 0.1,
                        extra={"poses": {"riga": np.eye(4), "fpfh": T}, "own_pose": np.eye(4),
                               "choice": {"estimated": True, "chosen": True}})
    r = score_pair(pair, kept, method="riga-sc2", benchmark="3DMatch", variant="rotated")
    assert r.success and r.fpfh_kept and r.oracle_success
    assert not r.own["success"] and r.own["rmse"] == r.candidates["riga"] > 0.2
    angle = np.degrees(np.arccos((np.trace(T[:3, :3]) - 1) / 2))
    assert r.own["rre"] == pytest.approx(angle, rel=1e-6) and r.candidates["fpfh"] < 1e-9
    # both candidates wrong: the oracle fails too
    wrong = MethodOutput(np.eye(4), src, src, 0.2, 0.1,
                         extra={"poses": {"riga": np.eye(4), "fpfh": np.eye(4)}, "own_pose": np.eye(4),
                                "choice": {"estimated": True, "chosen": False}})
    w = score_pair(pair, wrong, method="riga-sc2", benchmark="3DMatch", variant="rotated")
    assert not w.success and not w.oracle_success and w.fpfh_kept is False
    alone = MethodOutput(T, src, transform_points(T, src), 0.2, 0.1, extra={"own_pose": T})
    a = score_pair(pair, alone, method="riga-sc2", benchmark="3DMatch", variant="rotated")
    assert a.own["success"] and a.oracle_success and not a.fpfh_kept and a.own["rmse"] == a.rmse
    b = score_pair(pair, MethodOutput(T, src, src, 0.2, 0.1), method="fpfh-sc2", benchmark="3DMatch",
                   variant="rotated")
    assert b.own == {} and b.oracle_success is None and b.fpfh_kept is None


def test_own_pose_table_counts_kept_gained_and_lost_pairs():
    from riga.evaluation.tables import own_pose_table

    def row(final, own, kept, estimated=True, method="riga-sc2", rre=1.0):
        r = _r(method, "a", "3DLoMatch", 0.1, final, rre=rre, rte=0.05)
        r.own = {"rre": 2.0 if own else 150.0, "rte": 0.1 if own else 3.0, "rmse": 0.1 if own else 2.0,
                 "success": own, "success_info": None}
        r.choice = {"estimated": estimated, "chosen": kept} if estimated else {"estimated": False}
        r.fpfh_kept, r.oracle_success = kept, final or own
        return r

    rs = [row(True, False, True), row(True, False, True), row(False, True, True),  # FPFH kept: +2 / -1
          row(True, True, False), row(False, False, False), row(True, True, False, estimated=False, rre=3.0),
          _r("fpfh-sc2", "a", "3DLoMatch", 0.1, True)]  # a baseline: not in the table
    text, raw = own_pose_table(rs, [])
    assert len(raw) == 1 and "fpfh-sc2" not in text
    t = raw[0]
    assert t["n"] == 6 and t["fpfh_kept"] == 3 and t["second_pose_estimated"] == 5
    assert (t["gained"], t["lost"]) == (2, 1)
    assert t["pipeline"]["rr"] == pytest.approx(4 / 6) and t["own"]["rr"] == pytest.approx(3 / 6)
    assert t["oracle_rr"] == pytest.approx(5 / 6)
    assert t["pipeline"]["rre_median"] == pytest.approx(1.0) and t["own"]["rre_median"] == pytest.approx(2.0)
    assert ("| 3DLoMatch | original | RIGA + SC² | 6 | 66.7 | 50.0 | 83.3 | 1.00 / 2.00 | 0.050 / 0.100 | 3 / 5 "
            "| +2 / −1 |") in text
    assert own_pose_table([rs[-1]], []) == ("", [])


@pytest.mark.slow
def test_ablations_suite(tmp_path, data_root, capsys):
    from riga.model.weights import save_weights
    from riga.pipeline import Registrator

    paths = []
    for k, blocks in enumerate((4, 2)):
        reg = Registrator("indoor", weights=None, seed=k)
        cfg = reg.config.replace(name=f"abl{k}", network={"num_blocks": blocks})
        model = Registrator(cfg, weights=None, seed=k).model
        paths.append(str(save_weights(model, tmp_path / f"abl{k}.safetensors", cfg)))
    _run(["--suite", "ablations", "--checkpoints", *paths, "--limit", "1", "--motions", "0", "--out",
          str(tmp_path / "out"), "--data-root", str(data_root), "--methods", "riga-svd"], capsys)
    text = _check_markdown(tmp_path / "out" / "ablations.md")
    assert "abl0.safetensors" in text and "abl1.safetensors" in text
    doc = json.loads((tmp_path / "out" / "ablations.json").read_text())
    assert [c["config"]["network"]["num_blocks"] for c in doc["checkpoints"]] == [4, 2]
    assert {p["checkpoint"] for p in doc["pairs"]} == set(paths) and len(doc["pairs"]) == 2
    assert all(len(c["sha256"]) == 64 for c in doc["checkpoints"])


def test_pooled_rr_over_runs(tmp_path):
    import importlib.util
    from pathlib import Path

    from riga.errors import InputError

    spec = importlib.util.spec_from_file_location(
        "pooled_rr", Path(__file__).resolve().parents[1] / "benchmarks" / "pooled_rr.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    for seed, ok in ((0, [True, False, False]), (1, [True, True, False])):
        pairs = [{"benchmark": "3DMatch", "variant": "rotated", "method": "riga-ransac", "success": s,
                  "ir": 0.1 * (seed + 1)} for s in ok]
        pairs += [{"benchmark": "3DMatch", "variant": "rotated", "method": "fpfh-ransac", "success": True}]
        if seed == 0:  # a method missing from one run is left out
            pairs += [{"benchmark": "3DMatch", "variant": "rotated", "method": "icp", "success": True}]
        (tmp_path / f"r{seed}").mkdir()
        labels = {"riga-ransac": "RIGA + RANSAC + ICP", "fpfh-ransac": "FPFH + RANSAC"}  # as the suite writes
        (tmp_path / f"r{seed}" / "real-scans.json").write_text(
            json.dumps({"seed": seed, "pairs": pairs, "method_labels": labels}))
    text = mod.pooled([tmp_path / "r0", tmp_path / "r1"])
    # mean IR over all six pairs: (3 x 0.1 + 3 x 0.2) / 6; pairs without an ir give "–"
    assert "| 3DMatch | rotated | RIGA + RANSAC + ICP | 1/3 | 2/3 | 50.0 (3/6) | 15.0 |" in text
    assert "| 3DMatch | rotated | FPFH + RANSAC | 1/1 | 1/1 | 100.0 (2/2) | – |" in text
    assert "icp" not in text
    with pytest.raises(InputError, match="not found"):
        mod.pooled([tmp_path / "missing"])
