"""A validating PCD reader (ascii, binary, binary_compressed).

Open3D's PCD reader trusts the header: a ``binary_compressed`` file whose
``POINTS`` exceeds its data reads past the buffer (a segfault), one whose
``POINTS`` is smaller scrambles the columns, and a text row in an ascii file
becomes a point at the origin. This reader checks the header against the
payload first and returns exactly the points the file holds, or raises
:class:`~riga.errors.InputError`.

The format (PCL's ``pcd_io``): header lines ``VERSION FIELDS SIZE TYPE COUNT
WIDTH HEIGHT VIEWPOINT POINTS DATA``; ``binary`` data is row-major packed
records; ``binary_compressed`` is ``uint32 compressed size, uint32 raw size``,
then LZF-compressed column-major data (each field's values for every point in
a row).

PCL's own writer of ``binary_compressed`` stretches the file to one memory page
past the compressed block (``getpagesize() + size``, forgetting the header), so
its files end in ``page - header`` zero bytes: exactly that padding is accepted,
any other byte after the data is refused.
"""

from __future__ import annotations

import io as _io
from dataclasses import dataclass

import numpy as np

from pathlib import Path

from riga.errors import InputError
from riga.geometry.cloud import PointCloud
from riga.geometry.io._base import INTENSITY_NAMES, finish

__all__ = ["PcdHeader", "load_pcd", "parse_pcd_header", "read_pcd"]

_MAX_HEADER = 1 << 20  # bytes; a PCD header is a dozen short lines
_TYPES = {("F", 4): "f4", ("F", 8): "f8", ("I", 1): "i1", ("I", 2): "i2", ("I", 4): "i4", ("I", 8): "i8",
          ("U", 1): "u1", ("U", 2): "u2", ("U", 4): "u4", ("U", 8): "u8"}
_PAGE_SIZES = (4096, 16384, 65536)  # the pages PCL's writer pads binary_compressed files to


@dataclass(frozen=True)
class PcdHeader:
    fields: tuple[str, ...]
    dtype: np.dtype  # one packed record, little endian
    points: int
    data: str  # "ascii" | "binary" | "binary_compressed"
    data_offset: int


def load_pcd(path: Path, label: str, use_file_normals: bool, extra: dict) -> PointCloud:
    """The cloud of a PCD file: colours (packed ``rgb``) carried, normals on request,
    intensity in ``extra``."""
    header, rec = read_pcd(path.read_bytes(), label)
    if len(rec) == 0:
        raise InputError(f"{label} contains no points (its header declares 0)")
    xyz, normals, colors, fields = _columns(header, rec, label)
    intensity = next((fields[k] for k in INTENSITY_NAMES if k in fields), None)
    if intensity is not None:
        extra["intensity"] = intensity
    return finish(label, xyz, normals=normals if use_file_normals else None, colors=colors, extra=extra)


def _columns(header: PcdHeader, rec: np.ndarray, label: str):
    """(xyz, normals, colors, scalar fields) of PCD records."""
    names = {n.lower(): n for n in rec.dtype.names}
    if not all(k in names for k in "xyz"):
        raise InputError(f"could not read {label}: PCD fields need x, y, z (have {', '.join(header.fields)[:60]})")

    def col(k):
        return np.asarray(rec[names[k]], dtype=np.float64).reshape(len(rec), -1)[:, 0]

    xyz = np.stack([col(k) for k in "xyz"], axis=1)
    normals = None
    for keys in (("normal_x", "normal_y", "normal_z"), ("nx", "ny", "nz")):
        if all(k in names for k in keys):
            normals = np.stack([col(k) for k in keys], axis=1)
            break
    colors = None
    for key in ("rgb", "rgba"):
        if key in names and rec[names[key]].dtype.itemsize == 4 and rec[names[key]].ndim == 1:
            packed = np.ascontiguousarray(rec[names[key]]).view("<u4")
            colors = np.stack([(packed >> s) & 255 for s in (16, 8, 0)], axis=1).astype(np.float64) / 255.0
            break
    fields = {k: col(k) for k in names if rec[names[k]].dtype.kind in "iuf" and rec[names[k]].ndim == 1}
    return xyz, normals, colors, fields


