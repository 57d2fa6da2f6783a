"""Survey formats (issue 41): LAS/LAZ through laspy + lazrs, E57 through pye57, on files those
libraries write here; chunked voxelisation equal to voxelising the whole cloud; malformed
files (truncated, lying point count, no points, NaN coordinates) refused with one line; and
``riga register a.laz b.e57 --preset outdoor`` on a real Velodyne pair.

Neither package ships sample files (laspy 2.7, lazrs 0.8, pye57 0.4 wheels hold none), so
the real-data case converts the Velodyne pair in ``outdoor/velodyne-pair``."""

from __future__ import annotations

import struct
import sys
import uuid
import warnings
from pathlib import Path

import numpy as np
import pytest

from riga.errors import InputError
from riga.geometry.io import SUPPORTED_EXTENSIONS, load_cloud
from riga.geometry.sampling import VoxelStream, voxel_downsample

laspy = pytest.importorskip("laspy")
pye57 = pytest.importorskip("pye57")
from pye57 import libe57  # noqa: E402

RNG = np.random.default_rng(41)
UTM = np.array([512_345.0, 5_403_210.0, 230.0])  # easting, northing, height: UTM-sized offsets
CLOUD = RNG.uniform([0, 0, 0], [80.0, 60.0, 12.0], (30_000, 3))  # metres around the offset


def write_las(path: Path, points: np.ndarray, *, version: str = "1.2", point_format: int = 3,
              scale: float = 0.001, offset=(0.0, 0.0, 0.0), intensity: np.ndarray | None = None) -> Path:
    h = laspy.LasHeader(point_format=point_format, version=version)
    h.offsets, h.scales = np.asarray(offset, dtype=float), [scale] * 3
    las = laspy.LasData(h)
    las.x, las.y, las.z = points[:, 0], points[:, 1], points[:, 2]
    if intensity is not None:
        las.intensity = intensity
    las.write(str(path))
    return path


def las_values(path: Path) -> np.ndarray:
    """The file's points as its integers and header say: X * scale + offset, in float64."""
    las = laspy.read(str(path))
    raw = np.stack([np.asarray(las.X), np.asarray(las.Y), np.asarray(las.Z)], axis=1).astype(np.float64)
    return raw * np.asarray(las.header.scales) + np.asarray(las.header.offsets)


def _quat(axis, angle: float) -> np.ndarray:
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])


