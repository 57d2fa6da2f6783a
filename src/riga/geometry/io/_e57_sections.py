"""How many records an E57 file's point sections really hold, counted from their data
packets (ASTM E2807, sections 9.3-9.4), to check each scan's declared ``recordCount``.

libE57 reads exactly ``recordCount`` records and stops: a count that understates the
data drops the rest without a word (the pages' CRCs hold, since only the XML changed).
The packets say how many bytes each field's bytestream carries; for a float field
(4 or 8 bytes a record, the coordinates of most writers) that is the record count
exactly. Integer and scaled-integer fields are bit-packed with padding per packet,
so for those no count is claimed.
"""

from __future__ import annotations

import re
import struct
from typing import BinaryIO

_PAGE, _PAYLOAD = 1024, 1020  # physical page: 1020 logical bytes + a CRC-32C
_POINTS = re.compile(rb"<(?:\w+:)?points\b[^>]*>")
_ATTR = re.compile(rb'(\w+)="([^"]*)"')


class _Logical:
    """Logical bytes of a paged E57 file (the CRCs skipped)."""

    def __init__(self, fh: BinaryIO) -> None:
        self.fh = fh

    def read(self, logical: int, n: int) -> bytes:
        out = bytearray()
        while len(out) < n:
            page, within = divmod(logical + len(out), _PAYLOAD)
            self.fh.seek(page * _PAGE + within)
            chunk = self.fh.read(min(_PAYLOAD - within, n - len(out)))
            if not chunk:
                raise EOFError("past the end of the file")
            out += chunk
        return bytes(out)


def _logical(physical: int) -> int:
    return (physical // _PAGE) * _PAYLOAD + physical % _PAGE


def declared_sections(fh: BinaryIO) -> list[tuple[int, int]]:
    """(section's physical offset, declared recordCount) of every ``points`` element, in
    XML order (that of the scans)."""
    fh.seek(0)
    head = fh.read(48)
    _, _, _, _, xml_offset, xml_length, _ = struct.unpack("<8sIIQQQQ", head)
    xml = _Logical(fh).read(_logical(xml_offset), xml_length)
    out = []
    for tag in _POINTS.findall(xml):
        attrs = dict(_ATTR.findall(tag))
        if b"fileOffset" in attrs and b"recordCount" in attrs:
            out.append((int(attrs[b"fileOffset"]), int(attrs[b"recordCount"])))
    return out


def stream_bytes(fh: BinaryIO, physical: int) -> list[int]:
    """Total bytes of each bytestream of the compressed-vector section at ``physical``."""
    src = _Logical(fh)
    start = _logical(physical)
    section_id, length, data_physical, _ = struct.unpack("<B7xQQQ", src.read(start, 32))
    if section_id != 1:
        raise ValueError("not a compressed-vector section")
    pos, end = _logical(data_physical), start + length
    totals: list[int] = []
    while pos + 4 <= end:
        kind, _, minus1 = struct.unpack("<BBH", src.read(pos, 4))
        if kind == 1:  # data packet: bytestream count, then each bytestream's length
            (count,) = struct.unpack("<H", src.read(pos + 4, 2))
            lengths = struct.unpack(f"<{count}H", src.read(pos + 6, 2 * count))
            totals += [0] * (count - len(totals))
            for k, n in enumerate(lengths):
                totals[k] += n
        elif kind not in (0, 2):  # index / empty packets carry no records
            raise ValueError(f"unknown packet type {kind}")
        pos += minus1 + 1
    return totals


def records_held(fh: BinaryIO, physical: int, float_sizes: list[int | None]) -> int | None:
    """Records in the section at ``physical``, from the first field that is a float
    (``float_sizes``: bytes a record of each prototype field, None for bit-packed ones);
    None when no field gives an exact count."""
    totals = stream_bytes(fh, physical)
    for k, size in enumerate(float_sizes):
        if size and k < len(totals):
            return totals[k] // size if totals[k] % size == 0 else -1
    return None
