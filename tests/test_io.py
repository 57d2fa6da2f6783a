"""Tests of riga.geometry.io: every format round-trips, real files load, bad input is an InputError."""

from __future__ import annotations

import collections
import os
import warnings
from pathlib import Path

import numpy as np
import open3d as o3d
import pytest
import torch

from riga.errors import InputError
from riga.geometry.cloud import PointCloud
from riga.geometry.io import SAVE_EXTENSIONS, SUPPORTED_EXTENSIONS, load_cloud, save_cloud

RNG = np.random.default_rng(1234)
PTS = RNG.normal(scale=2.0, size=(50, 3))  # float64, known values
_n = RNG.normal(size=(50, 3))
NRM = _n / np.linalg.norm(_n, axis=1, keepdims=True)


def _o3d_cloud(points, normals=None, colors=None):
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    if normals is not None:
        pc.normals = o3d.utility.Vector3dVector(normals)
    if colors is not None:
        pc.colors = o3d.utility.Vector3dVector(colors)
    return pc


def _pcd_data_kind(path: Path) -> str:
    for line in path.read_bytes().split(b"\n")[:20]:
        if line.startswith(b"DATA"):
            return line.split()[1].decode()
    raise AssertionError("no DATA line")


def _load_quiet(*args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a clean file must not warn
        return load_cloud(*args, **kwargs)


# --------------------------------------------------------------------------------------
# round trips through tiny files
# --------------------------------------------------------------------------------------


def test_ply_round_trip_exact_with_colors_and_normals(tmp_path):
    colors = RNG.random((50, 3))
    p = tmp_path / "a.PLY"  # extension is case-insensitive
    assert o3d.io.write_point_cloud(str(p), _o3d_cloud(PTS, NRM, colors))
    c = _load_quiet(p)
    assert c.points.dtype == np.float64 and c.points.shape == (50, 3)
    np.testing.assert_array_equal(c.points, PTS)  # PLY stores doubles
    assert c.normals is None  # file normals only on request
    np.testing.assert_allclose(c.colors, colors, atol=1 / 255)  # stored as uchar
    c = _load_quiet(p, use_file_normals=True)
    np.testing.assert_allclose(c.normals, NRM, atol=1e-12)
    assert c.extra["name"] == str(p)


@pytest.mark.parametrize(
    "kind,kwargs,atol",
    [
        ("ascii", dict(write_ascii=True), 1e-9),
        ("binary", dict(write_ascii=False, compressed=False), 0.0),
        ("binary_compressed", dict(write_ascii=False, compressed=True), 0.0),
    ],
)
def test_pcd_round_trip(tmp_path, kind, kwargs, atol):
    p = tmp_path / f"c_{kind}.pcd"
    assert o3d.io.write_point_cloud(str(p), _o3d_cloud(PTS, NRM), **kwargs)
    assert _pcd_data_kind(p) == kind
    c = _load_quiet(p, use_file_normals=True)
    assert len(c) == 50
    if kind == "ascii":
        np.testing.assert_allclose(c.points, PTS, rtol=0, atol=atol)
    else:  # Open3D writes float32 fields
        np.testing.assert_array_equal(c.points, PTS.astype(np.float32).astype(np.float64))
    np.testing.assert_allclose(c.normals, NRM, atol=1e-6)


def test_xyz_commas_comments_extra_columns(tmp_path):
    p = tmp_path / "a.xyz"
    lines = ["# x, y, z, intensity", ""]
    lines += [f"{x!r}, {y!r}, {z!r}, 7" for x, y, z in PTS[:25].tolist()]
    lines += [f"{x!r}\t{y!r} {z!r}" for x, y, z in PTS[25:].tolist()]  # whitespace rows, fewer columns
    p.write_text("\n".join(lines) + "\n")
    c = _load_quiet(p)
    np.testing.assert_array_equal(c.points, PTS)
    assert c.normals is None


def test_xyzn_normals_only_when_asked(tmp_path):
    p = tmp_path / "a.xyzn"
    np.savetxt(p, np.hstack([PTS, NRM]), fmt="%.17g")
    assert _load_quiet(p).normals is None
    c = _load_quiet(p, use_file_normals=True)
    np.testing.assert_array_equal(c.points, PTS)
    np.testing.assert_allclose(c.normals, NRM, atol=1e-15)


def test_xyzn_non_finite_normals_dropped_with_warning(tmp_path):
    data = np.hstack([PTS, NRM])
    data[3, 4] = np.nan
    p = tmp_path / "a.xyzn"
    np.savetxt(p, data, fmt="%.17g")
    with pytest.warns(UserWarning, match=r"ignoring the file's normals: 1 of 50"):
        c = load_cloud(p, use_file_normals=True)
    assert c.normals is None and len(c) == 50


def test_pts_with_count_header(tmp_path):
    p = tmp_path / "a.pts"
    body = "\n".join(f"{x!r} {y!r} {z!r} 12 200 30 40" for x, y, z in PTS.tolist())
    p.write_text(f"{len(PTS)}\n{body}\n")
    np.testing.assert_array_equal(_load_quiet(p).points, PTS)
    q = tmp_path / "b.pts"  # and without the header
    q.write_text(body + "\n")
    np.testing.assert_array_equal(_load_quiet(q).points, PTS)


@pytest.mark.parametrize("cols", [3, 6, 7])
def test_npy(tmp_path, cols):
    data = np.hstack([PTS, NRM, np.ones((50, 1))])[:, :cols]
    p = tmp_path / "a.npy"
    np.save(p, data)
    c = _load_quiet(p, use_file_normals=True)
    np.testing.assert_array_equal(c.points, PTS)
    if cols >= 6:
        np.testing.assert_allclose(c.normals, NRM, atol=1e-15)
    else:
        assert c.normals is None


def test_npy_float32_and_structured(tmp_path):
    p = tmp_path / "f.npy"
    np.save(p, PTS.astype(np.float32))
    c = _load_quiet(p)
    assert c.points.dtype == np.float64
    np.testing.assert_array_equal(c.points, PTS.astype(np.float32))
    rec = np.zeros(50, dtype=[("x", "f8"), ("y", "f8"), ("z", "f8"), ("t", "f8")])
    rec["x"], rec["y"], rec["z"] = PTS.T
    np.save(tmp_path / "s.npy", rec)
    np.testing.assert_array_equal(_load_quiet(tmp_path / "s.npy").points, PTS)


def test_kitti_bin(tmp_path):
    refl = RNG.random(50).astype(np.float32)
    data = np.hstack([PTS.astype(np.float32), refl[:, None]])
    p = tmp_path / "000000.bin"
    data.tofile(p)
    c = _load_quiet(p)
    np.testing.assert_array_equal(c.points, PTS.astype(np.float32))
    np.testing.assert_array_equal(c.extra["intensity"], refl)


@pytest.mark.parametrize("zipfile", [False, True])
def test_pth_numpy_array(tmp_path, zipfile):
    p = tmp_path / "cloud.pth"
    torch.save(PTS, p, _use_new_zipfile_serialization=zipfile)
    c = _load_quiet(p)
    np.testing.assert_array_equal(c.points, PTS)


def test_pth_tensor_and_float32_array(tmp_path):
    torch.save(torch.from_numpy(PTS.astype(np.float32)), tmp_path / "t.pth")
    np.testing.assert_array_equal(_load_quiet(tmp_path / "t.pth").points, PTS.astype(np.float32))
    torch.save(PTS.astype(np.float32), tmp_path / "f.pth", _use_new_zipfile_serialization=False)
    np.testing.assert_array_equal(_load_quiet(tmp_path / "f.pth").points, PTS.astype(np.float32))


# --------------------------------------------------------------------------------------
# meshes
# --------------------------------------------------------------------------------------

CUBE_V = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
CUBE_QUADS = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]