def _rot(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def write_e57(path: Path, scans: list[tuple[np.ndarray, np.ndarray, np.ndarray]], invalid=None) -> Path:
    """Scans of world points, each stored in its own scanner frame under its pose (q, t),
    as a scanner writes them: local = R^T (world - t)."""
    e = pye57.E57(str(path), mode="w")
    for k, (world, q, t) in enumerate(scans):
        local = (world - t) @ _rot(q)
        data = {"cartesianX": local[:, 0], "cartesianY": local[:, 1], "cartesianZ": local[:, 2]}
        if invalid is not None and k == 0:
            data["cartesianInvalidState"] = invalid.astype(np.int8)
        e.write_scan_raw(data, name=f"scan {k}", rotation=q, translation=t)
    e.close()
    return path


def e57_stored(path: Path) -> list[np.ndarray]:
    """Each scan's points as stored (scanner frame, float64 of the file's values)."""
    e = pye57.E57(str(path))
    out = [np.stack([d["cartesianX"], d["cartesianY"], d["cartesianZ"]], 1)
           for d in (e.read_scan_raw(i) for i in range(e.scan_count))]
    e.close()
    return out


def write_raw_e57(path: Path, fields: dict[str, np.ndarray]) -> Path:
    """One scan of the given double fields (e.g. spherical coordinates only, or a NaN
    coordinate), written through libE57: pye57's writer knows only finite cartesian scans."""
    e = pye57.E57(str(path), mode="w")
    imf = e.image_file
    scan = libe57.StructureNode(imf)
    scan.set("guid", libe57.StringNode(imf, "{%s}" % uuid.uuid4()))
    proto = libe57.StructureNode(imf)
    for name, values in fields.items():
        lo, hi = float(np.nanmin(values)), float(np.nanmax(values))
        proto.set(name, libe57.FloatNode(imf, lo, libe57.E57_DOUBLE, lo, hi))
    points = libe57.CompressedVectorNode(imf, proto, libe57.VectorNode(imf, True))
    scan.set("points", points)
    e.data3d.append(scan)
    n = len(next(iter(fields.values())))
    arrays, buffers = e.make_buffers(list(fields), n)
    for name, values in fields.items():
        arrays[name][:] = values
    writer = points.writer(buffers)
    writer.write(n)
    writer.close()
    e.close()
    return path


# ------------------------------------------------------------------------------ LAS / LAZ


@pytest.mark.parametrize("ext", [".las", ".laz"])
@pytest.mark.parametrize("version,fmt", [("1.2", 0), ("1.2", 3), ("1.4", 6), ("1.4", 7)])
def test_las_gives_exactly_its_points_at_utm_offsets(tmp_path, ext, version, fmt):
    inten = RNG.integers(0, 65535, len(CLOUD)).astype(np.uint16)
    p = write_las(tmp_path / f"a{ext}", CLOUD + UTM, version=version, point_format=fmt, offset=UTM,
                  intensity=inten)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        c = load_cloud(p)
    assert c.points.dtype == np.float64 and len(c) == len(CLOUD)
    np.testing.assert_array_equal(c.points, las_values(p))  # the header's scale and offset, exactly
    assert np.abs(c.points - (CLOUD + UTM)).max() <= 0.0005 + 1e-9  # within half the 1 mm scale
    assert c.points[:, 1].min() > 5.4e6  # not recentred: the caller's choice
    np.testing.assert_array_equal(c.extra["intensity"], inten.astype(np.float64))


def test_las_scale_and_offset_come_from_the_header(tmp_path):
    a = write_las(tmp_path / "a.las", CLOUD, scale=0.01, offset=[100.0, -50.0, 3.0])
    b = write_las(tmp_path / "b.las", CLOUD, scale=0.0001, offset=[0.0, 0.0, 0.0])
    ca, cb = load_cloud(a), load_cloud(b)
    assert np.abs(ca.points - CLOUD).max() <= 0.005 + 1e-9 and np.abs(ca.points - CLOUD).max() > 0.001
    assert np.abs(cb.points - CLOUD).max() <= 0.00005 + 1e-9
    np.testing.assert_array_equal(ca.points, las_values(a))


@pytest.mark.parametrize("ext", [".las", ".laz"])
@pytest.mark.parametrize("voxel", [0.05, 0.3, 2.0])
def test_chunked_voxelisation_equals_voxelising_the_whole_cloud(tmp_path, ext, voxel):
    from riga.geometry.io.las import load_las

    dup = np.concatenate([CLOUD, CLOUD[::3] + 1e-4])  # later duplicates of earlier voxels
    p = write_las(tmp_path / f"v{ext}", dup + UTM, offset=UTM)
    full = load_cloud(p)
    want = full.points[voxel_downsample(full.points, voxel)]
    for chunk in (997, 10_000, 10**7):
        got = load_las(p, "v", {}, voxel_size=voxel, chunk_points=chunk)
        np.testing.assert_array_equal(got.points, want)
    c = load_cloud(p, voxel_size=voxel)
    np.testing.assert_array_equal(c.points, want)
    assert len(c.extra["intensity"]) == len(want)


def test_voxel_stream_matches_voxel_downsample_under_any_chunking():
    rng = np.random.default_rng(3)
    for span, voxel in ((5.0, 0.05), (5e3, 0.5), (1e8, 0.01)):  # the last too wide to pack
        pts = rng.uniform(-span, span, (20_000, 3))
        pts[10_000:] = pts[:10_000] + rng.normal(scale=voxel / 10, size=(10_000, 3))
        want = voxel_downsample(pts, voxel)
        cuts = np.sort(rng.choice(len(pts), 7, replace=False))
        stream, got, start = VoxelStream(voxel), [], 0
        for stop in [*cuts, len(pts)]:
            got.append(stream.keep(pts[start:stop]) + start)
            start = stop
        np.testing.assert_array_equal(np.concatenate(got), want)


def _set(path: Path, offset: int, fmt: str, value) -> Path:
    raw = bytearray(path.read_bytes())
    raw[offset:offset + struct.calcsize(fmt)] = struct.pack(fmt, value)
    path.write_bytes(bytes(raw))
    return path


def _cut(path: Path, n: int) -> Path:
    path.write_bytes(path.read_bytes()[:-n])
    return path


N = len(CLOUD)
# (id, builder (folder -> path), message); LAS 1.2 keeps its count at byte 107, 1.4 at 247 (uint64)
LAS_REFUSED = [
    ("las-count-more", lambda d: _set(write_las(d / "a.las", CLOUD), 107, "<I", N + 1000),
     rf"the file is truncated \(its header declares {N + 1000} points of 34 bytes"),
    ("las-count-fewer", lambda d: _set(write_las(d / "a.las", CLOUD), 107, "<I", N - 1000),
     rf"holds more data than its header declares \(its header declares {N - 1000} points"),
    ("las-count-zero-with-data", lambda d: _set(write_las(d / "a.las", CLOUD), 107, "<I", 0),
     r"holds more data than its header declares \(its header declares 0 points"),
    ("las14-count-fewer", lambda d: _set(write_las(d / "a.las", CLOUD, version="1.4", point_format=6), 247, "<Q", N - 1),
     r"holds more data than its header declares"),
    ("las-truncated-mid-record", lambda d: _cut(write_las(d / "a.las", CLOUD), 1000), r"the file is truncated"),
    ("las-truncated-whole-records", lambda d: _cut(write_las(d / "a.las", CLOUD), 34 * 100),
     rf"the file is truncated \(its header declares {N} points .* {(N - 100) * 34} bytes of point data"),
    ("las-nan-scale", lambda d: _set(write_las(d / "a.las", CLOUD), 131, "<d", float("nan")),
     r"scales \[nan, 0.001, 0.001\] .* must be finite"),
    ("las-inf-offset", lambda d: _set(write_las(d / "a.las", CLOUD), 163, "<d", float("inf")),
     r"offsets .*inf.* must be finite"),
    ("las-zero-scale", lambda d: _set(write_las(d / "a.las", CLOUD), 147, "<d", 0.0), r"the scales non-zero"),
    ("las-no-points", lambda d: write_las(d / "a.las", CLOUD[:0]), r"a\.las contains no points"),
    ("las-garbage", lambda d: (d / "a.las").write_bytes(b"LASF" + b"\x07" * 50) and d / "a.las",
     r"the file is truncated \(a LAS header takes 227 bytes, the file has 54\)"),
    ("las-not-las", lambda d: (d / "a.las").write_bytes(b"PK\x03\x04" * 100) and d / "a.las", r"not a LAS file"),
    ("laz-count-more-chunks", lambda d: _set(write_las(d / "a.laz", CLOUD), 107, "<I", 3 * 50_000),
     r"its header declares 150000 points, its LAZ chunk table holds 1 chunks of 50000"),
    ("laz-count-more", lambda d: _set(write_las(d / "a.laz", CLOUD), 107, "<I", N + 10),
     r"the file is truncated or corrupt"),
    ("laz-truncated", lambda d: _cut(write_las(d / "a.laz", CLOUD), 5000), r"the file is truncated or corrupt"),
    ("laz-no-points", lambda d: write_las(d / "a.laz", CLOUD[:0]), r"a\.laz contains no points"),
    # found by a byte-flip sweep: laspy loops over the VLR count as written; lazrs allocates
    # what the chunk size and chunk count say (an abort), and panics on corrupt table entries
    ("las-vlr-count-huge", lambda d: _set(write_las(d / "a.las", CLOUD), 100, "<I", 10_000_000),
     r"bad LAS header \(header size 227, 10000000 VLRs and point data at byte"),
    ("laz-chunk-size-huge", lambda d: _set(write_las(d / "a.laz", CLOUD), 227 + 54 + 12, "<I", 3_000_000_000),
     r"its LASzip record declares chunks of 3000000000 points for 30000 points"),
    ("laz-chunk-count-huge", lambda d: _set(_laz(d), _chunk_table(d / "a.laz") + 4, "<I", 2**31),
     r"its header declares 30000 points, its LAZ chunk table holds 2147483648 chunks of 50000"),
    ("laz-chunk-table-offset-outside", lambda d: _set(_laz(d), _point_data(d / "a.laz"), "<q", 10**12),
     r"its LAZ chunk table offset 1000000000000 lies outside the"),
]


def _laz(d: Path) -> Path:
    return write_las(d / "a.laz", CLOUD)


def _point_data(p: Path) -> int:
    return struct.unpack_from("<I", p.read_bytes(), 96)[0]


def _chunk_table(p: Path) -> int:
    return struct.unpack_from("<q", p.read_bytes(), _point_data(p))[0]


def _fill_after(p: Path, start: int, value: int) -> Path:
    raw = p.read_bytes()
    p.write_bytes(raw[:start] + bytes([value]) * (len(raw) - start))
    return p


@pytest.mark.parametrize("case", LAS_REFUSED, ids=[c[0] for c in LAS_REFUSED])
def test_malformed_las_is_refused_with_one_line(case, tmp_path, capfd):
    _, build, message = case
    p = build(tmp_path)
    capfd.readouterr()
    with pytest.raises(InputError, match=message) as err:
        load_cloud(p)
    assert "\n" not in str(err.value) and p.name in str(err.value)
    assert capfd.readouterr() == ("", "")  # nothing of lazrs's own (a Rust panic prints a report)


def test_lazrs_panic_is_one_line_from_the_cli(tmp_path):
    """Corrupt chunk-table entries make lazrs panic ("capacity overflow"): pyo3 raises that as
    a BaseException, and Rust prints a report with a backtrace to fd 2 first. The command must
    still give exit 2 and one line (run as a user runs it: a fresh process, one thread)."""
    import os
    import subprocess

    p = _fill_after(_laz(tmp_path), _chunk_table(tmp_path / "a.laz") + 8, 0xFF)
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1] / "src"), "RUST_BACKTRACE": "1"}
    proc = subprocess.run([sys.executable, "-m", "riga.cli", "register", str(p), str(p)], capture_output=True,
                          text=True, timeout=300, env=env)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.splitlines() == [f"riga: error: could not read source ({p}): the file is truncated or "
                                        "corrupt (capacity overflow)"], proc.stderr


