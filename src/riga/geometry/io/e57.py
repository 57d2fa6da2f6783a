"""E57 (ASTM E2807, terrestrial laser scanners), read with ``pye57`` (libE57): an
optional dependency, ``pip install 'riga[survey]'``.

Every scan is moved by its pose record (unit quaternion ``w x y z`` and
translation) into the file's frame, so the scans of one file come out together,
in float64. Cartesian coordinates are read as they are (libE57 applies a scaled
integer's scale and offset); a scan that holds only spherical coordinates
(range, azimuth, elevation) is converted with the standard's formula. Points
that the file marks invalid (``cartesianInvalidState`` /
``sphericalInvalidState`` not 0) are dropped, with a warning; a NaN at a point
the file calls valid refuses the file. Scans are read in chunks, voxelised
chunk by chunk when a voxel is asked for.

libE57 checks each page's CRC and the file's length, so a truncated or padded
file is refused; the records read, and the records each scan's data packets hold
(:mod:`~riga.geometry.io._e57_sections`), must also match its declared count.
Intensity is kept in ``extra["intensity"]`` when every scan has it.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from riga.errors import InputError
from riga.geometry.cloud import PointCloud
from riga.geometry.io._base import finish, first_line, read_head, warn
from riga.geometry.io._e57_sections import declared_sections, records_held
from riga.geometry.sampling import VoxelStream

CHUNK_POINTS = 1_000_000
_INSTALL = "pip install pye57 (or: pip install 'riga[survey]')"
_CARTESIAN = ("cartesianX", "cartesianY", "cartesianZ")
_SPHERICAL = ("sphericalRange", "sphericalAzimuth", "sphericalElevation")


def load_e57(path: Path, label: str, extra: dict, *, voxel_size: float = 0.0,
             chunk_points: int = CHUNK_POINTS) -> PointCloud:
    """The points (N, 3) float64 of every scan of an ``.e57`` file in the file's frame,
    voxelised while reading when ``voxel_size`` > 0."""
    try:
        import pye57
    except ImportError:
        raise InputError(f"{label}: reading E57 files needs pye57, which is not installed: {_INSTALL}") from None
    if read_head(path, 8) != b"ASTM-E57":
        raise InputError(f"could not read {label}: not an E57 file (it does not start with 'ASTM-E57')")
    try:
        e57 = pye57.E57(str(path))
    except Exception as exc:  # libE57: bad length, bad checksum, bad XML
        raise InputError(f"could not read {label}: not a valid E57 file ({_e57_reason(exc)})") from None
    scans = 0
    try:
        scans = e57.scan_count
        if scans == 0:
            raise InputError(f"{label} contains no points (it holds no scans)")
        sections = _sections(path)
        stream = VoxelStream(voxel_size) if voxel_size > 0 else None
        parts: list[tuple[np.ndarray, np.ndarray | None]] = []
        invalid = 0
        for i in range(scans):
            section = sections[i] if len(sections) == scans else None
            invalid += _read_scan(e57, i, label, stream, int(chunk_points), parts, path, section)
    except InputError:
        raise
    except Exception as exc:
        raise InputError(f"could not read {label}: corrupt E57 data ({_e57_reason(exc)})") from None
    finally:
        e57.close()
    total = sum(len(p[0]) for p in parts)
    if invalid:
        warn(f"{label}: dropped {invalid} points the file marks invalid")
    if total == 0:
        raise InputError(f"{label} contains no points" + (" (every point is marked invalid)" if invalid else ""))
    if all(p[1] is not None for p in parts):
        extra["intensity"] = np.concatenate([p[1] for p in parts])
    extra["e57"] = {"scans": scans}
    return finish(label, np.concatenate([p[0] for p in parts]), extra=extra)


def _sections(path: Path) -> list[tuple[int, int]]:
    try:
        with open(path, "rb") as fh:
            return declared_sections(fh)
    except (ValueError, EOFError, OSError, struct.error):
        return []  # libE57 itself judges a file whose XML this cannot find


def _check_count(path: Path, header, i: int, declared: int, section, label: str) -> None:
    """Refuse a scan whose data packets hold another number of records than it declares."""
    from pye57 import libe57

    if section is None or section[1] != declared:
        return
    proto = libe57.StructureNode(header.points.prototype())
    sizes: list[int | None] = []
    for k in range(proto.childCount()):
        node = proto.get(k)
        single = node.type() == libe57.NodeType.E57_FLOAT and libe57.FloatNode(node).precision() == libe57.E57_SINGLE
        sizes.append((4 if single else 8) if node.type() == libe57.NodeType.E57_FLOAT else None)
    try:
        with open(path, "rb") as fh:
            held = records_held(fh, section[0], sizes)
    except (ValueError, EOFError, OSError, struct.error) as exc:
        raise InputError(f"could not read {label}: scan {i}'s point section is corrupt ({first_line(exc)})") from None
    if held is not None and held != declared:
        what = "the file is truncated" if 0 <= held < declared else "the file holds more data than it declares"
        raise InputError(f"could not read {label}: {what} (scan {i} declares {declared} points, its data "
                         f"packets hold {held if held >= 0 else 'a partial record'})")


def _read_scan(e57, i: int, label: str, stream: VoxelStream | None, chunk: int, parts: list, path: Path,
               section: tuple[int, int] | None) -> int:
    """Append scan ``i``'s valid points (in the file's frame) to ``parts``; the number of
    points the file marks invalid."""
    header = e57.get_header(i)
    fields = set(header.point_fields)
    declared = int(header.point_count)
    _check_count(path, header, i, declared, section, label)
    if set(_CARTESIAN) <= fields:
        coords, state = _CARTESIAN, "cartesianInvalidState"
    elif set(_SPHERICAL) <= fields:
        coords, state = _SPHERICAL, "sphericalInvalidState"
    else:
        raise InputError(f"could not read {label}: scan {i} has neither cartesian nor spherical coordinates "
                         f"(fields {sorted(fields)[:6]})")
    R, t = _pose(header, i, label)
    want = list(coords) + [f for f in ("intensity", state) if f in fields]
    data, buffers = e57.make_buffers(want, max(1, min(chunk, declared)))
    reader = header.points.reader(buffers)
    done = invalid = 0
    try:
        while True:
            k = int(reader.read())
            if k == 0:
                break
            done += k
            if done > declared:
                raise InputError(f"could not read {label}: scan {i} holds more points than the {declared} it declares")
            c = np.stack([data[f][:k] for f in coords], axis=1).astype(np.float64)
            keep = data[state][:k] == 0 if state in data else np.ones(k, dtype=bool)
            invalid += int(k - keep.sum())
            c = c[keep]
            if not np.isfinite(c).all():
                raise InputError(f"could not read {label}: scan {i} holds non-finite coordinates at points "
                                 "the file does not mark invalid")
            if coords is _SPHERICAL:
                c = _spherical_to_cartesian(c)
            c = c @ R.T + t
            inten = np.asarray(data["intensity"][:k], dtype=np.float64)[keep] if "intensity" in data else None
            if stream is not None:
                rows = stream.keep(c)
                c, inten = c[rows], None if inten is None else inten[rows]
            parts.append((c, inten))
    finally:
        reader.close()
    if done != declared:
        raise InputError(f"could not read {label}: the file is truncated (scan {i} declares {declared} points, "
                         f"{done} present)")
    return invalid


def _pose(header, i: int, label: str) -> tuple[np.ndarray, np.ndarray]:
    """(R (3, 3), t (3,)) of a scan's pose record; identity where the file has none."""
    q = np.asarray(header.rotation, dtype=np.float64)  # w, x, y, z (identity when absent)
    t = np.asarray(header.translation, dtype=np.float64).reshape(3)
    norm = float(np.linalg.norm(q))
    if not (np.isfinite(q).all() and np.isfinite(t).all()) or abs(norm - 1.0) > 1e-4:
        raise InputError(f"could not read {label}: scan {i}'s pose is not a rotation and translation "
                         f"(quaternion {q.tolist()} of norm {norm:.6g}, translation {t.tolist()})")
    w, x, y, z = q / norm
    R = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])
    return R, t


def _spherical_to_cartesian(rae: np.ndarray) -> np.ndarray:
    """(N, 3) range, azimuth, elevation (radians) -> x y z (E57 standard, 8.4.4)."""
    r, az, el = rae[:, 0], rae[:, 1], rae[:, 2]
    return np.stack([r * np.cos(el) * np.cos(az), r * np.cos(el) * np.sin(az), r * np.sin(el)], axis=1)


def _e57_reason(exc: BaseException) -> str:
    reason = first_line(exc)
    if "ErrorBadFileLength" in reason:
        return "the file is truncated or padded: its length differs from the one its header declares"
    if "ErrorBadChecksum" in reason:
        return "a page's checksum does not match: the file is corrupt"
    return reason[:160]
