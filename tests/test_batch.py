"""riga batch: pair lists, the SQLite results store, resume after SIGTERM / SIGKILL,
local workers, bad input recorded as failed, est.log scored by riga evaluate."""

from __future__ import annotations

import signal
import sqlite3
import time
from pathlib import Path

import numpy as np
import pytest

from _scans import assert_same_est_log, popen_cli, riga_cli, scan_folder, sequence

from riga.batch.pairs import PairJob, jobs_from_folder, jobs_from_gt_log, jobs_from_list
from riga.batch.store import PairResult, ResultStore, pending
from riga.cli import main
from riga.data.logio import InfoRecord, LogRecord, read_log, write_info, write_log


@pytest.fixture(scope="module")
def scans(tmp_path_factory) -> Path:
    return scan_folder(tmp_path_factory.mktemp("batch"), 4)


@pytest.fixture(scope="module")
def reference(scans, tmp_path_factory) -> Path:
    """An uninterrupted --workers 1 run over every pair of the folder (6 pairs)."""
    out = tmp_path_factory.mktemp("ref")
    assert main(["batch", str(scans), "--out", str(out), "--quiet"]) == 0
    return out


def _est(out: Path, scene: str) -> str:
    return (out / scene / "est.log").read_text()


def test_pair_sources(tmp_path):
    for k in (0, 2, 7):
        (tmp_path / f"cloud_bin_{k}.npy").write_bytes(b"")
    (tmp_path / "notes.txt").write_text("not a scan")
    jobs = jobs_from_folder(tmp_path)
    assert [(j.i, j.j) for j in jobs] == [(0, 2), (0, 7), (2, 7)]
    assert all(j.n == 8 and Path(j.source).name == f"cloud_bin_{j.j}.npy" for j in jobs)
    assert [(j.i, j.j) for j in jobs_from_folder(tmp_path, "sequence")] == [(0, 2), (2, 7)]

    lst = tmp_path / "pairs.txt"
    lst.write_text("# source target\ncloud_bin_2.npy cloud_bin_0.npy\ncloud_bin_7.npy cloud_bin_2.npy\n"
                   "cloud_bin_2.npy cloud_bin_0.npy\n")
    jobs = jobs_from_list(lst)
    assert [j.key for j in jobs] == [f"{tmp_path.name}/0_2", f"{tmp_path.name}/2_7"]  # duplicate dropped

    write_log(tmp_path / "gt.log", [LogRecord(0, 7, 8, np.eye(4)), LogRecord(2, 7, 8, np.eye(4))])
    jobs = jobs_from_gt_log(tmp_path / "gt.log")
    assert [(j.i, j.j, j.n) for j in jobs] == [(0, 7, 8), (2, 7, 8)]
    assert Path(jobs[0].target).name == "cloud_bin_0.npy"


def test_store_keeps_one_row_per_pair(tmp_path):
    jobs = [PairJob("s", 0, k, 4, f"b{k}", "a") for k in (1, 2, 3)]
    with ResultStore(tmp_path / "r.sqlite") as st:
        st.put(PairResult(jobs[0], "failed", error="bad file"))
        st.put(PairResult(jobs[1], "ok", np.eye(4), True, 0.5, 30, 0.4))
        assert [j.key for j in pending(jobs, st)] == ["s/0_3"]
        assert [j.key for j in pending(jobs, st, redo_failed=True)] == ["s/0_1", "s/0_3"]
        st.put(PairResult(jobs[0], "ok", 2 * np.eye(4), False, 0.1, 3, 0.1))
        assert st.count() == 2
        r = {x.job.key: x for x in st.results()}
        assert r["s/0_1"].status == "ok" and np.array_equal(r["s/0_1"].transformation, 2 * np.eye(4))
    (tmp_path / "junk.sqlite").write_text("not a database at all, just text")
    from riga.errors import RigaError

    with pytest.raises(RigaError, match="not a riga results store"):
        ResultStore(tmp_path / "junk.sqlite").statuses()


@pytest.mark.slow
def test_bad_scans_are_recorded_as_failed(scans, reference, tmp_path, capsys):
    folder = tmp_path / "scans"
    folder.mkdir()
    for p in scans.glob("cloud_bin_*.ply"):
        if p.name in ("cloud_bin_0.ply", "cloud_bin_1.ply"):
            (folder / p.name).write_bytes(p.read_bytes())
    (folder / "cloud_bin_2.ply").write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 99999\n"
                                             b"property float x\nproperty float y\nproperty float z\nend_header\n")
    (folder / "cloud_bin_3.ply").write_text("garbage")
    out = tmp_path / "out"
    assert main(["batch", str(folder), "--out", str(out), "--quiet"]) == 3
    printed = capsys.readouterr().out
    assert "5 failed" in printed and "1/6 pairs registered" in printed, printed
    with ResultStore(out / "results.sqlite") as st:
        res = {x.job.key: x for x in st.results()}
    assert len(res) == 6
    for key, x in res.items():
        i, j = map(int, key.split("/")[1].split("_"))
        if j >= 2:
            assert x.status == "failed" and f"cloud_bin_{j}.ply" in x.error
        else:
            assert x.status == "ok" and x.transformation.shape == (4, 4)
    assert "truncated" in res["scans/0_2"].error or "99999" in res["scans/0_2"].error
    assert "not a PLY file" in res["scans/0_3"].error
    recs = read_log(out / "scans" / "est.log")
    assert [(e.i, e.j) for e in recs] == [(0, 1)]
    # the same pairs of the healthy folder give the same transforms
    ref = {(e.i, e.j): e.matrix for e in read_log(reference / scans.name / "est.log")}
    for e in recs:
        np.testing.assert_allclose(e.matrix, ref[(e.i, e.j)], atol=1e-6)
    # a rerun has nothing to do; --redo-failed retries exactly the failed ones
    assert main(["batch", str(folder), "--out", str(out)]) == 3
    assert "0 to register" in capsys.readouterr().err
    assert main(["batch", str(folder), "--out", str(out), "--redo-failed"]) == 3
    assert "5 to register" in capsys.readouterr().err