def test_las_colours_carried_only_when_the_file_has_them(tmp_path):
    rgb = RNG.integers(0, 65536, (len(CLOUD), 3)).astype(np.uint16)
    h = laspy.LasHeader(point_format=3, version="1.2")
    h.scales, h.offsets = [0.001] * 3, [0.0] * 3
    las = laspy.LasData(h)
    las.x, las.y, las.z = CLOUD.T
    las.red, las.green, las.blue = rgb.T
    las.write(str(tmp_path / "c.laz"))
    np.testing.assert_array_equal(load_cloud(tmp_path / "c.laz").colors, rgb / 65535.0)
    assert load_cloud(write_las(tmp_path / "z.laz", CLOUD)).colors is None  # format 3, colour fields all 0


def test_laz_count_understating_whole_chunks_is_refused(tmp_path):
    big = np.concatenate([CLOUD] * 4)  # 120,000 points: 3 chunks of 50,000
    p = _set(write_las(tmp_path / "a.laz", big), 107, "<I", 90_000)
    with pytest.raises(InputError, match=r"declares 90000 points, its LAZ chunk table holds 3 chunks of 50000"):
        load_cloud(p)


# ------------------------------------------------------------------------------ E57

POSE_A = (_quat([0, 0, 1], 0.7), np.array([12.0, -3.0, 1.5]))
POSE_B = (_quat([1, 2, 3], 2.5), np.array([-40.0, 25.0, 0.25]))


