"""``riga benchmark --suite shapes``: named shape sets, seeded pairs, the paper's columns, Chamfer."""

from __future__ import annotations

import json

import numpy as np
import pytest

from riga.cli import main
from riga.errors import InputError
from riga.evaluation.shape_sets import HELD_OUT_MESHES, SHARED_MESHES, shape_pairs, shape_set_paths
from riga.evaluation.shape_suite import ShapeResult, chamfer_distance, summarize_shapes
from riga.geometry.se3 import make_transform


def test_chamfer_distance_of_a_known_shift():
    g = np.stack(np.meshgrid(*[np.arange(4.0)] * 3, indexing="ij"), -1).reshape(-1, 3)  # spacing 1
    assert chamfer_distance(g, g, np.eye(4)) == 0.0
    T = make_transform(np.eye(3), [0.1, 0.0, 0.0])
    assert chamfer_distance(g, g, T) == pytest.approx(0.1)
    assert chamfer_distance(g, g + [0.1, 0, 0], T) == pytest.approx(0.0, abs=1e-12)


def test_summary_columns():
    rs = [ShapeResult("m", f"p{i}", "x", 0, rre, 0.01 * i, 0.02, 0.5) for i, rre in enumerate([0.5, 2.0, 7.0, 179.0])]
    s = summarize_shapes(rs)
    assert s["n"] == 4
    assert s["rre_mean"] == pytest.approx(47.125) and s["rre_median"] == pytest.approx(4.5)
    assert (s["within_1"], s["within_5"], s["within_10"]) == (0.25, 0.5, 0.75)
    assert s["rte_median"] == pytest.approx(0.015) and s["chamfer_mean"] == pytest.approx(0.02)
    with pytest.raises(InputError):
        summarize_shapes([])


def test_shape_sets_name_their_files_and_say_how_to_get_them(tmp_path):
    assert len(HELD_OUT_MESHES) == 32 and len(set(HELD_OUT_MESHES)) == 32
    stems = {m.split("/")[-1].split(".")[0].lower() for m in SHARED_MESHES}
    assert not stems & {m.split(".")[0].lower() for m in HELD_OUT_MESHES}  # no training shape held out
    with pytest.raises(InputError, match="fetch-held-out-meshes"):
        shape_set_paths("held-out", tmp_path)
    with pytest.raises(InputError, match="unknown shape set"):
        shape_set_paths("teapots")


def _fake_held_out(tmp_path):
    from riga.data.synthetic.shapes import make_shape

    mesh, _ = make_shape(0, kind="csg")
    V, F = np.asarray(mesh.vertices), np.asarray(mesh.triangles)
    text = "OFF\n%d %d 0\n" % (len(V), len(F)) + "".join("%.9f %.9f %.9f\n" % tuple(v) for v in V) + \
        "".join("3 %d %d %d\n" % tuple(f) for f in F)
    for name in HELD_OUT_MESHES:
        (tmp_path / name).write_text(text)
    return tmp_path


def test_pairs_are_seeded_and_seeds_differ(tmp_path):
    paths = shape_set_paths("held-out", _fake_held_out(tmp_path))
    a = shape_pairs(paths, 0, 2, limit=1)
    b = shape_pairs(paths, 0, 2, limit=1)
    c = shape_pairs(paths, 1, 2, limit=1)
    assert [p.name for p in a] == ["s0-ALSTOM_TEST4-0", "s0-ALSTOM_TEST4-1"]
    assert np.array_equal(a[1].transform, b[1].transform)
    assert not np.allclose(a[0].transform, a[1].transform) and not np.allclose(a[0].transform, c[0].transform)


@pytest.mark.slow
def test_suite_end_to_end(tmp_path, capsys):
    (tmp_path / "meshes").mkdir()
    root = _fake_held_out(tmp_path / "meshes")
    out = tmp_path / "out"
    rc = main(["benchmark", "--suite", "shapes", "--shapes-root", str(root), "--limit", "1", "--seeds", "0", "1",
               "--methods", "fpfh-ransac-icp", "--weights", "none", "--out", str(out), "--quiet"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "| FPFH + RANSAC + ICP | all seeds | 2 |" in text and "| FPFH + RANSAC + ICP | seed 1 | 1 |" in text
    assert "< 5° (%)" in text and "Chamfer" in text
    doc = json.loads((out / "shapes.json").read_text())
    assert doc["seeds"] == [0, 1] and len(doc["pairs"]) == 4  # 2 pairs x (method + ground truth)
    gt = [s for s in doc["summary"] if s["method"] == "ground-truth" and s["scope"] == "all seeds"][0]
    assert gt["rre_mean"] == 0.0 and 0.0 < gt["chamfer_mean"] < 0.1  # noise and partiality: a floor above 0


def test_bad_shape_set_exits_2(tmp_path, capsys):
    assert main(["benchmark", "--suite", "shapes", "--shape-sets", "teapots", "--out", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--shape-sets" in err[0]


def test_absent_held_out_meshes_one_line_exit_2_no_output(tmp_path, monkeypatch, capsys):
    """The product never fetches the meshes itself: without them the suite says how to get them, once."""
    monkeypatch.setenv("RIGA_HELD_OUT_MESHES", str(tmp_path / "absent"))
    out = tmp_path / "out"
    assert main(["benchmark", "--suite", "shapes", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "fetch-held-out-meshes.sh" in err[0] and "32 of 32 meshes missing" in err[0]
    assert not (out / "shapes.md").exists() and not (out / "shapes.json").exists()
