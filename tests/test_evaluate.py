"""Registration-recall evaluator: reproduces CoFiNet's published 3DMatch/3DLoMatch results."""

from __future__ import annotations

import argparse
import json
import math
import re

import numpy as np
import pytest

from riga.errors import InputError
from riga.evaluation.evaluate import (
    PROTOCOLS,
    add_evaluate_arguments,
    aggregate_feature_matching,
    evaluate_registration_recall,
    run_evaluate,
)
from riga.data.logio import InfoRecord, LogRecord, read_log, write_info, write_log
from riga.geometry.se3 import axis_angle_to_matrix, make_transform

SHORT = ["Kitchen", "Home 1", "Home 2", "Hotel 1", "Hotel 2", "Hotel 3", "Study", "MIT Lab"]


def _parse_result(path):
    """Predator/CoFiNet ``result``: per-scene rows and the summary lines."""
    rows, summary = {}, {}
    for line in path.read_text(encoding="utf-8").splitlines()[1:]:
        cells = [c.strip() for c in line.split("¦")]
        if len(cells) >= 6 and cells[0] in SHORT:
            rows[cells[0]] = dict(prec=cells[1], rec=cells[2], re=cells[3], te=cells[4], samples=int(cells[5]))
            continue
        m = re.match(r"\s*([A-Za-z ]+?)\s*:\s*([-\d.]+)", line)
        if m:
            summary[m.group(1)] = m.group(2)
    return rows, summary


def _digits(s: str) -> int:
    return len(s.split(".")[1]) if "." in s else 0


@pytest.fixture(scope="module")
def threedmatch(data_root):
    d = data_root / "3dmatch"
    out = {}
    for bench in ("3DMatch", "3DLoMatch"):
        ref = d / "reference-results/cofinet" / bench / "5000"
        out[bench] = dict(
            gt=d / "benchmarks" / bench,
            est=ref,
            ref=_parse_result(ref / "result"),
            predator=evaluate_registration_recall(d / "benchmarks" / bench, ref),
        )
    return out


@pytest.mark.parametrize("bench", ["3DMatch", "3DLoMatch"])
def test_reproduces_cofinet_result(threedmatch, bench):
    b = threedmatch[bench]
    rows, summary = b["ref"]
    res = b["predator"]
    assert res.protocol == PROTOCOLS["predator"]
    assert len(rows) == 8 and len(res.scenes) == 8
    for short, (name, sr) in zip(SHORT, res.scenes.items()):
        row = rows[short]
        for key, val in (("rec", sr.recall), ("prec", sr.precision), ("re", sr.rre), ("te", sr.rte)):
            assert f"{val:.{_digits(row[key])}f}" == row[key], (bench, name, key, val, row[key])
        # Predator's "samples" column counts all non-consecutive pairs, index 0 included
        g0 = read_log(b["gt"] / name / "gt.log")[0]
        assert sr.n == row["samples"] - int(g0.j - g0.i > 1)
    for key, val in (
        ("Mean Recall", res.mean_recall),
        ("Mean median RRE", res.mean_rre),
        ("Mean median RTE", res.mean_rte),
    ):
        ref = summary[key]
        assert f"{val:.{_digits(ref)}f}" == ref, (bench, key, val, ref)


@pytest.mark.parametrize("bench", ["3DMatch", "3DLoMatch"])
def test_per_pair_flags_match_reference(threedmatch, bench):
    b = threedmatch[bench]
    for name, sr in b["predator"].scenes.items():
        ref = np.load(b["est"] / name / "flag.npy")
        np.testing.assert_array_equal(np.asarray(sr.flags), ref, err_msg=name)


def test_pair_counts_and_index0_quirk(threedmatch):
    assert threedmatch["3DMatch"]["predator"].n_pairs == 1279
    assert threedmatch["3DLoMatch"]["predator"].n_pairs == 1719
    off = evaluate_registration_recall(threedmatch["3DLoMatch"]["gt"], threedmatch["3DLoMatch"]["est"],
                                       protocol="official")
    assert off.n_pairs == 1726
    assert evaluate_registration_recall(threedmatch["3DLoMatch"]["gt"], threedmatch["3DLoMatch"]["est"],
                                        drop_first=False).protocol.drop_first is False


