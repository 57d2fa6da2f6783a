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
Intensity is kept in ``extra["intensity"]`` (raw values); colours (16-bit) are carried when
the file's colour fields are not all zero.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from riga.errors import InputError
from riga.geometry.cloud import PointCloud
from riga.geometry.io._base import finish, first_line, library_error, native_stderr, read_head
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
    _check_layout(path, label)
    try:
        with open(path, "rb") as fh:  # the header alone: laspy.open would start a LAZ decompressor
            header = laspy.LasHeader.read_from(fh)
    except BaseException as exc:  # laspy's own errors, struct errors of a cut header
        if not library_error(exc):
            raise
        raise InputError(f"could not read {label}: bad LAS header ({first_line(exc)})") from None
    n = int(header.point_count)
    _check_header(header, label)
    # lazrs panics on some corrupt data (pyo3 makes that an exception, which becomes the
    # InputError) but Rust prints its own report to fd 2 first: held back, dropped then
    with native_stderr():
        if header.are_points_compressed:  # before lazrs sees the file: it trusts the chunk table
            _check_laz_chunks(path, header, n, label)
        else:
            _check_las_size(path, header, n, label)
        if n == 0:  # after the checks: a count of 0 may be a lie too
            raise InputError(f"{label} contains no points (its header declares 0)")
        try:
            reader = laspy.open(str(path))
        except BaseException as exc:
            if not library_error(exc):
                raise
            raise InputError(f"could not read {label}: the file is truncated or corrupt ({first_line(exc)})") from None
        with reader:
            return _read_points(reader, reader.header, n, label, extra, voxel_size, chunk_points)


def _laspy(label: str):
    try:
        import laspy
    except ImportError:
        raise InputError(f"{label}: reading LAS/LAZ files needs laspy, which is not installed: {_INSTALL}") from None
    return laspy