def _write_cube_obj(path: Path, half: float) -> None:
    lines = [f"v {x * half!r} {y * half!r} {z * half!r}" for x, y, z in CUBE_V.tolist()]
    for q in CUBE_QUADS:
        a, b, c, d = (i + 1 for i in q)
        lines += [f"f {a} {b} {c}", f"f {a} {c} {d}"]
    path.write_text("\n".join(lines) + "\n")


def _write_cube_off(path: Path, half: float, glued: bool) -> None:
    head = "OFF8 6 0" if glued else "OFF\n8 6 0"
    lines = [head, "# a comment"] + [f"{x * half!r} {y * half!r} {z * half!r}" for x, y, z in CUBE_V.tolist()]
    lines += ["4 " + " ".join(map(str, q)) for q in CUBE_QUADS]  # quads: fan-triangulated
    path.write_text("\n".join(lines) + "\n")


def _assert_on_cube(points: np.ndarray, half: float) -> None:
    assert abs(np.abs(points).max() - half) <= 1e-9
    np.testing.assert_allclose(np.abs(points).max(axis=1), half, atol=1e-9)  # every point on a face


def test_obj_cube_sampling(tmp_path):
    p = tmp_path / "cube.obj"
    half = 0.75
    _write_cube_obj(p, half)
    c = _load_quiet(p, mesh_samples=3000, seed=5, use_file_normals=True)
    assert len(c) == 3000
    _assert_on_cube(c.points, half)
    # face normals: axis-aligned unit vectors pointing along the saturated coordinate
    np.testing.assert_allclose(np.linalg.norm(c.normals, axis=1), 1.0, atol=1e-12)
    axis = np.argmax(np.abs(c.points), axis=1)
    np.testing.assert_allclose(np.abs(c.normals[np.arange(3000), axis]), 1.0, atol=1e-12)
    # uniform: each of the 6 faces of equal area gets about 1/6 of the points
    counts = np.bincount(axis * 2 + (c.points[np.arange(3000), axis] > 0), minlength=6)
    assert counts.min() > 400 and counts.max() < 600
    again = _load_quiet(p, mesh_samples=3000, seed=5)
    np.testing.assert_array_equal(again.points, c.points)
    other = _load_quiet(p, mesh_samples=3000, seed=6)
    assert not np.array_equal(other.points, c.points)


