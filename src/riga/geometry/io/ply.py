"""A validating PLY reader on top of ``plyfile``.

Open3D's PLY reader logs "Read PLY failed" and still returns zero-filled points
for a text row in an ascii file or truncated data behind a long header, and it
silently drops vertices beyond the header's count. ``plyfile`` raises on
malformed rows and short data; on top of it this module refuses data the header
does not account for, so a file gives exactly the vertices it holds or an
:class:`~riga.errors.InputError`.
"""

from __future__ import annotations

import io as _io
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from riga.errors import InputError
from riga.geometry.cloud import PointCloud
from riga.geometry.io._base import INTENSITY_NAMES, finish

__all__ = ["PlyVertices", "load_ply", "read_ply"]

_NORMALS = (("nx", "ny", "nz"), ("normal_x", "normal_y", "normal_z"))
_COLORS = (("red", "green", "blue"), ("r", "g", "b"), ("diffuse_red", "diffuse_green", "diffuse_blue"))


@dataclass
class PlyVertices:
    """points (V, 3) float64; normals / colors (V, 3) or None; fields: every vertex field (V,)."""

    points: np.ndarray
    normals: np.ndarray | None
    colors: np.ndarray | None
    fields: dict[str, np.ndarray] = field(default_factory=dict)
    faces: np.ndarray | None = None  # (F, 3) int64 triangles (polygons fan-triangulated), if any


def load_ply(path: Path, label: str, use_file_normals: bool, extra: dict) -> PointCloud:
    """The cloud of a PLY file: colours carried, normals on request, intensity in ``extra``;
    a PLY mesh gives its vertices."""
    v = read_ply(path, label)
    if len(v.points) == 0:
        raise InputError(f"{label} contains no points (its header declares 0)")
    intensity = next((v.fields[k] for k in INTENSITY_NAMES if k in v.fields), None)
    if intensity is not None:
        extra["intensity"] = intensity
    return finish(label, v.points, normals=v.normals if use_file_normals else None, colors=v.colors, extra=extra)


def read_ply(path: Path, label: str, *, faces: bool = False) -> PlyVertices:
    """The vertices of a PLY file; InputError for anything the header does not match.

    Binary files are memory-mapped by plyfile (fast); the arrays returned are copies.
    """
    import plyfile

    with open(path, "rb") as fh:
        if fh.read(3) != b"ply":
            raise InputError(f"could not read {label}: not a PLY file (it does not start with 'ply')")
        fh.seek(0)
        try:
            header = plyfile.PlyData._parse_header(fh)
        except (plyfile.PlyParseError, ValueError, UnicodeDecodeError, IndexError, KeyError) as exc:
            raise InputError(f"could not read {label}: bad PLY header ({_short(exc)})") from None
        offset = fh.tell()
        size = os.fstat(fh.fileno()).st_size
        if header.text:
            fh.seek(0)
            raw = fh.read()
            _check_counts(header, raw.count(b"\n", offset) + 1, size - offset, label)
            if size > offset and not raw.rstrip(b" \t\r").endswith(b"\n"):
                raise InputError(f"could not read {label}: the file is truncated (its last row has no line end)")
            stream = _io.StringIO(raw.decode("latin-1"))
            data = _parse(plyfile, stream, False, label)
            rest = stream.read().strip()
            extra = f"{len(rest.splitlines())} rows" if rest else ""
        else:
            _check_counts(header, 0, size - offset, label)
            fh.seek(0)
            data = _parse(plyfile, fh, "c", label)
            left = size - fh.tell()
            extra = f"{left} bytes" if left else ""
        if extra:
            raise InputError(
                f"could not read {label}: {extra} of data follow the elements its header declares "
                "(the header's counts are wrong)"
            )
        return _vertices(data, label, faces)


def _parse(plyfile, stream, mmap, label):
    try:
        return plyfile.PlyData.read(stream, mmap=mmap)
    except plyfile.PlyParseError as exc:
        raise InputError(f"could not read {label}: corrupt PLY data ({_short(exc)})") from None
    except (ValueError, TypeError, OverflowError, MemoryError, UnicodeDecodeError, IndexError) as exc:
        raise InputError(f"could not read {label}: corrupt PLY data ({_short(exc)})") from None


def _vertices(data, label: str, faces: bool) -> PlyVertices:
    if "vertex" not in data:
        raise InputError(f"could not read {label}: the PLY file has no vertex element")
    v = data["vertex"].data
    names = {n.lower(): n for n in (v.dtype.names or ())}
    if not all(k in names for k in "xyz"):
        raise InputError(f"could not read {label}: PLY vertices need properties x, y, z (have {list(names)[:8]})")
    out = PlyVertices(points=_stack(v, names, "xyz"), normals=None, colors=None)
    for keys in _NORMALS:
        if all(k in names for k in keys):
            out.normals = _stack(v, names, keys)
            break
    for keys in _COLORS:
        if all(k in names for k in keys):
            col = _stack(v, names, keys)
            if v[names[keys[0]]].dtype.kind in "iu":
                col = col / float(np.iinfo(v[names[keys[0]]].dtype).max)
            out.colors = col
            break
    for lower, name in names.items():
        if v[name].dtype.kind in "iuf":
            out.fields[lower] = np.array(v[name], dtype=np.float64)  # a copy: v may be a memory map
    if faces:
        out.faces = _faces(data, len(out.points), label)
    return out


def _check_counts(header, rows: int, payload: int, label: str) -> None:
    """Refuse counts the data cannot hold before plyfile allocates for them."""
    if header.text:
        need = sum(int(e.count) for e in header.elements)
        if need > rows:
            raise InputError(
                f"could not read {label}: the file is truncated (its header declares {need} rows, it has {rows})"
            )
        return
    need = 0
    for e in header.elements:
        row = 0
        for p in e.properties:
            row += np.dtype(p.len_dtype).itemsize if hasattr(p, "len_dtype") else np.dtype(p.val_dtype).itemsize
        need += int(e.count) * row
    if need > payload:
        raise InputError(
            f"could not read {label}: the file is truncated (its header needs at least {need} bytes of data, "
            f"it has {payload})"
        )


def _stack(v: np.ndarray, names: dict, keys) -> np.ndarray:
    return np.stack([np.array(v[names[k]], dtype=np.float64) for k in keys], axis=1).reshape(-1, 3)


def _faces(data, nv: int, label: str) -> np.ndarray:
    if "face" not in data:
        return np.zeros((0, 3), dtype=np.int64)
    f = data["face"].data
    key = next((k for k in ("vertex_indices", "vertex_index") if k in (f.dtype.names or ())), None)
    if key is None:
        return np.zeros((0, 3), dtype=np.int64)
    tris: list[np.ndarray] = []
    for poly in f[key]:
        poly = np.asarray(poly, dtype=np.int64)
        if len(poly) >= 3:
            tris.append(np.stack([np.full(len(poly) - 2, poly[0]), poly[1:-1], poly[2:]], axis=1))
    out = np.concatenate(tris) if tris else np.zeros((0, 3), dtype=np.int64)
    if out.size and (out.min() < 0 or out.max() >= nv):
        raise InputError(f"could not read {label}: face indices outside the {nv} vertices")
    return out


def _short(exc: BaseException) -> str:
    text = str(exc).strip()
    return (text.splitlines()[0] if text else type(exc).__name__)[:120]