def test_e57_scans_come_out_in_one_frame(tmp_path):
    world = CLOUD[:20_000]
    p = write_e57(tmp_path / "two.e57", [(world[:12_000], *POSE_A), (world[12_000:], *POSE_B)])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        c = load_cloud(p)
    stored = e57_stored(p)
    want = np.concatenate([stored[0] @ _rot(POSE_A[0]).T + POSE_A[1], stored[1] @ _rot(POSE_B[0]).T + POSE_B[1]])
    assert c.points.dtype == np.float64 and c.extra["e57"] == {"scans": 2}
    np.testing.assert_allclose(c.points, want, rtol=0, atol=1e-12)
    # pye57 stores single-precision floats: the world points come back to float32 rounding
    np.testing.assert_allclose(c.points, world, rtol=0, atol=2e-5)
    assert np.abs(stored[1] - world[12_000:]).max() > 10.0  # the pose mattered


def test_e57_voxelised_while_reading_equals_voxelising_the_whole(tmp_path):
    from riga.geometry.io.e57 import load_e57

    p = write_e57(tmp_path / "two.e57", [(CLOUD[:15_000], *POSE_A), (CLOUD[10_000:], *POSE_B)])
    full = load_cloud(p)
    for voxel in (0.1, 1.0):
        want = full.points[voxel_downsample(full.points, voxel)]
        for chunk in (1_000, 10**6):
            np.testing.assert_array_equal(load_e57(p, "x", {}, voxel_size=voxel, chunk_points=chunk).points, want)