@pytest.mark.parametrize("glued", [True, False])
def test_off_cube(tmp_path, glued):
    p = tmp_path / "cube.off"
    _write_cube_off(p, 2.0, glued)
    c = _load_quiet(p, mesh_samples=1000, seed=0)
    assert len(c) == 1000
    _assert_on_cube(c.points, 2.0)


def test_off_without_faces_gives_vertices(tmp_path):
    p = tmp_path / "v.off"
    p.write_text("OFF\n8 0 0\n" + "\n".join(" ".join(map(repr, v)) for v in CUBE_V.tolist()) + "\n")
    np.testing.assert_array_equal(_load_quiet(p).points, CUBE_V)


def test_stl_mesh_sampling(tmp_path):
    mesh = o3d.geometry.TriangleMesh.create_box(2.0, 2.0, 2.0)
    mesh.compute_triangle_normals()
    p = tmp_path / "box.stl"
    assert o3d.io.write_triangle_mesh(str(p), mesh)
    c = _load_quiet(p, mesh_samples=500)
    assert len(c) == 500
    _assert_on_cube(c.points - 1.0, 1.0)


# --------------------------------------------------------------------------------------
# in-memory sources and saving
# --------------------------------------------------------------------------------------


def test_arrays_and_objects():
    c = _load_quiet(np.arange(12).reshape(4, 3))  # integers accepted
    assert c.points.dtype == np.float64 and c.points[3, 2] == 11.0
    c = _load_quiet(np.hstack([PTS, NRM]), use_file_normals=True)
    np.testing.assert_allclose(c.normals, NRM, atol=1e-15)
    assert _load_quiet(np.hstack([PTS, NRM])).normals is None
    c = _load_quiet(_o3d_cloud(PTS, NRM), use_file_normals=True)
    np.testing.assert_array_equal(c.points, PTS)
    np.testing.assert_allclose(c.normals, NRM, atol=1e-15)
    pc = PointCloud(points=PTS, normals=NRM)
    np.testing.assert_array_equal(_load_quiet(pc).normals, NRM)


def test_non_finite_rows_dropped_with_warning():
    data = PTS.copy()
    data[[2, 7], 1] = np.nan
    data[9, 0] = np.inf
    with pytest.warns(UserWarning, match=r"mine: dropped 3 of 50 points with non-finite coordinates"):
        c = load_cloud(data, name="mine")
    assert len(c) == 47 and np.isfinite(c.points).all()
    np.testing.assert_array_equal(c.points, np.delete(PTS, [2, 7, 9], axis=0))
    with pytest.warns(UserWarning, match=r"dropped 3 of 50"):
        c = load_cloud(PointCloud(points=data, normals=NRM))
    np.testing.assert_array_equal(c.normals, np.delete(NRM, [2, 7, 9], axis=0))