def _check_layout(path: Path, label: str) -> None:
    """The header's own sizes must fit the file before laspy reads it: laspy loops over
    ``number of VLRs`` as written (a flipped byte makes that millions, minutes and GBs)."""
    size = path.stat().st_size
    with open(path, "rb") as fh:
        raw = fh.read(375)
    if len(raw) < 227:
        raise InputError(f"could not read {label}: the file is truncated (a LAS header takes 227 bytes, "
                         f"the file has {len(raw)})")
    header_size, data, vlrs = struct.unpack_from("<HII", raw, 94)
    if not 227 <= header_size <= data <= size or header_size + 54 * vlrs > data:
        raise InputError(f"could not read {label}: bad LAS header (header size {header_size}, {vlrs} VLRs and "
                         f"point data at byte {data} do not fit a {size}-byte file)")
    if raw[24] == 1 and raw[25] >= 4 and len(raw) >= 247:  # LAS 1.4: extended VLRs after the points
        evlr_start, evlrs = struct.unpack_from("<QI", raw, 235)
        if evlrs and not (data <= evlr_start and evlr_start + 60 * evlrs <= size):
            raise InputError(f"could not read {label}: bad LAS header ({evlrs} EVLRs at byte {evlr_start} do not "
                             f"fit a {size}-byte file)")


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
    the count needs; variable-size chunks: their counts add up to it). Its location and
    chunk count are checked here first: lazrs allocates what they say, and a corrupt count
    aborts the process (a failed allocation in Rust is no exception)."""
    try:
        import lazrs
    except ImportError:
        raise InputError(f"{label}: reading .laz files needs lazrs, which is not installed: {_INSTALL}") from None
    vlr = next((v for v in header.vlrs if getattr(v, "record_id", None) == 22204), None)
    if vlr is None or len(vlr.record_data) < 34:
        raise InputError(f"could not read {label}: a compressed LAS without a valid LASzip record")
    (chunk_size,) = struct.unpack_from("<I", vlr.record_data, 12)
    start, size = int(header.offset_to_point_data), path.stat().st_size
    with open(path, "rb") as fh:
        fh.seek(start)
        head = fh.read(8)
        (table,) = struct.unpack("<q", head) if len(head) == 8 else (-2,)
        if table == -1 and size >= 8:  # written as a stream: the offset is in the last 8 bytes
            fh.seek(size - 8)
            (table,) = struct.unpack("<q", fh.read(8))
        if not start + 8 <= table <= size - 8:
            raise InputError(f"could not read {label}: the file is truncated or corrupt (its LAZ chunk table "
                             f"offset {table} lies outside the {size}-byte file)")
        fh.seek(table)
        _, chunks = struct.unpack("<II", fh.read(8))
    variable = chunk_size == 0xFFFFFFFF
    if not variable and chunk_size > max(n, 1 << 20):  # lazrs allocates a whole chunk of records
        raise InputError(f"could not read {label}: its LASzip record declares chunks of {chunk_size} points "
                         f"for {n} points (corrupt)")
    if not variable:
        if chunk_size == 0 or chunks != -(-n // chunk_size):
            raise InputError(f"could not read {label}: its header declares {n} points, its LAZ chunk table holds "
                             f"{chunks} chunks of {chunk_size}")
        return
    if chunks > max(n, 1) or chunks > 8 * (size - table):
        raise InputError(f"could not read {label}: its LAZ chunk table declares {chunks} chunks for {n} points")
    try:
        with open(path, "rb") as fh:
            fh.seek(start)
            held = sum(int(c[0]) for c in lazrs.read_chunk_table(fh, lazrs.LazVlr(vlr.record_data)))
    except BaseException as exc:
        if not library_error(exc):
            raise
        raise InputError(f"could not read {label}: the file is truncated or corrupt (its LAZ chunk table: "
                         f"{first_line(exc)})") from None
    if held != n:
        raise InputError(f"could not read {label}: its header declares {n} points, its LAZ chunk table holds {held}")


def _read_points(reader, header, n: int, label: str, extra: dict, voxel: float, chunk: int) -> PointCloud:
    names = set(header.point_format.dimension_names)
    has_rgb = {"red", "green", "blue"} <= names
    stream = VoxelStream(voxel) if voxel > 0 else None
    parts: list[list] = []  # per chunk: [xyz (k, 3) float64, intensity (k,) uint16, rgb (k, 3) uint16 | None]
    done = 0
    try:
        for points in reader.chunk_iterator(int(chunk)):
            k = len(points)
            if done + k > n:
                raise InputError(f"could not read {label}: the file holds more points than its header's {n}")
            c = np.stack([np.asarray(points.x), np.asarray(points.y), np.asarray(points.z)], axis=1)
            if not np.isfinite(c).all():
                raise InputError(f"could not read {label}: its scales and offsets give non-finite coordinates")
            rows = slice(None) if stream is None else stream.keep(c)
            rgb = np.stack([np.asarray(points[d]) for d in ("red", "green", "blue")], axis=1)[rows] if has_rgb else None
            parts.append([c[rows], np.array(points.intensity)[rows], rgb])
            done += k
    except InputError:
        raise
    except BaseException as exc:  # lazrs: "failed to fill whole buffer" on cut data
        if not library_error(exc):
            raise
        raise InputError(f"could not read {label}: the file is truncated or corrupt ({first_line(exc)})") from None
    if done != n:
        raise InputError(f"could not read {label}: the file is truncated (its header declares {n} points, "
                         f"{done} present)")
    xyz = _assemble(parts, 0)
    extra["intensity"] = _assemble(parts, 1).astype(np.float64)
    colors = None
    if has_rgb and any(p[2].any() for p in parts):  # all-zero colour fields: a format that has them, unused
        colors = _assemble(parts, 2) / 65535.0
    extra["las"] = {"points_in_file": n, "scales": list(map(float, header.scales)),
                    "offsets": list(map(float, header.offsets))}
    return finish(label, xyz, colors=colors, extra=extra)


def _assemble(parts: list[list], column: int) -> np.ndarray:
    """One array of the chunks' ``column``, each chunk's piece freed once copied, so the
    whole is never held twice."""
    first = parts[0][column]
    out = np.empty((sum(len(p[column]) for p in parts), *first.shape[1:]), dtype=first.dtype)
    pos = 0
    for p in parts:
        out[pos:pos + len(p[column])] = p[column]
        pos += len(p[column])
        p[column] = None
    return out
