"""Read and write 3DMatch trajectory (``.log``) and information (``.info``) files.

A ``.log`` holds per record a header line ``i j n`` (fragment ids and the number of
fragments) followed by 4 lines of a 4×4 matrix; in gt.log that matrix maps fragment j
into fragment i's frame. A ``.info`` holds per record ``i j n`` followed by 6 lines of a
6×6 information matrix. Two number formats occur in the wild and both round-trip
byte-exactly through :func:`read_log` / :func:`write_log` (pick with ``fmt``):

* ``"3dmatch"`` -- the official toolbox (MATLAB ``fprintf``): header ``"%d\\t %d\\t %d\\t\\n"``,
  rows ``"%15.8e\\t %15.8e\\t ... %15.8e\\t\\n"`` (3DMatch benchmark gt.log / gt.info).
* ``"predator"`` -- Predator / CoFiNet: header ``"%d\\t%d\\t%d\\n"``, rows of ``"%.12f"`` joined
  by tabs (3DLoMatch gt files, every ``est.log``).

``gt_overlap.log`` lines are ``i,j,overlap``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from riga.errors import InputError

__all__ = [
    "LogRecord",
    "InfoRecord",
    "OverlapRecord",
    "FORMATS",
    "read_log",
    "read_info",
    "read_gt_overlap",
    "write_log",
    "write_info",
    "detect_format",
]

FORMATS = ("3dmatch", "predator")


@dataclass(eq=False)
class LogRecord:
    """One trajectory record: fragments ``i``, ``j`` of ``n`` and the (4, 4) ``matrix``."""

    i: int
    j: int
    n: int
    matrix: np.ndarray

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, LogRecord):
            return NotImplemented
        return (self.i, self.j, self.n) == (other.i, other.j, other.n) and np.array_equal(
            self.matrix, other.matrix
        )


@dataclass(eq=False)
class InfoRecord:
    """One information record: fragments ``i``, ``j`` of ``n`` and the (6, 6) ``info``."""

    i: int
    j: int
    n: int
    info: np.ndarray

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, InfoRecord):
            return NotImplemented
        return (self.i, self.j, self.n) == (other.i, other.j, other.n) and np.array_equal(
            self.info, other.info
        )


@dataclass(frozen=True)
class OverlapRecord:
    """One ``gt_overlap.log`` line: fragments ``i``, ``j`` and their overlap ratio."""

    i: int
    j: int
    overlap: float


def _read_lines(path: str | os.PathLike) -> list[str]:
    p = Path(path)
    if not p.is_file():
        raise InputError(f"file not found: {p}")
    try:
        text = p.read_text()
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"cannot read {p}: {e}") from e
    lines = text.splitlines()
    while lines and not lines[-1].strip():
        lines.pop()
    return lines


def _read_blocks(path: str | os.PathLike, dim: int) -> list[tuple[int, int, int, np.ndarray]]:
    lines = _read_lines(path)
    if len(lines) % (dim + 1):
        raise InputError(
            f"{path}: {len(lines)} lines is not a whole number of records "
            f"(each is a header 'i j n' and {dim} rows of {dim} numbers)"
        )
    out = []
    for r in range(0, len(lines), dim + 1):
        head = lines[r].split()
        try:
            if len(head) != 3:
                raise ValueError
            i, j, n = (int(h) for h in head)
        except ValueError:
            raise InputError(f"{path}, line {r + 1}: expected a header 'i j n', got {lines[r]!r}") from None
        rows = []
        for k in range(1, dim + 1):
            vals = lines[r + k].split()
            try:
                if len(vals) != dim:
                    raise ValueError
                rows.append([float(v) for v in vals])
            except ValueError:
                raise InputError(
                    f"{path}, line {r + k + 1}: expected {dim} numbers, got {lines[r + k]!r}"
                ) from None
        M = np.array(rows, dtype=np.float64)
        if not np.isfinite(M).all():
            raise InputError(f"{path}, record at line {r + 1} (pair {i} {j}): the matrix holds NaN or inf")
        out.append((i, j, n, M))
    return out


def read_log(path: str | os.PathLike) -> list[LogRecord]:
    """Read a 3DMatch trajectory file (gt.log / est.log) into :class:`LogRecord` s.

    Raises:
        InputError: missing/unreadable file or malformed records.
    """
    return [LogRecord(i, j, n, M) for i, j, n, M in _read_blocks(path, 4)]


def read_info(path: str | os.PathLike) -> list[InfoRecord]:
    """Read a 3DMatch information file (gt.info) into :class:`InfoRecord` s.

    Raises:
        InputError: missing/unreadable file or malformed records.
    """
    return [InfoRecord(i, j, n, M) for i, j, n, M in _read_blocks(path, 6)]


def read_gt_overlap(path: str | os.PathLike) -> list[OverlapRecord]:
    """Read a ``gt_overlap.log`` (lines ``i,j,overlap``)."""
    out = []
    for k, line in enumerate(_read_lines(path)):
        parts = line.strip().split(",")
        try:
            if len(parts) != 3:
                raise ValueError
            out.append(OverlapRecord(int(parts[0]), int(parts[1]), float(parts[2])))
        except ValueError:
            raise InputError(f"{path}, line {k + 1}: expected 'i,j,overlap', got {line!r}") from None
    return out


def detect_format(path: str | os.PathLike) -> str:
    """Which of :data:`FORMATS` a .log/.info file is written in (by its first header line)."""
    lines = _read_lines(path)
    if not lines:
        raise InputError(f"{path}: empty file")
    return "3dmatch" if "\t " in lines[0] else "predator"


def _format_block(i: int, j: int, n: int, M: np.ndarray, fmt: str) -> str:
    if fmt == "3dmatch":
        s = f"{i:d}\t {j:d}\t {n:d}\t\n"
        for row in M:
            s += "\t ".join(f"{v:15.8e}" for v in row) + "\t\n"
    elif fmt == "predator":
        s = f"{i:d}\t{j:d}\t{n:d}\n"
        for row in M:
            s += "\t".join(f"{v:.12f}" for v in row) + "\n"
    else:
        raise InputError(f"unknown log format {fmt!r}; use one of {FORMATS}")
    return s


def _write(path, blocks: Iterable[tuple[int, int, int, np.ndarray]], dim: int, fmt: str) -> None:
    parts = []
    for i, j, n, M in blocks:
        M = np.asarray(M, dtype=np.float64)
        if M.shape != (dim, dim):
            raise InputError(f"record ({i}, {j}): expected a ({dim}, {dim}) matrix, got {M.shape}")
        parts.append(_format_block(int(i), int(j), int(n), M, fmt))
    from riga.atomic import atomic_write_text

    atomic_write_text(path, "".join(parts))


def write_log(path: str | os.PathLike, records: Sequence[LogRecord], fmt: str = "3dmatch") -> None:
    """Write :class:`LogRecord` s as a trajectory file in ``fmt`` (see module docstring).

    ``fmt="predator"`` writes what Predator/CoFiNet evaluators expect for est.log.
    """
    _write(path, ((r.i, r.j, r.n, r.matrix) for r in records), 4, fmt)


def write_info(path: str | os.PathLike, records: Sequence[InfoRecord], fmt: str = "3dmatch") -> None:
    """Write :class:`InfoRecord` s as an information file in ``fmt``."""
    _write(path, ((r.i, r.j, r.n, r.info) for r in records), 6, fmt)