@pytest.mark.parametrize("ext", SAVE_EXTENSIONS)
def test_save_round_trip(tmp_path, ext):
    cloud = PointCloud(points=PTS, normals=NRM)
    p = save_cloud(tmp_path / f"out{ext}", cloud)
    assert p.is_file()
    back = _load_quiet(p, use_file_normals=True)
    atol = 1e-6 if ext == ".pcd" else 0.0
    np.testing.assert_allclose(back.points, PTS, rtol=0, atol=atol * 10)
    if ext != ".xyz":
        np.testing.assert_allclose(back.normals, NRM, atol=1e-6)


def test_save_errors(tmp_path):
    cloud = PointCloud(points=PTS)
    with pytest.raises(InputError, match=r"unknown extension '\.txt'.*\.ply"):
        save_cloud(tmp_path / "a.txt", cloud)
    with pytest.raises(InputError, match="does not exist"):
        save_cloud(tmp_path / "nope" / "a.ply", cloud)


# --------------------------------------------------------------------------------------
# real data
# --------------------------------------------------------------------------------------


def test_real_3dmatch_pth_fragment(data_root):
    c = _load_quiet(data_root / "3dmatch/fragments/7-scenes-redkitchen/cloud_bin_0.pth")
    assert 15_000 <= len(c) <= 25_000
    assert c.points.dtype == np.float64 and np.isfinite(c.points).all()
    extent = c.points.max(0) - c.points.min(0)
    assert np.all(extent > 0.5) and np.all(extent < 10.0)  # a room-sized fragment, in metres
    # same values as an unrestricted unpickling of this trusted file
    trusted = torch.load(data_root / "3dmatch/fragments/7-scenes-redkitchen/cloud_bin_0.pth", weights_only=False)
    np.testing.assert_array_equal(c.points, trusted)


def test_real_3dmatch_npy_and_raw(data_root):
    frag = data_root / "3dmatch/fragments/7-scenes-redkitchen/cloud_bin_6.npy"
    c = _load_quiet(frag)
    np.testing.assert_array_equal(c.points, np.load(frag)[:, :3])
    raw = data_root / "3dmatch/raw/7-scenes-redkitchen"
    assert len(_load_quiet(raw / "cloud_bin_0.ply")) == 258_342  # header: element vertex 258342
    assert _pcd_data_kind(raw / "cloud_bin_7.pcd") == "binary"
    c7 = _load_quiet(raw / "cloud_bin_7.pcd")
    assert len(c7) == 246_311 and np.isfinite(c7.points).all()


def test_real_pcl_scan_binary_compressed_with_nans(data_root):
    p = data_root / "objects/pcl-scans/table_scene_mug_stereo_textured.pcd"
    assert _pcd_data_kind(p) == "binary_compressed"
    with pytest.warns(UserWarning, match=r"dropped \d+ of 307200 points with non-finite coordinates"):
        c = load_cloud(p)
    assert 100_000 < len(c) < 307_200
    assert np.isfinite(c.points).all()
    assert c.colors is not None and c.colors.shape == c.points.shape
    assert 0.0 <= c.colors.min() and c.colors.max() <= 1.0
    small = _load_quiet(data_root / "objects/pcl-scans/milk.pcd")  # binary_compressed, no NaNs
    assert len(small) == 13_704


def test_real_kitti_and_velodyne(data_root):
    p = data_root / "outdoor/kitti-format-scans/000000.bin"
    c = _load_quiet(p)
    assert len(c) == p.stat().st_size // 16
    r = c.extra["intensity"]
    assert r.shape == (len(c),) and 0.0 <= r.min() and r.max() <= 1.0
    assert 20.0 < np.abs(c.points[:, :2]).max() < 200.0  # HDL-64 range, metres
    v = _load_quiet(data_root / "outdoor/velodyne-pair/source.ply")
    assert len(v) == 69_792
    assert v.extra["intensity"].shape == (69_792,)