def test_e57_spherical_scan_converted(tmp_path):
    rng = np.random.default_rng(5)
    rae = np.stack([rng.uniform(1, 50, 5000), rng.uniform(-np.pi, np.pi, 5000), rng.uniform(-1.2, 1.2, 5000)], 1)
    names = ("sphericalRange", "sphericalAzimuth", "sphericalElevation")
    c = load_cloud(write_raw_e57(tmp_path / "sph.e57", dict(zip(names, rae.T))))
    r, az, el = rae.T
    want = np.stack([r * np.cos(el) * np.cos(az), r * np.cos(el) * np.sin(az), r * np.sin(el)], 1)
    np.testing.assert_allclose(c.points, want, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(c.points, axis=1), r, rtol=1e-12)


def test_e57_invalid_points_dropped_with_a_warning(tmp_path):
    state = np.zeros(5000, dtype=np.int8)
    state[[3, 10, 400]] = [1, 2, 2]
    p = write_e57(tmp_path / "inv.e57", [(CLOUD[:5000], *POSE_A)], invalid=state)
    with pytest.warns(UserWarning, match=r"inv\.e57: dropped 3 points the file marks invalid"):
        c = load_cloud(p)
    assert len(c) == 4997
    np.testing.assert_allclose(c.points, np.delete(CLOUD[:5000], [3, 10, 400], axis=0), atol=2e-5)


_CRC = []


def _crc32c(data: bytes) -> int:
    if not _CRC:
        for i in range(256):
            c = i
            for _ in range(8):
                c = (c >> 1) ^ 0x82F63B78 if c & 1 else c >> 1
            _CRC.append(c)
    c = 0xFFFFFFFF
    for b in data:
        c = _CRC[(c ^ b) & 0xFF] ^ (c >> 8)
    return c ^ 0xFFFFFFFF


def _lie_e57(path: Path, declared: int) -> Path:
    """Rewrite the first scan's ``recordCount`` (same digit count) and the CRC-32C of every
    1024-byte page (1020 bytes of data each), as a careless editor or writer would leave it:
    libE57 checks pages, not counts."""
    raw = path.read_bytes()
    pages = [bytearray(raw[k:k + 1020]) for k in range(0, len(raw), 1024)]
    logical = bytearray(b"".join(pages))
    i = logical.index(b'recordCount="') + 13
    j = logical.index(b'"', i)
    assert j - i == len(str(declared))
    logical[i:j] = str(declared).encode()
    out = bytearray()
    for k in range(0, len(logical), 1020):
        page = bytes(logical[k:k + 1020])
        out += page + struct.pack(">I", _crc32c(page))
    path.write_bytes(bytes(out))
    return path


def _nan_e57(d: Path) -> Path:
    pts = CLOUD[:3000].copy()
    pts[7, 1] = np.nan
    return write_raw_e57(d / "nan.e57", {"cartesianX": pts[:, 0], "cartesianY": pts[:, 1], "cartesianZ": pts[:, 2]})


def _empty_e57(d: Path) -> Path:
    e = pye57.E57(str(d / "empty.e57"), mode="w")
    e.close()
    return d / "empty.e57"


