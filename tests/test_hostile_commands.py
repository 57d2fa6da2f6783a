"""Hostile input to the commands (issue 40): each row failed before its fix.

Tracebacks become one line and exit 2; silent wrong answers become a refusal, a warning or
the right answer; a failed run leaves no output of its own. The rows are written to
``docs/reliability.md`` with the hostile-input table (``python benchmarks/reliability_table.py``),
and ``test_commands_doc_is_current`` fails when a row no longer matches the page.

Batch resume rows use a stand-in worker whose "transform" encodes the two files' digests,
so est.log shows which files a stored row was registered from, at no registration cost.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import sqlite3
import stat
import subprocess
import sys
import threading
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

import hostile_files as hf
from riga.cli import main

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "reliability.md"
RESULTS: dict[str, dict] = {}
SMALL = hf.CLOUD[:3000] * 0.5  # the object preset's scale
OBJ = ["--preset", "object", "--weights", "none"]


class Started(Exception):
    """Raised where the work would start: every check passed before it."""


def _cloud(d: Path, name: str = "c.npy", pts: np.ndarray = SMALL) -> str:
    p = d / name
    if not p.exists():
        np.save(p, pts)
    return str(p)


def _run(argv: list[str], capsys) -> tuple[int, list[str]]:
    saved = warnings.showwarning, list(warnings.filters)
    try:
        code = main(argv)
    finally:
        warnings.showwarning, warnings.filters[:] = saved[0], saved[1]
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    return code, [ln for ln in err.replace("\r", "\n").splitlines() if ln.startswith("riga: ")]


def _shell(cmd: str, cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "RIGA_THREADS": "1"}
    return subprocess.run(["bash", "-c", cmd], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)


def _refused(argv, pattern: str):
    """A row whose command must exit 2 with one line matching ``pattern`` before any work."""
    def run(d: Path, capsys, monkeypatch) -> tuple[int, str]:
        _no_work(monkeypatch)
        code, lines = _run(argv(d), capsys)
        assert code == 2, lines
        errors = [ln for ln in lines if ln.startswith("riga: error: ")]
        assert len(errors) == 1 and re.search(pattern, errors[0]), lines
        return code, errors[0]
    return run


def _no_work(monkeypatch) -> None:
    """Registration, map building and benchmark suites raise Started: a refusal must come first."""
    import riga.evaluation.suites as suites
    import riga.mapping.run as map_run
    import riga.pipeline as pipeline

    boom = lambda *a, **k: (_ for _ in ()).throw(Started())  # noqa: E731
    monkeypatch.setattr(pipeline, "register", boom)
    monkeypatch.setattr(pipeline.Registrator, "__init__", boom)
    monkeypatch.setattr(map_run, "build_map", boom)
    monkeypatch.setattr(suites, "run_suite", boom)


# ------------------------------------------------------------------ files the rows use
def _latin1_yaml(d: Path) -> str:
    (d / "latin1.yaml").write_bytes("base: object\n# caf\u00e9 au lait\n".encode("latin-1"))
    return str(d / "latin1.yaml")


def _binary(d: Path, name: str) -> str:
    (d / name).write_bytes(bytes(range(256)) * 4)
    return str(d / name)


def _nested(d: Path, name: str, depth: int = 100_000) -> str:
    (d / name).write_text("[" * depth + "]" * depth)
    return str(d / name)


def _nested_yaml_block(d: Path) -> str:
    text = "".join("  " * k + f"k{k}:\n" for k in range(200)) + "  " * 200 + "v: 1\n"
    (d / "deep.yaml").write_text(text)
    return str(d / "deep.yaml")


def _latin1_list(d: Path) -> str:
    _cloud(d, "a.npy"), _cloud(d, "b.npy", SMALL + 0.01)
    (d / "pairs.txt").write_bytes("a.npy b.npy # caf\u00e9\n".encode("latin-1"))
    return str(d / "pairs.txt")


def _folder(d: Path, n: int = 3, name: str = "scans") -> str:
    f = d / name
    f.mkdir(exist_ok=True)
    for k in range(n):
        _cloud(f, f"cloud_bin_{k}.npy", SMALL + 0.01 * k)
    return str(f)


def _file(d: Path, name: str = "file.txt") -> str:
    (d / name).write_text("not a folder\n")
    return str(d / name)


def _gt(d: Path, matrix: str | None = None) -> tuple[str, str]:
    gt, est = d / "gt" / "scene", d / "est" / "scene"
    gt.mkdir(parents=True, exist_ok=True)
    est.mkdir(parents=True, exist_ok=True)
    eye4 = "\n".join(" ".join("1" if i == j else "0" for j in range(4)) for i in range(4))
    eye6 = "\n".join(" ".join("1" if i == j else "0" for j in range(6)) for i in range(6))
    first = matrix if matrix is not None else eye4
    (gt / "gt.log").write_text(f"0 2 3\n{first}\n0 1 3\n{eye4}\n")
    (gt / "gt.info").write_text(f"0 2 3\n{eye6}\n0 1 3\n{eye6}\n")
    (est / "est.log").write_text(f"0 2 3\n{eye4}\n")
    return str(d / "gt"), str(d / "est")


def _est(d: Path, R: np.ndarray) -> list[str]:
    g, e = _gt(d)
    T = np.eye(4)
    T[:3, :3] = R
    rows = "\n".join(" ".join(f"{v:.12f}" for v in row) for row in T)
    (Path(e) / "scene" / "est.log").write_text(f"0 2 3\n{rows}\n")
    return ["evaluate", "--gt", g, "--est", e]


ZERO4 = "\n".join(" ".join("0" for _ in range(4)) for _ in range(4))


# ------------------------------------------------------------------ rows with more to check
def null_device(d: Path) -> str:
    """A character device like /dev/null to write into: as root a private one (mknod), so a riga
    that replaces it (as riga did before issue 40) cannot break the machine's /dev/null."""
    if os.geteuid() == 0:
        p = d / "null"
        os.mknod(p, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
        return str(p)
    return "/dev/null"  # not root: riga could not replace it


def _dev_null(d: Path, capsys, monkeypatch):
    dev = null_device(d)
    code, lines = _run(["register", _cloud(d), _cloud(d), *OBJ, "--quiet", "--out-transform", dev], capsys)
    assert code == 0 and stat.S_ISCHR(os.stat(dev).st_mode), lines
    return code, "written into the device, which stays a character device"


def _fifo(d: Path, capsys, monkeypatch):
    fifo = d / "T.fifo"
    os.mkfifo(fifo)
    code, lines = _run(["register", _cloud(d), _cloud(d), *OBJ, "--quiet", "--out-transform", str(fifo),
                        "--out-aligned", str(d / "A.npy")], capsys)
    assert code == 2 and "no process reads" in lines[-1] and not (d / "A.npy").exists(), lines
    got: list[bytes] = []
    reader = threading.Thread(target=lambda: got.append(open(fifo, "rb").read()))
    reader.start()
    time.sleep(0.2)
    code, lines = _run(["register", _cloud(d), _cloud(d), *OBJ, "--quiet", "--out-transform", str(fifo)], capsys)
    reader.join(30)
    assert code == 0 and np.loadtxt(got[0].decode().splitlines()).shape == (4, 4), lines
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    return 0, "written into the FIFO's reader (the FIFO stays); with no reader: exit 2, 'no process reads', no other output"


def _symlink(d: Path, capsys, monkeypatch):
    (d / "link.txt").symlink_to("real.txt")
    code, lines = _run(["register", _cloud(d), _cloud(d), *OBJ, "--quiet", "--out-transform", str(d / "link.txt")],
                       capsys)
    assert code == 0 and (d / "link.txt").is_symlink() and np.loadtxt(d / "real.txt").shape == (4, 4), lines
    return code, "the link's target file is written; the link stays a link"


def _dev_full(d: Path, capsys, monkeypatch):
    p = _shell(f"{sys.executable} -m riga.cli register {_cloud(d)} {_cloud(d)} {' '.join(OBJ)} --quiet "
               f"--out-transform F.txt > /dev/full", d)
    errs = [ln for ln in p.stderr.splitlines() if ln.startswith("riga: ")]
    assert p.returncode == 2 and len(errs) == 1 and not (d / "F.txt").exists(), p.stderr
    return 2, errs[0] + " (and F.txt is not written)"


def _map_no_edges(d: Path, capsys, monkeypatch):
    plane = hf.CLOUD[:3000].copy() * 0.5
    plane[:, 2] = 0
    code, lines = _run(["map", _cloud(d), _cloud(d, "plane.npy", plane), "--out", str(d / "map"), *OBJ, "--quiet"],
                       capsys)
    assert code == 3 and not (d / "map").exists(), lines
    assert re.search(r"linked to scan 0 by no registered pair .*planar.*no map written", lines[-1]), lines
    return code, lines[-1]


def _outdoor_on_indoor(d: Path, capsys, monkeypatch, data_root=None):
    from riga.geometry.io import load_cloud

    frag = Path(os.environ.get("RIGA_DATA", ROOT.parent / "shared" / "data")) / "3dmatch" / "fragments" / \
        "7-scenes-redkitchen" / "cloud_bin_0.pth"
    if not frag.is_file():
        pytest.skip("real data not found (set RIGA_DATA)")
    pts = load_cloud(frag).points[::4]
    _no_work(monkeypatch)

    def warned(preset: str) -> list[str]:
        with pytest.raises(Started):  # the warning comes before the registration starts
            _run(["register", _cloud(d, "room.npy", pts), _cloud(d, "room.npy"), "--preset", preset], capsys)
        return [ln for ln in capsys.readouterr().err.splitlines() if "support radii" in ln]

    warn = warned("outdoor")
    assert warn and warn[0].startswith("riga: warning: the clouds span only") and "of preset 'outdoor'" in warn[0]
    assert not warned("indoor")  # the right preset: no warning
    return 0, re.sub(r"only \S+ support", "only N support", warn[0])


class FakeWorker:
    """Stands in for a worker: its transform's translation encodes the two files' digests."""

    def __init__(self, settings) -> None:
        self.settings, self.name = settings, "fake"

    def run(self, job, source=None, target=None):
        from riga.batch.pairs import file_digest
        from riga.batch.store import PairResult

        T = np.eye(4)  # est.log keeps 9 significant digits: 4 hex digits of each file's digest
        T[0, 3] = int(file_digest(job.source)[:4], 16)
        T[1, 3] = int(file_digest(job.target)[:4], 16)
        return PairResult(job, "ok", T, True, 1.0, 100, 0.5, None, 0.0, self.name)


def _digest_of(path: str | Path) -> int:
    return int(hashlib.sha256(Path(path).read_bytes()).hexdigest()[:4], 16)


def _est_rows(path: Path) -> dict[tuple[int, int], np.ndarray]:
    from riga.data.logio import read_log

    return {(r.i, r.j): r.matrix for r in read_log(path)}


def _batch_added_scan(d: Path, capsys, monkeypatch):
    import riga.batch.executors as ex

    monkeypatch.setattr(ex, "_Worker", FakeWorker)
    folder = d / "scans"
    folder.mkdir()
    for name, shift in (("a.npy", 0.0), ("c.npy", 0.02)):
        _cloud(folder, name, SMALL + shift)
    out = d / "run"
    assert _run(["batch", str(folder), "--out", str(out)], capsys)[0] == 0
    _cloud(folder, "b.npy", SMALL + 0.01)  # sorts between a and c: the indices move
    code, lines = _run(["batch", str(folder), "--out", str(out)], capsys)
    assert code == 0 and any("1 of them again" in ln for ln in lines), lines
    rows = _est_rows(out / "scans" / "est.log")
    names = ["a.npy", "b.npy", "c.npy"]
    for (i, j), T in rows.items():  # record i j: fragment j (source) into fragment i (target)
        assert (T[0, 3], T[1, 3]) == (_digest_of(folder / names[j]), _digest_of(folder / names[i])), (i, j)
    return code, [ln for ln in lines if "again" in ln][0].replace(str(d), "<tmp>")


def _batch_other_list(d: Path, capsys, monkeypatch):
    import riga.batch.executors as ex

    monkeypatch.setattr(ex, "_Worker", FakeWorker)
    for name, shift in (("a.npy", 0.0), ("b.npy", 0.01), ("x.npy", 0.03), ("y.npy", 0.04)):
        _cloud(d, name, SMALL + shift)
    (d / "one.txt").write_text("a.npy b.npy\n")
    (d / "two.txt").write_text("x.npy y.npy\n")  # the same key (scene/0_1), other files
    out = d / "run"
    assert _run(["batch", str(d / "one.txt"), "--out", str(out)], capsys)[0] == 0
    code, lines = _run(["batch", str(d / "two.txt"), "--out", str(out)], capsys)
    T = _est_rows(out / d.name / "est.log")[(0, 1)]
    assert code == 0 and (T[0, 3], T[1, 3]) == (_digest_of(d / "x.npy"), _digest_of(d / "y.npy")), lines
    return code, [ln for ln in lines if "again" in ln][0]


def _batch_setting_changed(d: Path, capsys, monkeypatch):
    import riga.batch.executors as ex

    monkeypatch.setattr(ex, "_Worker", FakeWorker)
    folder = _folder(d, 2)
    out = str(d / "run")
    assert _run(["batch", folder, "--out", out], capsys)[0] == 0
    code, lines = _run(["batch", folder, "--out", out, "--seed", "7"], capsys)
    assert code == 0 and any("1 to register, 1 of them again" in ln for ln in lines), lines
    code, lines = _run(["batch", folder, "--out", out, "--seed", "7", "--threads", "2"], capsys)
    assert code == 0 and any("1 already stored, 0 to register" in ln for ln in lines), lines  # threads: same result
    return code, "a changed --seed (or preset, weights, estimator, voxel) registers the pair again"


def _batch_nan_row(d: Path, capsys, monkeypatch):
    import riga.batch.executors as ex

    monkeypatch.setattr(ex, "_Worker", FakeWorker)
    folder = _folder(d, 3)
    out = d / "run"
    assert _run(["batch", folder, "--out", str(out)], capsys)[0] == 0
    db = sqlite3.connect(out / "results.sqlite")
    db.execute("UPDATE results SET transformation = ? WHERE i = 0 AND j = 1",
               (json.dumps([[float("nan")] * 4] * 4),))
    db.execute("UPDATE results SET transformation = '{{not json' WHERE i = 0 AND j = 2")
    db.commit()
    db.close()
    code, lines = _run(["batch", folder, "--out", str(out)], capsys)
    rows = _est_rows(out / "scans" / "est.log")
    assert code == 0 and any("1 already stored, 2 to register" in ln for ln in lines), lines
    assert sorted(rows) == [(0, 1), (0, 2), (1, 2)] and all(np.isfinite(T).all() for T in rows.values())
    return code, "rows with a NaN or unreadable transform are registered again; est.log holds only finite matrices"


def _batch_foreign(sql: str, pattern: str):
    def run(d: Path, capsys, monkeypatch):
        out = d / "run"
        out.mkdir()
        db = sqlite3.connect(out / "results.sqlite")
        db.executescript(sql)
        db.commit()
        db.close()
        return _refused(lambda d: ["batch", _folder(d, 2), "--out", str(out), *OBJ], pattern)(d, capsys, monkeypatch)
    return run


def _evaluate_counts_failure(R: np.ndarray):
    def run(d: Path, capsys, monkeypatch):
        code, lines = _run([*_est(d, R), "--keep-first"], capsys)
        assert code == 0 and any("not rigid motions: counted as failures" in ln for ln in lines), lines
        return code, lines[0]
    return run


def _evaluate_recall(d: Path, capsys, monkeypatch):
    from riga.evaluation.evaluate import evaluate_registration_recall

    for R, name in ((1.02 * np.eye(3), "scaled"), (np.diag([1.0, 1.0, -1.0]), "mirrored")):
        _est(d / name, R)
        res = evaluate_registration_recall(d / name / "gt", d / name / "est", drop_first=False)
        assert res.mean_recall == 0.0 and res.n_not_rigid == 1, name
    _est(d / "rigid", np.eye(3))
    assert evaluate_registration_recall(d / "rigid" / "gt", d / "rigid" / "est", drop_first=False).mean_recall == 1.0
    return 0, "recall 0 % for the scaled and the mirrored estimate (100 % for the same pair as a rigid motion)"


@dataclass(frozen=True)
class Case:
    id: str
    group: str
    what: str
    run: Callable  # (scratch folder, capsys, monkeypatch) -> (exit code, the line or outcome)


CASES = [
    # crashes and hangs
    Case("restarts-1e9", "command crashes and hangs", "`riga register S T --restarts 1000000000` (ran forever)",
         _refused(lambda d: ["register", _cloud(d), _cloud(d), "--restarts", "1000000000"],
                  r"--restarts must be an integer in \[1, 64\]")),
    # tracebacks
    Case("preset-latin1", "command tracebacks", "`--preset` YAML in Latin-1",
         _refused(lambda d: ["register", _cloud(d), _cloud(d), "--preset", _latin1_yaml(d)], r"is not UTF-8 text")),
    Case("preset-binary", "command tracebacks", "`--preset` a binary file",
         _refused(lambda d: ["register", _cloud(d), _cloud(d), "--preset", _binary(d, "b.yaml")], r"is not UTF-8 text")),
    Case("train-config-latin1", "command tracebacks", "`riga train --config` in Latin-1",
         _refused(lambda d: ["train", "--config", _latin1_yaml(d), "--out", str(d / "run")], r"is not UTF-8 text")),
    Case("pairs-latin1", "command tracebacks", "`riga batch PAIRS`, a pair list in Latin-1",
         _refused(lambda d: ["batch", _latin1_list(d), "--out", str(d / "o")], r"pair list .* is not UTF-8 text")),
    Case("preset-nested-flow", "command tracebacks", "`--preset` YAML nested 100,000 deep (`[[[...]]]`)",
         _refused(lambda d: ["register", _cloud(d), _cloud(d), "--preset", _nested(d, "deep.yaml")],
                  r"nested more than 64 levels deep")),
    Case("preset-nested-block", "command tracebacks", "`--preset` YAML of 200 nested mappings",
         _refused(lambda d: ["register", _cloud(d), _cloud(d), "--preset", _nested_yaml_block(d)],
                  r"nested more than 64 levels deep")),
    Case("pairs-json-nested", "command tracebacks", "`riga batch pairs.json` nested 100,000 deep",
         _refused(lambda d: ["batch", _nested(d, "pairs.json"), "--out", str(d / "o")], r"nested more than 64")),
    Case("transform-json-nested", "command tracebacks", "`riga visualize --transform T.json` nested 100,000 deep",
         _refused(lambda d: ["visualize", _cloud(d), _cloud(d), "--transform", _nested(d, "T.json"), "--out",
                             str(d / "v")], r"nested more than 64")),
    Case("demo-seed-negative", "command tracebacks", "`riga demo --seed -5`",
         _refused(lambda d: ["demo", "--seed", "-5"], r"--seed must be in \[0, 2\*\*32\)")),
    *[Case(f"{cmd}-out-{where}", "command tracebacks", f"`riga {cmd} --out` {what}",
           _refused(lambda d, cmd=cmd, mk=mk: {
               "batch": ["batch", _folder(d, 2), "--out", mk(d)],
               "map": ["map", *[str(p) for p in sorted(Path(_folder(d, 2)).iterdir())], "--out", mk(d)],
               "benchmark": ["benchmark", "--out", mk(d), "--limit", "1"]}[cmd], pattern))
      for cmd in ("batch", "map", "benchmark")
      for where, what, mk, pattern in (
          ("file", "onto an existing file", lambda d: _file(d), r"--out: .* exists and is not a folder"),
          ("under-file", "under a file", lambda d: _file(d) + "/sub", r"--out: .*file.txt is not a folder"),
          ("proc", "under /proc", lambda d: "/proc/riga-out", r"--out: cannot write into /proc"))],
    Case("map-html-before-work", "command tracebacks", "`riga map --html` into /proc: refused before registering",
         _refused(lambda d: ["map", *[str(p) for p in sorted(Path(_folder(d, 2)).iterdir())], "--out",
                             str(d / "m"), "--html", "/proc/riga.html"], r"--html: cannot write into /proc")),
    Case("visualize-html-before-work", "command tracebacks",
         "`riga visualize --register --html` into /proc: refused before registering",
         _refused(lambda d: ["visualize", _cloud(d), _cloud(d), "--register", "--html", "/proc/riga.html"],
                  r"--html: cannot write into /proc")),
    Case("store-foreign-table", "command tracebacks", "`riga batch --out` holding a foreign `results` table",
         _batch_foreign("CREATE TABLE results (a, b);", r"not a riga results store \(its results table has the columns a, b\)")),
    Case("store-other-tables", "command tracebacks", "`riga batch --out` holding another program's SQLite file",
         _batch_foreign("CREATE TABLE users (id INTEGER);", r"not a riga results store \(it holds the tables users\)")),
    Case("map-one-scan", "command tracebacks", "`riga map` with one scan (no `--quiet`)",
         _refused(lambda d: ["map", _cloud(d), "--out", str(d / "m")], r"needs at least two scans, got 1")),
    Case("map-garbage", "command tracebacks", "`riga map` with a garbage file (no `--quiet`)",
         _refused(lambda d: ["map", _cloud(d), _file(d, "g.ply"), "--out", str(d / "m"), *OBJ],
                  r"could not read scan 1 .*g.ply")),
    Case("map-voxel-large", "command tracebacks", "`riga map --map-voxel 0.5` on 1 m scans",
         _refused(lambda d: ["map", *[str(p) for p in sorted(Path(_folder(d, 2)).iterdir())], "--out", str(d / "m"),
                             "--map-voxel", "0.5", *OBJ], r"--map-voxel 0.5 is too large for scans of extent")),
    Case("gt-zero-matrix", "command tracebacks", "`riga evaluate` with a gt.log of zero matrices",
         _refused(lambda d: ["evaluate", *sum(zip(("--gt", "--est"), _gt(d, ZERO4)), ())],
                  r"gt.log record 0 \(pair 0 2\) is not a rigid motion")),
    # silent wrong answers
    Case("out-dev-null", "command silent wrong answers", "`--out-transform` a character device such as /dev/null "
         "(was replaced by a file)",
         _dev_null),
    Case("out-fifo", "command silent wrong answers", "`--out-transform FIFO` (was replaced by a file)", _fifo),
    Case("out-symlink", "command silent wrong answers", "`--out-transform` a symbolic link (was replaced)", _symlink),
    Case("two-outputs-one-path", "command silent wrong answers", "`--out-transform X.npy --out-aligned X.npy`",
         _refused(lambda d: ["register", _cloud(d), _cloud(d), "--out-transform", str(d / "X.npy"), "--out-aligned",
                             str(d / "X.npy")], r"--out-transform and --out-aligned name the same file")),
    Case("outdoor-on-indoor", "command silent wrong answers", "`--preset outdoor` on a 3DMatch fragment",
         _outdoor_on_indoor),
    Case("batch-added-scan", "command silent wrong answers", "a scan added to a batch folder, then a rerun",
         _batch_added_scan),
    Case("batch-other-list", "command silent wrong answers", "another pair list into the same `--out`",
         _batch_other_list),
    Case("batch-setting", "command silent wrong answers", "the same batch with another `--seed`",
         _batch_setting_changed),
    Case("batch-nan-row", "command silent wrong answers", "a NaN (or torn) transform in the results store",
         _batch_nan_row),
    Case("batch-self-pair", "command silent wrong answers", "a pair list line `a.npy a.npy`",
         _refused(lambda d: ["batch", str((d / "self.txt", (d / "self.txt").write_text(
             f"{_cloud(d, 'a.npy')} a.npy\n"))[0]), "--out", str(d / "o")], r"a.npy is paired with itself")),
    Case("map-same-scan-twice", "command silent wrong answers", "`riga map a a`",
         _refused(lambda d: ["map", _cloud(d), _cloud(d), "--out", str(d / "m")], r"is given twice")),
    Case("map-loops-nan", "command silent wrong answers", "`riga map --loops spatial:nan`",
         _refused(lambda d: ["map", _cloud(d), _cloud(d, "b.npy", SMALL + 0.01), "--out", str(d / "m"), "--loops",
                             "spatial:nan"], r"the distance must be a finite number")),
    Case("map-loops-window-0", "command silent wrong answers", "`riga map --loops window:0`",
         _refused(lambda d: ["map", _cloud(d), _cloud(d, "b.npy", SMALL + 0.01), "--out", str(d / "m"), "--loops",
                             "window:0"], r"window needs a whole number of scans >= 1")),
    Case("evaluate-scaled", "command silent wrong answers", "`riga evaluate`, an est.log rotation scaled by 1.02",
         _evaluate_counts_failure(1.02 * np.eye(3))),
    Case("evaluate-mirrored", "command silent wrong answers", "`riga evaluate`, an est.log with a mirrored axis",
         _evaluate_counts_failure(np.diag([1.0, 1.0, -1.0]))),
    Case("evaluate-recall", "command silent wrong answers", "recall of a scaled or mirrored estimate",
         _evaluate_recall),
    # partial outputs
    Case("dev-full", "command partial outputs", "`--out-transform F.txt > /dev/full` (F.txt was written)", _dev_full),
    Case("map-no-edges", "command partial outputs", "`riga map a.npy plane.npy` (wrote a map from identity poses)",
         _map_no_edges),
]


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_hostile_command(case, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, line = case.run(tmp_path, capsys, monkeypatch)
    row = {"id": case.id, "group": case.group, "input": case.what, "code": code,
           "message": line.replace(str(tmp_path), "<tmp>").replace(str(ROOT), "<riga>")}
    RESULTS[case.id] = row
    out = os.environ.get("RIGA_RELIABILITY_JSON")
    if out:
        with open(out, "a", encoding="utf-8") as fh:
            fh.write(json.dumps(row) + "\n")


@pytest.mark.timeout(120)
def test_unreachable_ray_cluster_fails_in_bounded_time(tmp_path):
    """`--ray 127.0.0.1:1` waited for minutes in Ray's retries: now one line, exit 2, well under 15 s."""
    pytest.importorskip("ray")
    folder = _folder(tmp_path, 2)
    t = time.perf_counter()
    p = _shell(f"{sys.executable} -m riga.cli batch {folder} --out {tmp_path / 'o'} --ray 127.0.0.1:1 --quiet",
               tmp_path, timeout=60)
    seconds = time.perf_counter() - t
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert p.returncode == 2 and len(lines) == 1 and "no Ray cluster answers there" in lines[0], p.stderr
    assert seconds < 15, seconds
    assert not (tmp_path / "o").exists()
    RESULTS["ray-unreachable"] = row = {"id": "ray-unreachable", "group": "command crashes and hangs",
                                       "input": "`riga batch … --ray 127.0.0.1:1` (waited past 120 s)", "code": 2,
                                       "message": lines[0].replace(str(tmp_path), "<tmp>")}
    out = os.environ.get("RIGA_RELIABILITY_JSON")
    if out:
        with open(out, "a", encoding="utf-8") as fh:
            fh.write(json.dumps(row) + "\n")


def test_commands_doc_is_current():
    text = DOC.read_text(encoding="utf-8")
    stale = [r["id"] for r in RESULTS.values() if f"| {r['code']} | {r['message'].replace('|', '/')} |" not in text]
    assert not stale, f"docs/reliability.md is stale for {stale}: run python benchmarks/reliability_table.py"