def parse_pcd_header(raw: bytes, label: str) -> PcdHeader:
    """Parse and check a PCD header; ``raw`` is the file's bytes (at least its header)."""
    keys: dict[str, list[str]] = {}
    pos = 0
    while True:
        if pos >= min(len(raw), _MAX_HEADER):
            raise InputError(f"could not read {label}: not a PCD file (no DATA line in its header)")
        end = raw.find(b"\n", pos)
        end = len(raw) if end < 0 else end
        try:
            line = raw[pos:end].decode("ascii").strip()
        except UnicodeDecodeError:
            raise InputError(f"could not read {label}: not a PCD file (binary bytes in its header)") from None
        pos = end + 1
        if not line or line.startswith("#"):
            continue
        tok = line.split()
        key = tok[0].upper()
        if key not in ("VERSION", "FIELDS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS", "DATA"):
            raise InputError(f"could not read {label}: not a PCD file (unexpected header line {line[:40]!r})")
        keys[key] = tok[1:]
        if key == "DATA":
            break

    def ints(key: str, default=None) -> list[int]:
        if key not in keys:
            if default is None:
                raise InputError(f"could not read {label}: its PCD header has no {key} line")
            return default
        try:
            values = [int(t) for t in keys[key]]
        except ValueError:
            raise InputError(f"could not read {label}: PCD header {key} {' '.join(keys[key])[:40]!r} is not integers") from None
        if any(v < 0 for v in values):
            raise InputError(f"could not read {label}: PCD header {key} holds a negative number")
        return values

    fields = tuple(keys.get("FIELDS", []))
    if not fields:
        raise InputError(f"could not read {label}: its PCD header has no FIELDS")
    sizes = ints("SIZE")
    types = [t.upper() for t in keys.get("TYPE", [])]
    counts = ints("COUNT", [1] * len(fields))
    if not (len(sizes) == len(types) == len(counts) == len(fields)):
        raise InputError(
            f"could not read {label}: PCD header lists {len(fields)} FIELDS but {len(sizes)} SIZE, "
            f"{len(types)} TYPE and {len(counts)} COUNT values"
        )
    names, formats = [], []
    for i, (f, s, t, c) in enumerate(zip(fields, sizes, types, counts)):
        if (t, s) not in _TYPES:
            raise InputError(f"could not read {label}: PCD field {f!r} has an unknown TYPE {t} / SIZE {s}")
        if c < 1:
            raise InputError(f"could not read {label}: PCD field {f!r} has COUNT {c}")
        names.append(f if f != "_" and f not in names else f"_pad{i}")
        formats.append(("<" + _TYPES[(t, s)], (c,)) if c > 1 else "<" + _TYPES[(t, s)])
    dtype = np.dtype({"names": names, "formats": formats})
    width = ints("WIDTH", [])
    height = ints("HEIGHT", [1])
    points = ints("POINTS", [])
    if len(points) != 1 and len(width) != 1:
        raise InputError(f"could not read {label}: its PCD header gives neither POINTS nor WIDTH")
    n = points[0] if len(points) == 1 else width[0] * (height[0] if height else 1)
    if len(width) == 1 and len(height) == 1 and width[0] * height[0] != n:
        raise InputError(
            f"could not read {label}: PCD header WIDTH x HEIGHT = {width[0]} x {height[0]} but POINTS {n}"
        )
    data = (keys["DATA"] or [""])[0].lower()
    if data not in ("ascii", "binary", "binary_compressed"):
        raise InputError(f"could not read {label}: unknown PCD DATA kind {data[:30]!r}")
    return PcdHeader(fields=tuple(names), dtype=dtype, points=n, data=data, data_offset=pos)


def read_pcd(raw: bytes, label: str) -> tuple[PcdHeader, np.ndarray]:
    """The header and the (N,) structured records of a PCD file's bytes; InputError if they disagree."""
    h = parse_pcd_header(raw, label)
    payload = memoryview(raw)[h.data_offset:]
    n, rec = h.points, h.dtype.itemsize
    if h.data == "binary":
        if len(payload) != n * rec:
            raise InputError(
                f"could not read {label}: {_mismatch(len(payload) < n * rec)} (its header declares {n} points of {rec} bytes "
                f"({n * rec} bytes), the file holds {len(payload)} bytes of data)"
            )
        return h, np.frombuffer(payload, dtype=h.dtype, count=n).copy()
    if h.data == "binary_compressed":
        return h, _decompress(payload, h, label)
    return h, _read_ascii(bytes(payload), h, label)


