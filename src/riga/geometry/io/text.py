"""Text clouds: ``.xyz`` (x y z, further columns ignored), ``.xyzn`` (x y z nx ny nz)
and ``.pts`` (x y z ..., each block of rows optionally led by a line holding its
point count, as Leica's exports write them).

Columns are separated by whitespace or commas; ``.`` is the decimal mark. A
file whose numbers carry decimal commas (``12,34<TAB>5,67``) is refused: read
with commas as separators it would give twice the columns, silently wrong.
"""

from __future__ import annotations

import io as _io
import re
from pathlib import Path

import numpy as np

from riga.errors import InputError
from riga.geometry.cloud import PointCloud
from riga.geometry.io._base import decode_text, finish, first_line

_COUNT = re.compile(r"\s*\+?\d+\s*")
_INNER_COMMA = re.compile(r"\d,\d")  # a comma with no space on either side, between digits
_BARE_GAP = re.compile(r"[^,;\s][ \t]+[^,;\s]|;")  # whitespace (or ';') separating columns on its own


def load_text(path: Path, ext: str, label: str, use_file_normals: bool, extra: dict) -> PointCloud:
    """The cloud of an ``.xyz`` / ``.xyzn`` / ``.pts`` file (see the module docstring)."""
    table = read_text_table(path, label, counted=(ext == ".pts"))
    need = 6 if ext == ".xyzn" else 3
    if table.shape[1] < need:
        what = "x y z nx ny nz" if need == 6 else "x y z"
        raise InputError(f"{label}: expected at least {need} columns ({what}), found {table.shape[1]}")
    normals = table[:, 3:6] if ext == ".xyzn" and use_file_normals else None
    return finish(label, table[:, :3], normals=normals, extra=extra)


def read_text_table(path: Path, label: str, *, counted: bool) -> np.ndarray:
    """Numeric columns (R, C<=6) float64 of a text file: comma or whitespace separated,
    '#' comments. With ``counted`` (``.pts``) a line holding one integer declares how many
    rows follow it; each such block must hold exactly that many rows."""
    text = decode_text(path.read_bytes(), label)
    if _INNER_COMMA.search(text) and _BARE_GAP.search(text):
        _refuse_decimal_commas(text, label)
    lines = [ln for ln in text.replace(",", " ").splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if counted and lines:
        lines = _counted_rows(lines, label)
    if not lines:
        raise InputError(f"{label} contains no points")
    ncols = min(len(ln.split()) for ln in lines)  # rows may carry extra columns
    if ncols < 3:
        raise InputError(f"{label}: expected at least 3 columns (x y z), found a row with {ncols}")
    use = min(ncols, 6)
    try:
        return np.loadtxt(_io.StringIO("\n".join(lines)), dtype=np.float64, usecols=range(use), ndmin=2)
    except ValueError as exc:
        raise InputError(f"could not read {label}: not numeric columns ({first_line(exc)})") from exc


def _refuse_decimal_commas(text: str, label: str) -> None:
    """Raise for the first data line where commas sit inside numbers and whitespace (or ';')
    separates the columns: decimal commas, which a comma-as-separator reading would split."""
    for number, line in enumerate(text.splitlines(), 1):
        body = line.strip()
        if body and not body.startswith("#") and _INNER_COMMA.search(body) and _BARE_GAP.search(body):
            raise InputError(
                f"could not read {label}: line {number} ({body[:40]!r}) has commas inside numbers and "
                "whitespace or ';' between them (decimal commas?); riga reads '.' as the decimal mark "
                "and ',' or whitespace between columns"
            )


def _counted_rows(lines: list[str], label: str) -> list[str]:
    """The data rows of a ``.pts`` file, each block checked against its count line."""
    heads = [i for i, ln in enumerate(lines) if _COUNT.fullmatch(ln)]
    if not heads:
        return lines  # no count line: every row is a point
    if heads[0] != 0:
        raise InputError(
            f"could not read {label}: a point-count line ({lines[heads[0]].strip()!r}) follows "
            f"{heads[0]} rows that no count line declares"
        )
    ends = heads[1:] + [len(lines)]
    for block, (start, end) in enumerate(zip(heads, ends), 1):
        declared, found = int(lines[start]), end - start - 1
        if declared != found:
            where = f"block {block} of its {len(heads)}" if len(heads) > 1 else "its count line"
            short = "the file is truncated" if found < declared else "the file holds more rows than it declares"
            raise InputError(
                f"could not read {label}: {short} ({where} declares {declared} points, {found} rows follow)"
            )
    if len(heads) == 1:
        return lines[1:]
    keep = np.ones(len(lines), dtype=bool)
    keep[heads] = False
    return [ln for ln, k in zip(lines, keep) if k]
