"""LAS / LAZ (ASPRS LiDAR exchange format), read with ``laspy`` (LAZ through its
``lazrs`` backend): an optional dependency, ``pip install 'riga[survey]'``.

Coordinates are the header's scaled integers, ``X * scale + offset`` in float64
(laspy's ``x``, ``y``, ``z``), so a file in UTM metres (offsets near 5e5 / 5e6)
gives exactly its points; recentring is the caller's choice. The points are read
in chunks, and voxelised chunk by chunk when a voxel is asked for
(:class:`~riga.geometry.sampling.VoxelStream`), so a 50-million-point LAZ never
sits in memory at full size.

laspy trusts the header's point count: a LAS whose count overstates or
understates its records reads without a word, and a LAZ that understates them
drops points. Here the count must match the records (LAS: the bytes between the
header and the EVLRs or the end; LAZ: the chunk table), and the scales and
offsets must be finite and the scales non-zero, or the file is refused.
Intensity is kept in ``extra["intensity"]`` (raw values), colours (16-bit) carried.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from riga.errors import InputError
from riga.geometry.cloud import PointCloud
from riga.geometry.io._base import finish, first_line, read_head
from riga.geometry.sampling import VoxelStream

CHUNK_POINTS = 1_000_000  # points per chunk: ~60 MB of records and coordinates at a time
_INSTALL = "pip install 'laspy[lazrs]' (or: pip install 'riga[survey]')"


def load_las(path: Path, label: str, extra: dict, *, voxel_size: float = 0.0,
             chunk_points: int = CHUNK_POINTS) -> PointCloud:
    """The points (N, 3) float64 of a ``.las`` / ``.laz`` file, voxelised while reading
    when ``voxel_size`` > 0; intensity (N,) in ``extra``."""
    laspy = _laspy(label)
    if read_head(path, 4) != b"LASF":
        raise InputError(f"could not read {label}: not a LAS file (it does not start with 'LASF')")
    try:
        reader = laspy.open(str(path))
    except Exception as exc:  # laspy's own errors, struct errors of a cut header
        raise InputError(f"could not read {label}: bad LAS header ({first_line(exc)})") from None
    with reader:
        header = reader.header
        n = int(header.point_count)
        _check_header(header, label)
        if header.are_points_compressed:  # first: a count of 0 may be a lie too
            _check_laz_chunks(path, header, n, label)
        else:
            _check_las_size(path, header, n, label)
        if n == 0:
            raise InputError(f"{label} contains no points (its header declares 0)")
        return _read_points(reader, header, n, label, extra, voxel_size, chunk_points)


def _laspy(label: str):
    try:
        import laspy
    except ImportError:
        raise InputError(f"{label}: reading LAS/LAZ files needs laspy, which is not installed: {_INSTALL}") from None
    return laspy


def _check_header(header, label: str) -> None:
    scales, offsets = np.asarray(header.scales, dtype=np.float64), np.asarray(header.offsets, dtype=np.float64)
    if not (np.isfinite(scales).all() and np.isfinite(offsets).all()) or (scales == 0).any():
        raise InputError(
            f"could not read {label}: its header's scales {scales.tolist()} and offsets {offsets.tolist()} "
            "must be finite, the scales non-zero (they would make the coordinates NaN or degenerate)"
        )


def _check_las_size(path: Path, header, n: int, label: str) -> None:
    """Uncompressed records fill exactly the bytes from the point data to the EVLRs (or
    the internal waveform packets, or the end)."""
    record = int(header.point_format.size)
    start = int(header.offset_to_point_data)
    end = path.stat().st_size
    if int(getattr(header, "number_of_evlrs", 0) or 0) > 0 and int(header.start_of_first_evlr or 0) > start:
        end = min(end, int(header.start_of_first_evlr))
    waveform = int(getattr(header, "start_of_waveform_data_packet_record", 0) or 0)
    if waveform > start and getattr(header.global_encoding, "waveform_data_packets_internal", False):
        end = min(end, waveform)
    have = end - start
    if have != n * record:
        what = "the file is truncated" if have < n * record else "the file holds more data than its header declares"
        raise InputError(
            f"could not read {label}: {what} (its header declares {n} points of {record} bytes "
            f"({n * record} bytes), the file holds {have} bytes of point data)"
        )


def _check_laz_chunks(path: Path, header, n: int, label: str) -> None:
    """The chunk table must hold the header's count (fixed-size chunks: as many chunks as
    the count needs; variable-size chunks: their counts add up to it)."""
    try:
        import lazrs
    except ImportError:
        raise InputError(f"{label}: reading .laz files needs lazrs, which is not installed: {_INSTALL}") from None
    vlr = next((v for v in header.vlrs if getattr(v, "record_id", None) == 22204), None)
    if vlr is None:
        raise InputError(f"could not read {label}: a compressed LAS without its LASzip record")
    try:
        lazvlr = lazrs.LazVlr(vlr.record_data)
        with open(path, "rb") as fh:
            fh.seek(int(header.offset_to_point_data))
            table = lazrs.read_chunk_table(fh, lazvlr)
    except Exception as exc:
        raise InputError(f"could not read {label}: the file is truncated or corrupt (its LAZ chunk table: "
                         f"{first_line(exc)})") from None
    if lazvlr.uses_variable_size_chunks():
        held = sum(int(c[0]) for c in table)
        ok = held == n
    else:
        size = int(lazvlr.chunk_size())
        held = f"{len(table)} chunks of {size}"
        ok = (len(table) - 1) * size < n <= len(table) * size
    if not ok:
        raise InputError(f"could not read {label}: its header declares {n} points, its LAZ chunk table holds {held}")


def _read_points(reader, header, n: int, label: str, extra: dict, voxel: float, chunk: int) -> PointCloud:
    names = set(header.point_format.dimension_names)
    has_rgb = {"red", "green", "blue"} <= names
    stream = VoxelStream(voxel) if voxel > 0 else None
    parts: list[tuple[np.ndarray, np.ndarray, np.ndarray | None]] = []
    xyz = None if stream else np.empty((n, 3), dtype=np.float64)  # no voxel: one array, filled in place
    intensity = None if stream else np.empty(n, dtype=np.float64)
    colors = None if stream or not has_rgb else np.empty((n, 3), dtype=np.float64)
    done = 0
    try:
        for points in reader.chunk_iterator(int(chunk)):
            k = len(points)
            if done + k > n:
                raise InputError(f"could not read {label}: the file holds more points than its header's {n}")
            c = np.stack([np.asarray(points.x), np.asarray(points.y), np.asarray(points.z)], axis=1)
            if not np.isfinite(c).all():
                raise InputError(f"could not read {label}: its scales and offsets give non-finite coordinates")
            inten = np.asarray(points.intensity, dtype=np.float64)
            rgb = (np.stack([np.asarray(points[d], dtype=np.float64) for d in ("red", "green", "blue")], axis=1)
                   / 65535.0) if has_rgb else None
            if stream is None:
                xyz[done:done + k], intensity[done:done + k] = c, inten
                if colors is not None:
                    colors[done:done + k] = rgb
            else:
                rows = stream.keep(c)
                parts.append((c[rows], inten[rows], None if rgb is None else rgb[rows]))
            done += k
    except InputError:
        raise
    except Exception as exc:  # lazrs: "failed to fill whole buffer" on cut data
        raise InputError(f"could not read {label}: the file is truncated or corrupt ({first_line(exc)})") from None
    if done != n:
        raise InputError(f"could not read {label}: the file is truncated (its header declares {n} points, "
                         f"{done} present)")
    if stream is not None:
        xyz = np.concatenate([p[0] for p in parts])
        intensity = np.concatenate([p[1] for p in parts])
        colors = np.concatenate([p[2] for p in parts]) if has_rgb else None
    extra["intensity"] = intensity
    extra["las"] = {"points_in_file": n, "scales": list(map(float, header.scales)),
                    "offsets": list(map(float, header.offsets))}
    return finish(label, xyz, colors=colors, extra=extra)
