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
from dataclasses import dataclass, field

import numpy as np

from riga.errors import InputError

__all__ = ["PlyVertices", "read_ply"]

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


def read_ply(raw: bytes, label: str, *, faces: bool = False) -> PlyVertices:
    """The vertices of a PLY file's bytes; InputError for anything the header does not match."""
    import plyfile

    if not raw.startswith(b"ply"):
        raise InputError(f"could not read {label}: not a PLY file (it does not start with 'ply')")
    try:
        header = plyfile.PlyData._parse_header(_io.BytesIO(raw))
    except plyfile.PlyParseError as exc:
        raise InputError(f"could not read {label}: bad PLY header ({_short(exc)})") from None
    except (ValueError, UnicodeDecodeError, IndexError, KeyError) as exc:
        raise InputError(f"could not read {label}: bad PLY header ({_short(exc)})") from None
    end = raw.find(b"end_header")
    offset = raw.find(b"\n", end) + 1
    payload = len(raw) - offset
    _check_counts(header, raw, offset, payload, label)
    if header.text and payload and not raw.rstrip(b" \t\r").endswith(b"\n"):
        raise InputError(f"could not read {label}: the file is truncated (its last row has no line end)")
    stream = _io.StringIO(raw.decode("latin-1")) if header.text else _io.BytesIO(raw)
    try:
        data = plyfile.PlyData.read(stream, mmap=False)
    except plyfile.PlyParseError as exc:
        raise InputError(f"could not read {label}: corrupt PLY data ({_short(exc)})") from None
    except (ValueError, TypeError, OverflowError, MemoryError, UnicodeDecodeError, IndexError) as exc:
        raise InputError(f"could not read {label}: corrupt PLY data ({_short(exc)})") from None
    rest = stream.read()
    if (rest.strip() if header.text else rest):
        what = f"{len(rest)} bytes" if not header.text else f"{len(rest.strip().splitlines())} rows"
        raise InputError(
            f"could not read {label}: {what} of data follow the elements its header declares "
            "(the header's counts are wrong)"
        )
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
            out.fields[lower] = np.asarray(v[name], dtype=np.float64)
    if faces:
        out.faces = _faces(data, len(out.points), label)
    return out


def _check_counts(header, raw: bytes, offset: int, payload: int, label: str) -> None:
    """Refuse counts the data cannot hold before plyfile allocates for them."""
    if header.text:
        rows = raw.count(b"\n", offset) + 1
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
    return np.stack([np.asarray(v[names[k]], dtype=np.float64) for k in keys], axis=1).reshape(-1, 3)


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