@pytest.mark.slow
def test_two_workers_give_the_same_est_log(scans, reference, tmp_path):
    out = tmp_path / "w2"
    t = time.perf_counter()
    assert main(["batch", str(scans), "--out", str(out), "--workers", "2", "--quiet"]) == 0
    assert time.perf_counter() - t < 300
    assert_same_est_log(_est(out, scans.name), _est(reference, scans.name))
    with ResultStore(out / "results.sqlite") as st:
        assert len({r.worker for r in st.results()}) == 2  # both processes did work


def _wait_rows(db: Path, at_least: int, proc, timeout: float = 240.0) -> int:
    t0 = time.time()
    while time.time() - t0 < timeout:
        assert proc.poll() is None, proc.communicate()
        if db.is_file():
            try:
                with sqlite3.connect(db) as c:
                    n = c.execute("SELECT COUNT(*) FROM results").fetchone()[0]
                if n >= at_least:
                    return n
            except sqlite3.OperationalError:
                pass
        time.sleep(0.2)
    raise AssertionError("batch made no progress")


@pytest.mark.slow
def test_killed_batch_resumes_without_losing_or_repeating_pairs(scans, reference, tmp_path):
    out = tmp_path / "killed"
    db = out / "results.sqlite"
    args = ("batch", str(scans), "--out", str(out), "--quiet")
    p = popen_cli(*args)
    n1 = _wait_rows(db, 1, p)
    p.send_signal(signal.SIGTERM)
    assert p.wait(60) == 143
    p = popen_cli(*args)
    _wait_rows(db, n1 + 1, p)
    p.send_signal(signal.SIGKILL)  # no handler runs: whatever was committed must be intact
    p.wait(60)
    with sqlite3.connect(db) as c:
        stored = c.execute("SELECT COUNT(*) FROM results").fetchone()[0]
    assert 2 <= stored < 6
    r = riga_cli(*args[:-1])
    assert r.returncode == 0, r.stderr
    assert f"{stored} already stored, {6 - stored} to register" in r.stderr
    with sqlite3.connect(db) as c:
        keys = [k for (k,) in c.execute("SELECT key FROM results")]
    assert len(keys) == len(set(keys)) == 6
    assert_same_est_log(_est(out, scans.name), _est(reference, scans.name))


@pytest.mark.slow
def test_riga_evaluate_scores_the_est_log(scans, reference, tmp_path, capsys):
    seq = sequence(4)
    scene = scans.name
    gt = tmp_path / "gt" / scene
    gt.mkdir(parents=True)
    pairs = [(i, j) for i in range(4) for j in range(i + 1, 4)]
    write_log(gt / "gt.log", [LogRecord(i, j, 4, seq.relative(i, j)) for i, j in pairs])
    write_info(gt / "gt.info", [InfoRecord(i, j, 4, np.eye(6)) for i, j in pairs])
    assert main(["evaluate", "--gt", str(tmp_path / "gt"), "--est", str(reference), "--json", "--keep-first"]) == 0
    import json

    doc = json.loads(capsys.readouterr().out)
    # the predator protocol counts the pairs two or more apart: 3 of the 6
    est = {(e.i, e.j): e.matrix for e in read_log(reference / scene / "est.log")}
    from riga.evaluation.metrics import transformation_residual

    ok = sum(transformation_residual(seq.relative(i, j), est[(i, j)], np.eye(6)) <= 0.04
             for i, j in pairs if j - i > 1)
    assert ok >= 1  # a 60-degree pair of this small arc registers
    assert doc["scenes"][scene]["n"] == 3
    assert doc["scenes"][scene]["recall"] == pytest.approx(ok / 3)


@pytest.mark.slow
def test_limit_below_one_is_refused_before_any_work(tmp_path):
    lst = tmp_path / "pairs.txt"
    lst.write_text("a.ply b.ply\n")
    out = tmp_path / "out"
    r = riga_cli("batch", str(lst), "--out", str(out), "--limit", "0")
    assert r.returncode == 2
    assert "--limit must be an integer in [1, " in r.stderr and "Traceback" not in r.stderr
    assert not out.exists()
