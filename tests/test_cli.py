"""The command line and the Python API, end to end, on real data.

Untrained weights: a real fragment and an exact copy of it moved by a large rigid
motion must register to RRE < 1° and RTE < 1 cm, since invariant descriptors of
identical points are equal.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import torch

import riga
from riga.cli import main
from riga.geometry.io import load_cloud
from riga.geometry.se3 import axis_angle_to_matrix, make_transform, rotation_angle
from riga.config import RigaConfig
from riga.model.riga import RIGA
from riga.model.weights import save_weights

MOTION = make_transform(axis_angle_to_matrix(np.array([0.3, -1.0, 0.5]), np.radians(150.0)),
                        np.array([1.5, -0.7, 2.0]))


def _errors(T_est, T_gt):
    E = np.linalg.inv(T_gt) @ T_est
    return np.degrees(rotation_angle(E[:3, :3])), float(np.linalg.norm(T_est[:3, 3] - T_gt[:3, 3]))


@pytest.fixture(scope="module")
def pair_files(data_root, tmp_path_factory):
    d = tmp_path_factory.mktemp("pair")
    src = load_cloud(data_root / "3dmatch" / "fragments" / "7-scenes-redkitchen" / "cloud_bin_0.pth")
    np.save(d / "moved.npy", src.transformed(MOTION).points)
    return data_root / "3dmatch" / "fragments" / "7-scenes-redkitchen" / "cloud_bin_0.pth", d / "moved.npy"


def _sensor_args():
    return ["--target-sensor", *map(str, MOTION[:3, 3])]


@pytest.mark.slow
def test_cli_registers_moved_copy_json(pair_files, tmp_path):
    src, tgt = pair_files
    out_t, out_a, out_d = tmp_path / "T.txt", tmp_path / "aligned.ply", tmp_path / "desc.npz"
    cmd = [sys.executable, "-m", "riga.cli", "register", str(src), str(tgt), "--weights", "none",
           "--voxel-size", "0", *_sensor_args(), "--json", "--out-transform", str(out_t),
           "--out-aligned", str(out_a), "--save-descriptors", str(out_d)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    res = json.loads(proc.stdout)
    assert {"transformation", "num_correspondences", "timings"} <= set(res)
    assert {"description_s", "registration_s"} <= set(res["timings"])
    assert res["num_correspondences"] > 50 and res["success"] is True
    T = np.asarray(res["transformation"])
    R = T[:3, :3]
    assert T.shape == (4, 4) and np.allclose(T[3], [0, 0, 0, 1])
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-6) and abs(np.linalg.det(R) - 1) < 1e-6
    rre, rte = _errors(T, MOTION)
    assert rre < 1.0 and rte < 0.01
    assert np.allclose(np.loadtxt(out_t), T, atol=1e-8)
    aligned = load_cloud(out_a)
    moved = load_cloud(tgt)
    assert len(aligned) == len(moved)
    assert np.abs(aligned.points - moved.points).max() < 0.02  # same rows, aligned
    d = np.load(out_d)
    for p in ("src", "tgt"):
        for k in ("node_indices", "node_local", "node_structural", "node_final", "point_desc"):
            assert f"{p}_{k}" in d.files
    assert d["src_node_local"].shape[0] == d["src_node_indices"].shape[0]
    # identical points: identical descriptors, row for row
    assert np.allclose(d["src_node_final"], d["tgt_node_final"], atol=1e-4)


@pytest.mark.slow
def test_cli_prints_rigid_matrix(pair_files):
    src, tgt = pair_files
    proc = subprocess.run([sys.executable, "-m", "riga.cli", "register", str(src), str(tgt), "--weights", "none",
                           "--voxel-size", "0", *_sensor_args(), "--estimator", "lgr"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    T = np.array([[float(v) for v in line.split()] for line in proc.stdout.strip().splitlines()])
    assert T.shape == (4, 4)
    assert np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-6)
    rre, rte = _errors(T, MOTION)
    assert rre < 1.0 and rte < 0.01


@pytest.mark.slow
def test_api_registers_moved_copy(pair_files):
    src, _ = pair_files
    cloud = load_cloud(src)
    for estimator in ("ransac", "lgr", "sc2"):
        res = riga.register(cloud, cloud.transformed(MOTION), weights=None, voxel_size=0, estimator=estimator)
        rre, rte = _errors(res.transformation, MOTION)
        assert rre < 1.0 and rte < 0.01, estimator
        assert res.success and res.timings.description_s > 0 and res.timings.registration_s > 0
        # correspondences are rows of the input clouds, and correct. Measured with these untrained
        # weights: 0.898 of them pair a row with itself under the preset's hub-corrected node
        # pairs, 0.916 under the paper's distance ranking (experiments/indoor-presets/indoor-distance.yaml)
        c = res.correspondences
        assert np.mean(c[:, 0] == c[:, 1]) > 0.85
    # a Registrator holds the model for many pairs; arrays are accepted
    reg = riga.Registrator("indoor", weights=None)
    res = reg.register(cloud.points, cloud.transformed(MOTION).points, target_sensor=MOTION[:3, 3])
    assert res.num_correspondences > 0


@pytest.mark.slow
def test_reestimate_applies_icp_like_register(pair_files):
    from dataclasses import replace

    src, _ = pair_files
    cloud = load_cloud(src).select(slice(0, None, 2))
    moved = cloud.transformed(MOTION)
    reg = riga.Registrator("indoor", weights=None)
    assert reg.config.estimator.icp.enabled  # the indoor preset refines with ICP
    assert reg.config.estimator.method == "sc2"  # the preset's estimator
    assert reg.register(cloud, moved, target_sensor=MOTION[:3, 3], icp=False).estimator == "sc2"
    with_icp = reg.register(cloud, moved, target_sensor=MOTION[:3, 3], estimator="ransac")
    plain = reg.register(cloud, moved, target_sensor=MOTION[:3, 3], icp=False, estimator="ransac")
    assert with_icp.estimator == "ransac+icp" and plain.estimator == "ransac"
    again = reg.reestimate(plain, "ransac", icp=True)
    assert again.estimator == "ransac+icp"
    assert np.allclose(again.transformation, with_icp.transformation, atol=1e-6)
    assert again.fitness == pytest.approx(with_icp.fitness, abs=1e-6) and again.fitness > 0.5
    rre, rte = _errors(again.transformation, MOTION)
    assert rre < 0.5 and rte < 0.01
    assert reg.reestimate(plain, "ransac", icp=False).estimator == "ransac"
    with pytest.raises(riga.RigaError, match="ICP"):
        reg.reestimate(replace(plain, prepared=None), "ransac", icp=True)


# ---- bad input: exit code 2, one line, no traceback ------------------------------------

def _run_main(argv, capsys):
    code = main(argv)
    err = capsys.readouterr().err
    return code, err


@pytest.fixture(scope="module")
def bad_files(tmp_path_factory, data_root):
    d = tmp_path_factory.mktemp("bad")
    rng = np.random.default_rng(0)
    files = {}
    (d / "garbage.ply").write_bytes(b"this is not a ply file\x00\x01")
    files["unreadable"] = (d / "garbage.ply", "garbage.ply")
    (d / "cloud.abc").write_text("1 2 3\n")
    files["unknown extension"] = (d / "cloud.abc", "extension")
    (d / "empty.xyz").write_text("")
    files["empty"] = (d / "empty.xyz", "no points")
    np.save(d / "nan.npy", np.full((100, 3), np.nan))
    files["all nan"] = (d / "nan.npy", "non-finite")
    np.save(d / "few.npy", rng.normal(size=(5, 3)))
    files["too few points"] = (d / "few.npy", "at least")
    np.save(d / "dup.npy", np.ones((500, 3)))
    files["duplicates"] = (d / "dup.npy", "coincide")
    t = rng.uniform(0, 2, 500)
    np.save(d / "line.npy", np.stack([t, 2 * t, -t], 1))
    files["collinear"] = (d / "line.npy", "collinear")
    xy = rng.uniform(0, 2, (2000, 2))
    np.save(d / "plane.npy", np.c_[xy, np.zeros(2000)])
    files["planar"] = (d / "plane.npy", "planar")
    np.save(d / "shape.npy", rng.normal(size=(100, 2)))
    files["wrong shape"] = (d / "shape.npy", "shape")
    frag = load_cloud(data_root / "3dmatch" / "fragments" / "7-scenes-redkitchen" / "cloud_bin_0.pth")
    np.save(d / "mm.npy", frag.points * 1000.0)
    files["millimetres"] = (d / "mm.npy", "units")
    return d, files


@pytest.mark.parametrize("case", ["unreadable", "unknown extension", "empty", "all nan", "too few points",
                                  "duplicates", "collinear", "planar", "wrong shape", "millimetres"])
def test_bad_cloud_exit_2(case, bad_files, pair_files, capsys):
    _, files = bad_files
    path, needle = files[case]
    code, err = _run_main(["register", str(path), str(pair_files[0]), "--weights", "none", "--quiet"], capsys)
    assert code == 2
    assert "Traceback" not in err and err.startswith("riga: error:") and len(err.strip().splitlines()) == 1
    assert needle in err


def test_missing_file_exit_2(pair_files, capsys):
    code, err = _run_main(["register", "/nonexistent/a.ply", str(pair_files[0]), "--weights", "none"], capsys)
    assert code == 2 and "not found" in err and "Traceback" not in err


@pytest.mark.slow
def test_partial_nan_is_dropped_with_warning(pair_files, tmp_path, capsys):
    pts = load_cloud(pair_files[0]).points.copy()
    pts[::50] = np.nan
    np.save(tmp_path / "some_nan.npy", pts)
    code = main(["register", str(tmp_path / "some_nan.npy"), str(pair_files[0]), "--weights", "none",
                 "--voxel-size", "0", "--json"])
    captured = capsys.readouterr()
    assert code == 0 and "non-finite" in captured.err
    assert json.loads(captured.out)["num_correspondences"] > 0


def test_bad_weights_exit_2(pair_files, tmp_path, capsys):
    src = str(pair_files[0])
    (tmp_path / "corrupt.safetensors").write_bytes(b"\x00" * 64 + b"garbage")
    code, err = _run_main(["register", src, src, "--weights", str(tmp_path / "corrupt.safetensors")], capsys)
    assert code == 2 and "corrupt" in err
    torch.save({"a": torch.zeros(2)}, tmp_path / "ckpt.pth")
    code, err = _run_main(["register", src, src, "--weights", str(tmp_path / "ckpt.pth")], capsys)
    assert code == 2 and "safetensors" in err
    other = RigaConfig.preset("paper-modelnet")  # 256-wide network: does not fit "indoor"
    save_weights(RIGA.from_config(other), tmp_path / "other.safetensors", other)
    code, err = _run_main(["register", src, src, "--weights", str(tmp_path / "other.safetensors")], capsys)
    assert code == 2 and "configuration" in err and "Traceback" not in err
    code, err = _run_main(["register", src, src, "--weights", str(tmp_path / "missing.safetensors")], capsys)
    assert code == 2 and "not found" in err


def test_bad_settings_exit_2(pair_files, capsys):
    src = str(pair_files[0])
    code, err = _run_main(["register", src, src, "--preset", "nosuchpreset", "--weights", "none"], capsys)
    assert code == 2 and "unknown preset" in err
    code, err = _run_main(["register", src, src, "--estimator", "magic"], capsys)  # argparse: one line too
    assert code == 2 and err.strip().splitlines() == [
        "riga: error: --estimator: invalid choice: 'magic' (choose from 'lgr', 'ransac', 'sc2', 'svd') "
        "(see 'riga register --help')"]


def test_weights_roundtrip_and_non_finite_refused(tmp_path):
    cfg = RigaConfig.preset("indoor")
    m = RIGA.from_config(cfg)
    save_weights(m, tmp_path / "w.safetensors", cfg)
    reg = riga.Registrator("indoor", weights=tmp_path / "w.safetensors")
    for a, b in zip(m.state_dict().values(), reg.model.state_dict().values()):
        assert torch.equal(a, b)
    with torch.no_grad():
        next(m.parameters()).fill_(float("nan"))
    save_weights(m, tmp_path / "nan.safetensors", cfg)
    with pytest.raises(riga.WeightsError, match="non-finite"):
        riga.Registrator("indoor", weights=tmp_path / "nan.safetensors")


def test_scripts_turn_riga_errors_into_one_line_and_exit_2(capsys):
    """scripts/ and benchmarks/ run their main through exit_on_error: a RigaError is one
    line on stderr and exit code 2; other exceptions (bugs) still raise."""
    import pytest

    from riga.errors import InputError, exit_on_error

    def bad(argv=None):
        raise InputError("no such file: x.ply")

    assert exit_on_error(bad) == 2
    assert capsys.readouterr().err == "error: no such file: x.ply\n"
    assert exit_on_error(lambda argv: len(argv), ["a", "b", "c"]) == 3
    assert exit_on_error(lambda: 0) == 0

    def bug():
        raise KeyError("k")

    with pytest.raises(KeyError):
        exit_on_error(bug)