def test_real_off_and_glued_copy(data_root, tmp_path):
    src = data_root / "objects/modelnet40-meshes/modelnet_airplane_0675.off"
    c = _load_quiet(src, mesh_samples=2000, seed=3, use_file_normals=True)
    assert len(c) == 2000
    lines = src.read_text().splitlines()
    assert lines[0].strip() == "OFF"
    glued = tmp_path / "glued.off"
    glued.write_text("\n".join(["OFF" + lines[1].strip()] + lines[2:]) + "\n")
    assert glued.read_text().startswith("OFF1892 ")
    g = _load_quiet(glued, mesh_samples=2000, seed=3, use_file_normals=True)
    np.testing.assert_array_equal(g.points, c.points)
    np.testing.assert_array_equal(g.normals, c.normals)


@pytest.mark.parametrize(
    "rel",
    [
        "objects/scanned-and-cad-models/fandisk.obj",
        "objects/trimesh-models/featuretype.STL",
        "objects/trimesh-models/ballA.off",
    ],
)
def test_real_meshes_sampled_on_surface(data_root, rel):
    p = data_root / rel
    c = _load_quiet(p, mesh_samples=1000, use_file_normals=True)
    assert len(c) == 1000
    np.testing.assert_allclose(np.linalg.norm(c.normals, axis=1), 1.0, atol=1e-9)


# --------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------


def test_missing_directory_unknown(tmp_path):
    with pytest.raises(InputError, match=r"file not found: .*nothere\.ply"):
        load_cloud(tmp_path / "nothere.ply")
    with pytest.raises(InputError, match="is a directory"):
        load_cloud(str(tmp_path))
    (tmp_path / "a.las2").write_text("x")
    with pytest.raises(InputError, match=r"a\.las2: unknown extension '\.las2'; supported: \.ply, \.pcd"):
        load_cloud(tmp_path / "a.las2")
    with pytest.raises(InputError, match="cannot load a point cloud from a list"):
        load_cloud([[0.0, 0.0, 0.0]])
    with pytest.raises(InputError, match="mesh_samples"):
        load_cloud(PTS, mesh_samples=0)


@pytest.mark.parametrize("ext", SUPPORTED_EXTENSIONS)
def test_empty_file_of_each_kind(tmp_path, ext):
    p = tmp_path / f"empty{ext}"
    p.touch()
    with pytest.raises(InputError, match=r"empty.* is empty \(0 bytes\)"):
        load_cloud(p)


@pytest.mark.parametrize("ext", SUPPORTED_EXTENSIONS)
def test_garbage_file_of_each_kind(tmp_path, ext):
    p = tmp_path / f"junk{ext}"
    p.write_text("this is not a point cloud\nat all, really\n")  # 46 bytes: not a multiple of 16
    with pytest.raises(InputError, match=r"junk\.") as err:
        load_cloud(p)
    assert "\n" not in str(err.value)


def test_garbage_text_message(tmp_path):
    p = tmp_path / "g.xyz"
    p.write_text("1 2 3\n4 five 6\n")
    with pytest.raises(InputError, match=r"could not read .*g\.xyz: not numeric columns"):
        load_cloud(p)
    p.write_text("# only a comment\n\n")
    with pytest.raises(InputError, match="contains no points"):
        load_cloud(p)
    p.write_text("1 2\n3 4\n")
    with pytest.raises(InputError, match="expected at least 3 columns"):
        load_cloud(p)


def test_truncated_files(tmp_path):
    b = tmp_path / "t.bin"
    np.zeros((10, 4), np.float32).tofile(b)
    b.write_bytes(b.read_bytes()[:-5])
    with pytest.raises(InputError, match=r"t\.bin: size 155 bytes is not a multiple of 16"):
        load_cloud(b)
    # Open3D returns uninitialised memory for truncated PLY and ascii PCD: we must refuse them
    for name, kwargs in [("t.ply", {}), ("ta.pcd", dict(write_ascii=True)), ("tb.pcd", dict(write_ascii=False))]:
        p = tmp_path / name
        assert o3d.io.write_point_cloud(str(p), _o3d_cloud(PTS), **kwargs)
        data = p.read_bytes()
        p.write_bytes(data[: len(data) - 200])
        with pytest.raises(InputError, match=rf"could not read .*{name}: the file is truncated"):
            load_cloud(p)
    c = tmp_path / "tc.pcd"
    assert o3d.io.write_point_cloud(str(c), _o3d_cloud(PTS), write_ascii=False, compressed=True)
    c.write_bytes(c.read_bytes()[:-100])
    with pytest.raises(InputError, match=r"could not read .*tc\.pcd"):
        load_cloud(c)
    off = tmp_path / "t.off"
    _write_cube_off(off, 1.0, glued=False)
    off.write_text("\n".join(off.read_text().splitlines()[:-2]) + "\n")
    with pytest.raises(InputError, match=r"t\.off: the file is truncated"):
        load_cloud(off)