E57_REFUSED = [
    ("e57-count-more", lambda d: _lie_e57(write_e57(d / "a.e57", [(CLOUD[:20_000], *POSE_A)]), 29_999),
     r"the file is truncated \(scan 0 declares 29999 points, its data packets hold 20000\)"),
    ("e57-count-fewer", lambda d: _lie_e57(write_e57(d / "a.e57", [(CLOUD[:20_000], *POSE_A)]), 19_999),
     r"holds more data than it declares \(scan 0 declares 19999 points, its data packets hold 20000\)"),
    ("e57-truncated", lambda d: _cut(write_e57(d / "a.e57", [(CLOUD[:20_000], *POSE_A)]), 3000),
     r"the file is truncated or padded"),
    ("e57-padded", lambda d: (lambda p: p.write_bytes(p.read_bytes() + b"\0" * 1024) and p)(
        write_e57(d / "a.e57", [(CLOUD[:2000], *POSE_A)])), r"the file is truncated or padded"),
    ("e57-flipped-byte", lambda d: (lambda p: p.write_bytes(p.read_bytes()[:5000] + b"\xff" + p.read_bytes()[5001:]) and p)(
        write_e57(d / "a.e57", [(CLOUD[:20_000], *POSE_A)])), r"checksum does not match: the file is corrupt"),
    ("e57-nan-coordinate", _nan_e57, r"scan 0 holds non-finite coordinates at points the file does not mark invalid"),
    ("e57-no-scans", _empty_e57, r"empty\.e57 contains no points \(it holds no scans\)"),
    ("e57-not-e57", lambda d: (d / "a.e57").write_bytes(b"ASTN" * 300) and d / "a.e57", r"not an E57 file"),
]


@pytest.mark.parametrize("case", E57_REFUSED, ids=[c[0] for c in E57_REFUSED])
def test_malformed_e57_is_refused_with_one_line(case, tmp_path, capfd):
    _, build, message = case
    p = build(tmp_path)
    capfd.readouterr()
    with pytest.raises(InputError, match=message) as err:
        load_cloud(p)
    assert "\n" not in str(err.value) and p.name in str(err.value)
    out, errtext = capfd.readouterr()
    assert out == "" and errtext == ""  # libE57 prints nothing of its own


# ------------------------------------------------------------------------------ optional packages


@pytest.mark.parametrize("ext,module,package", [(".las", "laspy", "laspy"), (".laz", "lazrs", "lazrs"),
                                                (".e57", "pye57", "pye57")])
def test_missing_package_gives_one_line_naming_it(tmp_path, monkeypatch, ext, module, package):
    p = tmp_path / f"a{ext}"
    if ext == ".e57":
        write_e57(p, [(CLOUD[:100], *POSE_A)])
    else:
        write_las(p, CLOUD[:100])
    monkeypatch.setitem(sys.modules, module, None)  # import fails as if not installed
    with pytest.raises(InputError, match=rf"needs {package}, which is not installed: pip install .*riga\[survey\]"):
        load_cloud(p)


def test_survey_extensions_listed():
    assert {".las", ".laz", ".e57"} <= set(SUPPORTED_EXTENSIONS)


# ------------------------------------------------------------------------------ real data, the CLI


def test_register_laz_and_e57_from_a_real_velodyne_pair(data_root, tmp_path, capsys):
    """The issue's command as written: the Velodyne pair as a LAZ (mm scale, a UTM-like offset
    in the header subtracted back by its scale) and an E57 whose one scan is stored in a
    turned scanner frame under its pose; riga must find the pair's ground truth."""
    from riga.cli import main

    pair = data_root / "outdoor" / "velodyne-pair"
    src = load_cloud(pair / "source.ply").points
    tgt = load_cloud(pair / "target.ply").points
    T_gt = np.loadtxt(pair / "T_target_source.txt")
    write_las(tmp_path / "a.laz", src)
    q, t = _quat([0.3, -1.0, 0.2], 2.0), np.array([25.0, -7.0, 3.0])
    write_e57(tmp_path / "b.e57", [(tgt, q, t)])
    assert np.abs(load_cloud(tmp_path / "b.e57").points - tgt).max() < 1e-4  # the pose undone

    code = main(["register", str(tmp_path / "a.laz"), str(tmp_path / "b.e57"), "--preset", "outdoor",
                 "--out-transform", str(tmp_path / "T.txt")])
    assert code == 0, capsys.readouterr().err
    T = np.loadtxt(tmp_path / "T.txt")
    dR = T[:3, :3] @ T_gt[:3, :3].T
    rre = np.degrees(np.arccos(np.clip((np.trace(dR) - 1) / 2, -1, 1)))
    rte = np.linalg.norm(T[:3, 3] - T_gt[:3, 3])
    assert rre < 1.0 and rte < 0.2, (rre, rte)
