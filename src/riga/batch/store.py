"""The results store of a batch: one SQLite file (standard library), one row per pair.

Why SQLite and not JSONL: each result is committed in its own transaction (rollback
journal, ``synchronous=FULL``), so a process killed at any instant (SIGKILL included)
leaves every committed row intact and no half-written one; the pair key is the
PRIMARY KEY, so a pair can never be stored twice, and "redo the failed ones" is an
UPDATE, not a rewrite of the file. A JSONL file needs the same care by hand (a torn
last line after a kill, duplicates after a rerun, compaction); SQLite gives it for free
and the file stays readable with any SQLite client.
"""

from __future__ import annotations

import json
import sqlite3
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from riga.batch.pairs import PairJob
from riga.errors import InputError

_SCHEMA = """
CREATE TABLE IF NOT EXISTS results (
    key TEXT PRIMARY KEY,
    scene TEXT NOT NULL, i INTEGER NOT NULL, j INTEGER NOT NULL, n INTEGER NOT NULL,
    source TEXT NOT NULL, target TEXT NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('ok', 'failed')),
    transformation TEXT, success INTEGER, fitness REAL, num_inliers INTEGER, inlier_ratio REAL,
    error TEXT, seconds REAL, worker TEXT, finished_at REAL
)"""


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


class ResultStore:
    """``ResultStore(path)`` opens (or creates) the SQLite results file of a batch."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        try:
            self._db = sqlite3.connect(str(self.path), timeout=30.0, isolation_level=None)
            self._db.execute("PRAGMA synchronous=FULL")
            self._db.execute(_SCHEMA)
        except sqlite3.DatabaseError as exc:
            raise InputError(f"{self.path}: not a riga results store ({exc})") from exc

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> "ResultStore":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def put(self, r: PairResult) -> None:
        """Store one result in its own committed transaction (replaces an earlier row of the pair)."""
        j = r.job
        T = None if r.transformation is None else json.dumps(np.asarray(r.transformation, dtype=float).tolist())
        with self._db:
            self._db.execute("BEGIN IMMEDIATE")
            self._db.execute(
                "INSERT OR REPLACE INTO results VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)",
                (j.key, j.scene, j.i, j.j, j.n, j.source, j.target, r.status, T,
                 None if r.success is None else int(r.success), r.fitness, r.num_inliers, r.inlier_ratio,
                 r.error, r.seconds, r.worker, time.time()))

    def statuses(self) -> dict[str, str]:
        """key -> status of every stored pair."""
        return dict(self._db.execute("SELECT key, status FROM results"))

    def results(self) -> list[PairResult]:
        """Every stored result, ordered by scene, i, j."""
        rows = self._db.execute(
            "SELECT scene, i, j, n, source, target, status, transformation, success, fitness, num_inliers, "
            "inlier_ratio, error, seconds, worker FROM results ORDER BY scene, i, j").fetchall()
        out = []
        for (scene, i, j, n, s, t, status, T, ok, fit, ninl, ir, err, sec, worker) in rows:
            out.append(PairResult(PairJob(scene, i, j, n, s, t), status,
                                  None if T is None else np.asarray(json.loads(T), dtype=np.float64),
                                  None if ok is None else bool(ok), fit, ninl, ir, err, sec or 0.0, worker or ""))
        return out

    def count(self) -> int:
        return int(self._db.execute("SELECT COUNT(*) FROM results").fetchone()[0])


def pending(jobs: list[PairJob], store: ResultStore, redo_failed: bool = False) -> list[PairJob]:
    """The jobs the store has no result for (and the failed ones with ``redo_failed``)."""
    done = store.statuses()
    return [j for j in jobs if j.key not in done or (redo_failed and done[j.key] == "failed")]


def write_est_logs(results: list[PairResult], out_dir: str | Path) -> list[Path]:
    """``<out_dir>/<scene>/est.log`` (3DMatch format) of every registered pair; failed pairs
    are left out (the evaluation counts them as misses). Returns the files written."""
    from riga.data.logio import LogRecord, write_log

    by_scene: dict[str, list[LogRecord]] = {}
    for r in results:
        if r.status == "ok" and r.transformation is not None:
            by_scene.setdefault(r.job.scene, []).append(LogRecord(r.job.i, r.job.j, r.job.n, r.transformation))
    paths = []
    for scene, recs in sorted(by_scene.items()):
        d = Path(out_dir) / scene
        d.mkdir(parents=True, exist_ok=True)
        recs.sort(key=lambda r: (r.i, r.j))
        write_log(d / "est.log", recs)
        paths.append(d / "est.log")
    return paths