def test_header_with_zero_points(tmp_path):
    p = tmp_path / "z.ply"
    p.write_text("ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
                 "property float z\nend_header\n")
    with pytest.raises(InputError, match="contains no points"):
        load_cloud(p)


def test_all_nan():
    with pytest.raises(InputError, match=r"all 4 points have non-finite coordinates"):
        load_cloud(np.full((4, 3), np.nan))
    with pytest.raises(InputError, match="contains no points"):
        load_cloud(np.zeros((0, 3)))


@pytest.mark.parametrize(
    "arr,match",
    [
        (np.zeros(3), r"shape \(3,\)"),
        (np.zeros((5, 2)), r"shape \(5, 2\)"),
        (np.zeros((5, 4)), r"shape \(5, 4\)"),
        (np.zeros((5, 7)), r"shape \(5, 7\)"),
        (np.zeros((2, 5, 3)), r"shape \(2, 5, 3\)"),
        (np.zeros((5, 3), dtype=bool), "boolean"),
        (np.zeros((5, 3), dtype=complex), "dtype complex128"),
        (np.zeros((5, 3), dtype=object), "dtype object"),
        (np.full((5, 3), "a"), "dtype <U1"),
    ],
)
def test_bad_arrays(arr, match):
    with pytest.raises(InputError, match=match):
        load_cloud(arr)


def test_npy_bad_contents(tmp_path):
    p = tmp_path / "o.npy"
    np.save(p, np.array([{"a": 1}, None], dtype=object), allow_pickle=True)
    with pytest.raises(InputError, match=r"o\.npy: it holds pickled Python objects"):
        load_cloud(p)
    p.write_bytes(b"\x80\x04K\x01.")  # a pickle, not an array
    with pytest.raises(InputError, match=r"o\.npy: not a \.npy file"):
        load_cloud(p)
    np.savez(tmp_path / "z.npz", a=PTS)
    os.replace(tmp_path / "z.npz", tmp_path / "z.npy")
    with pytest.raises(InputError, match=r"z\.npy: .*found an \.npz archive"):
        load_cloud(tmp_path / "z.npy")
    np.save(p, np.zeros((5, 4)))
    with pytest.raises(InputError, match=r"o\.npy: expected an array of shape .*got shape \(5, 4\)"):
        load_cloud(p)


# objects a hostile .pth could hold; loading must never build or run them

_MARKER_ENV = "RIGA_TEST_IO_MARKER"


def _touch_marker(path):  # pragma: no cover - must never run
    Path(path).write_text("executed")
    return np.zeros((3, 3))


class _Exploit:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (_touch_marker, (self.marker,))


class _ExecExploit:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (exec, (f"open({self.marker!r}, 'w').write('executed')",))


class _TrackedDict(collections.OrderedDict):
    built = 0

    def __init__(self, *args, **kwargs):
        type(self).built += 1
        super().__init__(*args, **kwargs)


@pytest.mark.parametrize("zipfile", [False, True])
@pytest.mark.parametrize("kind", ["function", "exec", "dict_subclass"])
def test_pth_refuses_arbitrary_objects(tmp_path, zipfile, kind):
    marker = tmp_path / "executed.txt"
    payload = {
        "function": lambda: _Exploit(str(marker)),
        "exec": lambda: _ExecExploit(str(marker)),
        "dict_subclass": lambda: _TrackedDict(points=PTS),
    }[kind]()
    p = tmp_path / "evil.pth"
    torch.save(payload, p, _use_new_zipfile_serialization=zipfile)
    _TrackedDict.built = 0
    with pytest.raises(InputError, match=r"evil\.pth: it refers to .*which riga does not load") as err:
        load_cloud(p)
    assert "\n" not in str(err.value)
    assert not marker.exists()
    assert _TrackedDict.built == 0


def test_pth_plain_dict_is_refused(tmp_path):
    p = tmp_path / "d.pth"
    torch.save({"points": torch.zeros(5, 3)}, p)
    with pytest.raises(InputError, match=r"d\.pth: it holds an object of type dict, expected an \(N, 3\) array"):
        load_cloud(p)