def test_json_and_markdown(threedmatch):
    res = threedmatch["3DMatch"]["predator"]
    d = json.loads(res.to_json())
    assert set(d) == {"scenes", "mean_recall", "mean_rre", "mean_rte", "mean_rre_floor", "not_rigid"}
    assert set(d["scenes"]["7-scenes-redkitchen"]) == {"recall", "rre", "rte", "n", "not_rigid"}
    assert d["not_rigid"] == 0  # CoFiNet's published estimates are all rigid motions
    assert d["scenes"]["7-scenes-redkitchen"]["n"] == 449
    md = res.to_markdown()
    assert "| 7-scenes-redkitchen | 0.964 | 1.986 | 0.049 | 449 |" in md
    assert "| **Mean** | 0.894 | 2.002 | 0.064 | 1279 |" in md
    # the published gt rotations are orthonormal to ~1e-4: est = gt scores a few tenths of a degree
    assert 0.05 < d["mean_rre_floor"] < 2.0
    assert f"RRE floor: {d['mean_rre_floor']:.3f}°" in md


# ------------------------------------------------------------------ synthetic benchmark


def _bench(tmp_path, est_shift=None, missing=()):
    """One scene, 5 fragments; gt pairs (0,2) (0,1) (1,3) (2,4) (1,2); Info = identity.

    The estimate of pair k is gt shifted by est_shift[k] metres along x; gt of pair 2,
    (1, 3), is the identity so that a 0.2 shift gives a residual of exactly 0.2**2.
    """
    gt_dir, est_dir = tmp_path / "gt", tmp_path / "est"
    (gt_dir / "s1").mkdir(parents=True)
    (est_dir / "s1").mkdir(parents=True)
    pairs = [(0, 2), (0, 1), (1, 3), (2, 4), (1, 2)]
    gts, infos, ests = [], [], []
    for k, (i, j) in enumerate(pairs):
        T = make_transform(axis_angle_to_matrix(np.array([0.2, 1.0, 0.3]), 0.3 * k), [0.1 * k, 0.0, 1.0])
        if k == 2:
            T = np.eye(4)  # keeps the 0.2 m boundary case exact in floating point
        gts.append(LogRecord(i, j, 5, T))
        infos.append(InfoRecord(i, j, 5, np.eye(6)))
        if (i, j) in missing:
            continue
        E = T.copy()
        E[0, 3] += (est_shift or [0.0] * 5)[k]
        ests.append(LogRecord(i, j, 5, E))
    write_log(gt_dir / "s1" / "gt.log", gts)
    write_info(gt_dir / "s1" / "gt.info", infos)
    write_log(est_dir / "s1" / "est.log", ests, fmt="predator")
    return gt_dir, est_dir


def test_synthetic_perfect_and_protocols(tmp_path):
    gt, est = _bench(tmp_path)
    r = evaluate_registration_recall(gt, est)  # predator: (0,2) at index 0 dropped
    s = r.scenes["s1"]
    assert (s.n, s.n_success, s.recall) == (2, 2, 1.0)
    assert s.flags == [2, 2, 0, 0, 2]
    assert s.rre == pytest.approx(0.0, abs=1e-5) and s.rte == pytest.approx(0.0, abs=1e-9)
    assert evaluate_registration_recall(gt, est, protocol="official").scenes["s1"].n == 3


