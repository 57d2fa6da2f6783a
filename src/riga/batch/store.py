"""The results store of a batch: one SQLite file (standard library), one row per pair.

Why SQLite and not JSONL: each result is committed in its own transaction (rollback
journal, ``synchronous=FULL``), so a process killed at any instant (SIGKILL included)
leaves every committed row intact and no half-written one; the pair key is the
PRIMARY KEY, so a pair can never be stored twice, and "redo the failed ones" is an
UPDATE, not a rewrite of the file. A JSONL file needs the same care by hand (a torn
last line after a kill, duplicates after a rerun, compaction); SQLite gives it for free
and the file stays readable with any SQLite client.

A row counts as done only for the same work: the SHA-256 of both files' bytes and of the
settings (:func:`settings_digest`) are stored with it, so a changed scan, a different pair
list under the same keys or another preset registers the pair again (:func:`pending`). A
row whose transform is not a finite 4x4 is never trusted. A file that is not a store of
this schema (:data:`SCHEMA`) is refused, never altered; a store of the first schema
(no digests) is upgraded in place, its rows then count as changed.
"""

from __future__ import annotations

import hashlib
import json
import math
import sqlite3
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from riga.batch.pairs import PairJob
from riga.errors import InputError

SCHEMA = "riga-batch-2"
_COLUMNS_1 = ["key", "scene", "i", "j", "n", "source", "target", "status", "transformation", "success", "fitness",
              "num_inliers", "inlier_ratio", "error", "seconds", "worker", "finished_at"]
_DIGESTS = ["source_sha256", "target_sha256", "settings_sha256"]
_TABLE = """
CREATE TABLE results (
    key TEXT PRIMARY KEY,
    scene TEXT NOT NULL, i INTEGER NOT NULL, j INTEGER NOT NULL, n INTEGER NOT NULL,
    source TEXT NOT NULL, target TEXT NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('ok', 'failed')),
    transformation TEXT, success INTEGER, fitness REAL, num_inliers INTEGER, inlier_ratio REAL,
    error TEXT, seconds REAL, worker TEXT, finished_at REAL,
    source_sha256 TEXT, target_sha256 TEXT, settings_sha256 TEXT
)"""
_META = "CREATE TABLE riga_meta (name TEXT PRIMARY KEY, value TEXT NOT NULL)"


@dataclass
class PairResult:
    """A stored record. ``status`` is ``ok`` (registered; ``success`` is the result's own
    indicator) or ``failed`` (the pair could not be registered; ``error`` says why)."""

    job: PairJob
    status: str
    transformation: np.ndarray | None = None  # (4, 4) source -> target
    success: bool | None = None
    fitness: float | None = None
    num_inliers: int | None = None
    inlier_ratio: float | None = None
    error: str | None = None
    seconds: float = 0.0
    worker: str = ""
    information: np.ndarray | None = None  # (6, 6), when asked for (not stored)


def settings_digest(settings: dict, files: tuple[str | None, ...] = ()) -> str:
    """SHA-256 of the settings that decide a result (a JSON-able dict) and of the bytes of the
    files they name (a preset YAML, a weights file)."""
    from riga.batch.pairs import file_digest

    h = hashlib.sha256(json.dumps(settings, sort_keys=True, default=str).encode())
    for f in files:
        h.update(b"\0" + (file_digest(f) or "-").encode() if f else b"\0")
    return h.hexdigest()


def valid_matrix(T) -> np.ndarray | None:
    """``T`` as a finite (4, 4) float64 array, or None."""
    try:
        M = np.asarray(T, dtype=np.float64)
    except (TypeError, ValueError):
        return None
    return M if M.shape == (4, 4) and np.isfinite(M).all() else None


def _parse_matrix(text) -> np.ndarray | None:
    if text is None:
        return None
    try:
        return valid_matrix(json.loads(text))
    except (ValueError, TypeError, RecursionError):
        return None


