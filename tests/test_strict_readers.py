"""Strict readers (issue 40): a header that lies about its data, a text cloud with decimal
commas or a byte-order mark. Each row of ``REFUSED`` was accepted (a silently wrong
cloud) before its fix; each row of ``READ`` was refused or misread before its fix, or pins
a real writer's layout (PCL's page padding) that the new checks must keep accepting."""

from __future__ import annotations

import io
import warnings
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

import hostile_files as hf
from riga.errors import InputError
from riga.geometry.io import load_cloud

PTS = hf.CLOUD[:400]


def _npy(points: np.ndarray, declared_rows: int) -> bytes:
    """A .npy whose header declares ``declared_rows`` rows, followed by all of ``points``."""
    b = io.BytesIO()
    np.lib.format.write_array_header_1_0(b, {"descr": "<f8", "fortran_order": False, "shape": (declared_rows, 3)})
    return b.getvalue() + np.ascontiguousarray(points, dtype="<f8").tobytes()


def _pts(points: np.ndarray, count: int | None, blocks: int = 1) -> str:
    rows = [f"{x!r} {y!r} {z!r} 12 200 30 40" for x, y, z in points.tolist()]
    out = []
    for k, part in enumerate(np.array_split(np.arange(len(rows)), blocks)):
        declared = len(part) if count is None or k < blocks - 1 else count
        out += [str(declared)] + [rows[i] for i in part]
    return "\n".join(out) + "\n"


def _bc_pcd(d: Path, tail: Callable[[int], bytes]) -> bytes:
    """Open3D's binary_compressed PCD of PTS with ``tail(header length)`` appended."""
    raw = hf.write_pcd(d / "bc.pcd", PTS, "binary_compressed").read_bytes()
    header = raw.index(b"DATA binary_compressed\n") + len(b"DATA binary_compressed\n")
    return raw + tail(header)


def _binary_pcd(d: Path, extra: bytes) -> bytes:
    return hf.write_pcd(d / "b.pcd", PTS, "binary").read_bytes() + extra


def _text(points: np.ndarray, fmt: str) -> str:
    """Rows of ``fmt`` with every decimal point written as a comma."""
    return "".join(fmt.format(x, y, z).replace(".", ",") for x, y, z in points.tolist())


def _off_extra_lines(d: Path) -> str:
    """An OFF header declaring 8 vertices and no faces, over 12 vertex lines."""
    return "OFF\n8 0 0\n" + "".join(f"{x!r} {y!r} {z!r}\n" for x, y, z in PTS[:12].tolist())