def _decompress(payload: memoryview, h: PcdHeader, label: str) -> np.ndarray:
    import lzf

    n, rec = h.points, h.dtype.itemsize
    if len(payload) < 8:
        raise InputError(f"could not read {label}: binary_compressed data shorter than its 8-byte size header")
    csize, usize = (int(v) for v in np.frombuffer(payload[:8], dtype="<u4"))
    if csize > len(payload) - 8:
        raise InputError(
            f"could not read {label}: the file is truncated (compressed block of {csize} bytes, "
            f"{len(payload) - 8} present)"
        )
    if usize != n * rec:
        raise InputError(
            f"could not read {label}: {_mismatch(usize < n * rec)} (its header declares {n} points of {rec} bytes ({n * rec} bytes), "
            f"the compressed data holds {usize} bytes)"
        )
    tail = payload[8 + csize:]
    if len(tail) and (len(tail) + h.data_offset not in _PAGE_SIZES or any(bytes(tail))):
        raise InputError(
            f"could not read {label}: the file holds {len(tail)} bytes after its compressed data "
            "(more data than its header declares, and not the zero padding of PCL's writer)"
        )
    if n == 0:
        return np.zeros(0, dtype=h.dtype)
    try:
        raw = lzf.decompress(bytes(payload[8 : 8 + csize]), usize)
    except (ValueError, OSError) as exc:
        raise InputError(f"could not read {label}: corrupt binary_compressed data ({exc})") from None
    if raw is None or len(raw) != usize:
        raise InputError(f"could not read {label}: corrupt binary_compressed data (decompressed size differs)")
    out = np.empty(n, dtype=h.dtype)
    offset = 0
    for name in h.dtype.names:  # column-major: all points' values of one field, then the next
        fdt = h.dtype.fields[name][0]
        nbytes = n * fdt.itemsize
        out[name] = np.frombuffer(raw, dtype=fdt.base, count=n * max(1, int(np.prod(fdt.shape))),
                                  offset=offset).reshape((n, *fdt.shape))
        offset += nbytes
    return out


def _read_ascii(payload: bytes, h: PcdHeader, label: str) -> np.ndarray:
    try:
        text = payload.decode("ascii")
    except UnicodeDecodeError:
        raise InputError(f"could not read {label}: ascii PCD data holds binary bytes") from None
    if h.points and not text.rstrip(" \t\r").endswith("\n"):
        raise InputError(f"could not read {label}: the file is truncated (its last row has no line end)")
    rows = [ln for ln in text.splitlines() if ln.strip()]
    if len(rows) != h.points:
        raise InputError(f"could not read {label}: {_mismatch(len(rows) < h.points)} (its header declares "
                         f"{h.points} points, the file has {len(rows)} rows)")
    if h.points == 0:
        return np.zeros(0, dtype=h.dtype)
    width = sum(max(1, int(np.prod(h.dtype.fields[k][0].shape))) for k in h.dtype.names)
    try:
        table = np.loadtxt(_io.StringIO("\n".join(rows)), dtype=np.float64, ndmin=2)
    except ValueError as exc:
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else "not numbers"
        raise InputError(f"could not read {label}: an ascii PCD row is not {width} numbers ({msg[:80]})") from None
    if table.shape[1] != width:
        raise InputError(f"could not read {label}: ascii PCD rows hold {table.shape[1]} values, the header declares {width}")
    # float fields keep the text's float64 values whatever SIZE says: the digits are the data
    wide = np.dtype({"names": list(h.dtype.names),
                     "formats": [(("<f8", h.dtype.fields[k][0].shape) if h.dtype.fields[k][0].shape else "<f8")
                                 if h.dtype.fields[k][0].base.kind == "f" else h.dtype.fields[k][0]
                                 for k in h.dtype.names]})
    out = np.empty(h.points, dtype=wide)
    col = 0
    for name in h.dtype.names:
        fdt = wide.fields[name][0]
        k = max(1, int(np.prod(fdt.shape)))
        block = table[:, col : col + k]
        if fdt.base.kind in "iu":
            if not np.isfinite(block).all() or (block != np.round(block)).any():
                raise InputError(f"could not read {label}: integer PCD field {name!r} holds a non-integer")
            info = np.iinfo(fdt.base)
            if block.size and (block.min() < info.min or block.max() > info.max):
                raise InputError(f"could not read {label}: integer PCD field {name!r} is out of range for {fdt.base}")
        out[name] = block.reshape((h.points, *fdt.shape)).astype(fdt.base)
        col += k
    return out


def _mismatch(short: bool) -> str:
    return "the file is truncated" if short else "the file holds more data than its header declares"