def test_synthetic_threshold_inclusive_exclusive(tmp_path):
    # pair (1,3): shift exactly 0.2 -> residual 0.2*0.2 == 0.2**2; pair (2,4): 0.5 -> fail
    gt, est = _bench(tmp_path, est_shift=[0.0, 0.0, 0.2, 0.5, 0.0])
    inc = evaluate_registration_recall(gt, est).scenes["s1"]
    exc = evaluate_registration_recall(gt, est, inclusive=False).scenes["s1"]
    geo = evaluate_registration_recall(gt, est, protocol="geotransformer").scenes["s1"]
    assert inc.recall == 0.5 and inc.flags == [2, 2, 0, 1, 2]
    assert inc.rte == pytest.approx(0.2)
    assert exc.recall == 0.0 and math.isnan(exc.rte)
    assert geo.n == 3 and geo.n_success == 1  # (0,2) kept and perfect; (1,3) fails with <
    assert evaluate_registration_recall(gt, est, rmse_threshold=0.6).scenes["s1"].recall == 1.0


def test_synthetic_missing_estimate_counts_as_failure(tmp_path):
    gt, est = _bench(tmp_path, missing=[(2, 4)])
    s = evaluate_registration_recall(gt, est).scenes["s1"]
    assert (s.n, s.n_estimated, s.n_success, s.recall, s.precision) == (2, 1, 1, 0.5, 1.0)


def test_bad_input_raises(tmp_path):
    gt, est = _bench(tmp_path)
    with pytest.raises(InputError, match="not found"):
        evaluate_registration_recall(tmp_path / "nope", est)
    with pytest.raises(InputError, match="protocol"):
        evaluate_registration_recall(gt, est, protocol="nope")
    (gt / "s2").mkdir()
    with pytest.raises(InputError, match="gt.log"):
        evaluate_registration_recall(gt, est)
    write_log(gt / "s2" / "gt.log", [LogRecord(0, 2, 3, np.eye(4))])
    write_info(gt / "s2" / "gt.info", [InfoRecord(0, 1, 3, np.eye(6))])
    with pytest.raises(InputError, match="missing in the estimate folder"):
        evaluate_registration_recall(gt, est)
    (est / "s2").mkdir()
    write_log(est / "s2" / "est.log", [LogRecord(0, 2, 3, np.eye(4))] * 2)
    with pytest.raises(InputError, match="gt.info"):  # (0,2) in gt.log vs (0,1) in gt.info
        evaluate_registration_recall(gt, est)
    write_info(gt / "s2" / "gt.info", [InfoRecord(0, 2, 3, np.eye(6))])
    with pytest.raises(InputError, match="more than once"):
        evaluate_registration_recall(gt, est)
    (est / "s2" / "est.log").write_text("0\t2\t3\nnot a number\n")
    with pytest.raises(InputError):
        evaluate_registration_recall(gt, est)


def test_cli_glue(tmp_path, capsys):
    gt, est = _bench(tmp_path, est_shift=[0.0, 0.0, 0.2, 0.0, 0.0])
    p = add_evaluate_arguments(argparse.ArgumentParser())
    assert run_evaluate(p.parse_args(["--gt", str(gt), "--est", str(est), "--json"])) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["mean_recall"] == 1.0 and d["scenes"]["s1"]["n"] == 2
    assert run_evaluate(p.parse_args(["--gt", str(gt), "--est", str(est), "--json", "--exclusive"])) == 0
    assert json.loads(capsys.readouterr().out)["mean_recall"] == 0.5
    assert run_evaluate(p.parse_args(["--gt", str(gt), "--est", str(est), "--keep-first"])) == 0
    out = capsys.readouterr().out
    assert "| s1 | 1.000 |" in out and "| 3 |" in out
    args = p.parse_args(["--gt", str(gt), "--est", str(tmp_path / "none")])
    with pytest.raises(InputError):
        run_evaluate(args)


def test_feature_matching_aggregation():
    r = aggregate_feature_matching({"a": [0.5, 0.05, 0.01], "b": [0.2]})
    assert r.scenes["a"].ir == pytest.approx(0.56 / 3) and r.scenes["a"].fmr == pytest.approx(1 / 3)
    assert r.mean_ir == pytest.approx((0.56 / 3 + 0.2) / 2)  # per scene, then unweighted mean
    assert r.mean_fmr == pytest.approx((1 / 3 + 1) / 2)
    assert aggregate_feature_matching({"a": [0.05]}, inclusive=True).mean_fmr == 1.0