class ResultStore:
    """``ResultStore(path)`` opens (or creates) the SQLite results file of a batch."""

    def __init__(self, path: str | Path, settings: str | None = None) -> None:
        self.path = Path(path)
        self.settings = settings
        try:
            self._db = sqlite3.connect(str(self.path), timeout=30.0, isolation_level=None)
            self._db.execute("PRAGMA synchronous=FULL")
            self._open_schema()
        except sqlite3.DatabaseError as exc:
            with_db = getattr(self, "_db", None)
            if with_db is not None:
                with_db.close()
            raise InputError(f"{self.path}: not a riga results store ({exc})") from None

    def _open_schema(self) -> None:
        db = self._db
        db.execute("BEGIN IMMEDIATE")  # two batches opening one new store: one creates it
        try:
            tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            if not tables:
                db.execute(_TABLE)
                db.execute(_META)
                db.execute("INSERT INTO riga_meta VALUES ('schema', ?)", (SCHEMA,))
            elif tables == {"results", "riga_meta"}:
                row = db.execute("SELECT value FROM riga_meta WHERE name = 'schema'").fetchone()
                columns = self._columns()
                if row is None or row[0] != SCHEMA or columns != _COLUMNS_1 + _DIGESTS:
                    raise InputError(f"{self.path}: a results store of another schema "
                                     f"({row[0] if row else 'unnamed'}; this riga reads {SCHEMA}); use another --out")
            elif tables == {"results"} and self._columns() == _COLUMNS_1:  # the first schema: add the digests
                for c in _DIGESTS:
                    db.execute(f"ALTER TABLE results ADD COLUMN {c} TEXT")
                db.execute(_META)
                db.execute("INSERT INTO riga_meta VALUES ('schema', ?)", (SCHEMA,))
            elif "results" in tables:
                raise InputError(f"{self.path}: not a riga results store (its results table has the columns "
                                 f"{', '.join(self._columns())[:200]}); use another --out")
            else:
                raise InputError(f"{self.path}: not a riga results store (it holds the tables "
                                 f"{', '.join(sorted(tables))[:200]}); use another --out")
            db.execute("COMMIT")
        except BaseException:
            db.execute("ROLLBACK")
            raise

    def _columns(self) -> list[str]:
        return [r[1] for r in self._db.execute("PRAGMA table_info(results)")]

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> "ResultStore":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def put(self, r: PairResult) -> None:
        """Store one result in its own committed transaction (replaces an earlier row of the pair).
        An ``ok`` result without a finite 4x4 transform is stored as failed."""
        j = r.job
        T = None
        if r.status == "ok":
            M = valid_matrix(r.transformation)
            if M is None:
                r = PairResult(j, "failed", error="the registration returned no finite 4x4 transform",
                               seconds=r.seconds, worker=r.worker)
            else:
                T = json.dumps(M.tolist())
        num = [None if v is None or not math.isfinite(float(v)) else float(v) for v in (r.fitness, r.inlier_ratio)]
        with self._db:
            self._db.execute("BEGIN IMMEDIATE")
            self._db.execute(
                "INSERT OR REPLACE INTO results VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)",
                (j.key, j.scene, j.i, j.j, j.n, j.source, j.target, r.status, T,
                 None if r.success is None else int(r.success), num[0], r.num_inliers, num[1],
                 r.error, r.seconds, r.worker, time.time(), j.source_digest, j.target_digest, self.settings))

    def statuses(self) -> dict[str, str]:
        """key -> status of every stored pair."""
        return dict(self._db.execute("SELECT key, status FROM results"))

    def _rows(self):
        return self._db.execute(
            "SELECT scene, i, j, n, source, target, status, transformation, success, fitness, num_inliers, "
            "inlier_ratio, error, seconds, worker, source_sha256, target_sha256, settings_sha256 "
            "FROM results ORDER BY scene, i, j").fetchall()

    def results(self) -> list[PairResult]:
        """Every stored result whose record is whole (an ``ok`` row holds a finite 4x4), ordered by scene, i, j."""
        out = []
        for row in self._rows():
            r = _result(row)
            if r is not None:
                out.append(r)
        return out

    def done(self) -> dict[str, tuple[str, str | None, str | None, str | None]]:
        """key -> (status, source digest, target digest, settings digest) of every whole record."""
        out = {}
        for row in self._rows():
            r = _result(row)
            if r is not None:
                out[r.job.key] = (r.status, row[15], row[16], row[17])
        return out

    def count(self) -> int:
        return int(self._db.execute("SELECT COUNT(*) FROM results").fetchone()[0])


def _result(row) -> PairResult | None:
    (scene, i, j, n, s, t, status, T, ok, fit, ninl, ir, err, sec, worker, sd, td, _st) = row
    M = _parse_matrix(T)
    if status == "ok" and M is None:
        return None  # a torn or tampered record: never trusted, registered again
    if not all(type(v) is int for v in (i, j, n)) or status not in ("ok", "failed"):
        return None  # fragment ids a foreign writer put there: not a record of this store
    try:
        job = PairJob(str(scene), i, j, n, str(s), str(t), source_digest=sd, target_digest=td)
        return PairResult(job, status, M, None if ok is None else bool(ok), fit, ninl, ir, err,
                          float(sec or 0.0), str(worker or ""))
    except (TypeError, ValueError, OverflowError):
        return None


def pending(jobs: list[PairJob], store: ResultStore, redo_failed: bool = False) -> list[PairJob]:
    """The jobs the store holds no result of the same work for (the same two files' bytes and
    the same settings), and the failed ones with ``redo_failed``."""
    done = store.done()
    out = []
    for j in jobs:
        rec = done.get(j.key)
        same = rec is not None and (rec[1], rec[2], rec[3]) == (j.source_digest, j.target_digest, store.settings)
        if not same or (redo_failed and rec[0] == "failed"):
            out.append(j)
    return out


def write_est_logs(results: list[PairResult], out_dir: str | Path) -> list[Path]:
    """``<out_dir>/<scene>/est.log`` (3DMatch format) of every registered pair; failed pairs
    are left out (the evaluation counts them as misses). Returns the files written."""
    from riga.atomic import make_dirs
    from riga.data.logio import LogRecord, write_log

    by_scene: dict[str, list[LogRecord]] = {}
    for r in results:
        M = valid_matrix(r.transformation) if r.status == "ok" else None
        if M is not None:
            scene = r.job.scene if r.job.scene not in ("", ".", "..") and "/" not in r.job.scene else "scene"
            by_scene.setdefault(scene, []).append(LogRecord(r.job.i, r.job.j, r.job.n, M))
    paths = []
    for scene, recs in sorted(by_scene.items()):
        d = make_dirs(Path(out_dir) / scene)
        recs.sort(key=lambda r: (r.i, r.j))
        write_log(d / "est.log", recs)
        paths.append(d / "est.log")
    return paths