# (id, file name, builder (scratch folder -> bytes or str), message the InputError must match)
REFUSED = [
    ("npy-header-half-its-data", "a.npy", lambda d: _npy(PTS, len(PTS) // 2),
     r"holds more data than its header declares \(its header declares shape \(200, 3\) of float64"),
    ("npy-header-one-row-short", "a.npy", lambda d: _npy(PTS, len(PTS) - 1), r"holds more data than its header"),
    ("npy-trailing-byte", "a.npy", lambda d: _npy(PTS, len(PTS)) + b"\0", r"holds more data than its header"),
    ("pts-count-larger", "a.pts", lambda d: _pts(PTS, len(PTS) + 100),
     r"the file is truncated \(its count line declares 500 points, 400 rows follow\)"),
    ("pts-count-smaller", "a.pts", lambda d: _pts(PTS, len(PTS) - 100),
     r"the file holds more rows than it declares \(its count line declares 300 points, 400 rows follow\)"),
    ("pts-second-block-count-wrong", "a.pts", lambda d: _pts(PTS, 150, blocks=2),
     r"block 2 of its 2 declares 150 points, 200 rows follow"),
    ("pts-count-line-inside-rows", "a.pts", lambda d: _pts(PTS, None).split("\n", 1)[1] + "7\n",
     r"a point-count line \('7'\) follows 400 rows that no count line declares"),
    ("pcd-bc-5000-zero-bytes", "a.pcd", lambda d: _bc_pcd(d, lambda h: b"\0" * 5000),
     r"holds 5000 bytes after its compressed data \(more data than its header declares"),
    ("pcd-bc-page-of-nonzero-bytes", "a.pcd", lambda d: _bc_pcd(d, lambda h: b"\1" * (4096 - h)),
     r"bytes after its compressed data"),
    ("pcd-bc-one-byte", "a.pcd", lambda d: _bc_pcd(d, lambda h: b"\0"), r"holds 1 bytes after its compressed data"),
    ("pcd-binary-trailing-bytes", "a.pcd", lambda d: _binary_pcd(d, b"\0" * 12),
     r"holds more data than its header declares .*4812 bytes of data"),
    ("xyz-decimal-commas-tab", "a.xyz", lambda d: _text(PTS, "{:.4f}\t{:.4f}\t{:.4f}\n"),
     r"line 1 \('-?\d+,\d+\\t.*has commas inside numbers and whitespace or ';' between them \(decimal commas\?\)"),
    ("xyz-decimal-commas-space", "a.xyz", lambda d: _text(PTS, "{:.4f} {:.4f} {:.4f}\n"), r"decimal commas\?"),
    ("xyz-decimal-commas-semicolon", "a.xyz", lambda d: _text(PTS, "{:.4f};{:.4f};{:.4f}\n"), r"decimal commas\?"),
    ("pts-decimal-commas-after-comment", "a.pts",
     lambda d: "# x y z\n" + _text(PTS, "{:.3f}\t{:.3f}\t{:.3f}\n"), r"line 2 .*decimal commas\?"),
    ("xyzn-decimal-commas", "a.xyzn", lambda d: _text(PTS, "{:.4f} {:.4f} {:.4f} 0,0 0,0 1,0\n"), r"decimal commas\?"),
    ("off-more-lines-than-declared", "a.off", _off_extra_lines,
     r"4 data lines follow the 8 vertices and 0 faces its header declares"),
]


@pytest.mark.parametrize("case", REFUSED, ids=[c[0] for c in REFUSED])
def test_lying_files_are_refused(case, tmp_path):
    _, name, build, message = case
    data = build(tmp_path)
    p = tmp_path / name
    p.write_bytes(data.encode() if isinstance(data, str) else data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(InputError, match=message) as err:
            load_cloud(p)
    assert "\n" not in str(err.value) and name in str(err.value)


def _pcl_padded(d: Path) -> bytes:
    """PCL's writer: the file stretched to one page past the compressed block."""
    return _bc_pcd(d, lambda h: b"\0" * (4096 - h))


F32 = PTS.astype(np.float32).astype(np.float64)
# (id, file name, builder, expected points)
READ = [
    ("xyz-utf8-bom", "a.xyz", lambda d: b"\xef\xbb\xbf" + "".join(f"{x!r} {y!r} {z!r}\n" for x, y, z in PTS.tolist()).encode(),
     PTS),
    ("xyz-utf16-bom", "a.xyz", lambda d: "".join(f"{x!r},{y!r},{z!r}\r\n" for x, y, z in PTS.tolist()).encode("utf-16"),
     PTS),
    ("pts-utf8-bom-and-count", "a.pts", lambda d: b"\xef\xbb\xbf" + _pts(PTS, None).encode(), PTS),
    ("pts-two-counted-blocks", "a.pts", lambda d: _pts(PTS, None, blocks=2), PTS),
    ("pcd-bc-pcl-page-padding", "a.pcd", _pcl_padded, F32),
    ("xyz-csv-without-spaces", "a.xyz", lambda d: "".join(f"{x!r},{y!r},{z!r}\n" for x, y, z in PTS.tolist()), PTS),
    ("xyz-csv-integers", "a.xyz", lambda d: "1,2,3\n4,5,6\n-7,8,9\n", np.array([[1, 2, 3], [4, 5, 6], [-7, 8, 9.0]])),
]


@pytest.mark.parametrize("case", READ, ids=[c[0] for c in READ])
def test_valid_files_are_read_exactly(case, tmp_path):
    _, name, build, expected = case
    data = build(tmp_path)
    p = tmp_path / name
    p.write_bytes(data.encode() if isinstance(data, str) else data)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a clean file must not warn
        c = load_cloud(p)
    np.testing.assert_array_equal(c.points, expected)


def test_pcl_page_padding_of_real_pcl_files_is_what_is_accepted(data_root):
    """Every binary_compressed PCD that PCL wrote in the data ends in exactly
    ``4096 - header`` zero bytes: the one padding the reader accepts."""
    files = sorted((data_root / "objects" / "pcl-scans").glob("*.pcd"))
    checked = 0
    for p in files:
        raw = p.read_bytes()
        if b"DATA binary_compressed\n" not in raw[:4096]:
            continue
        header = raw.index(b"DATA binary_compressed\n") + len(b"DATA binary_compressed\n")
        csize = int(np.frombuffer(raw[header:header + 4], "<u4")[0])
        tail = raw[header + 8 + csize:]
        assert len(tail) == 4096 - header and not any(tail), p.name
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # organised clouds: NaN returns dropped with a warning
            assert len(load_cloud(p)) > 1000
        checked += 1
    assert checked >= 3
