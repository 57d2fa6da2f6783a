"""Builders of hostile input files (each returns the path it wrote). Shared by the hostile-case
table (tests/test_hostile.py), the fuzz tests and benchmarks/fuzz_readers.py."""

from __future__ import annotations

from pathlib import Path

import numpy as np

RNG = np.random.default_rng(7)
CLOUD = RNG.uniform(-1.0, 1.0, (5000, 3))  # metres: a 2 m cube, dense enough for the indoor preset


def o3d_cloud(points: np.ndarray):
    import open3d as o3d

    return o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))


def write_pcd(path: Path, points: np.ndarray = CLOUD, kind: str = "binary") -> Path:
    import open3d as o3d

    kw = {"ascii": dict(write_ascii=True), "binary": dict(write_ascii=False, compressed=False),
          "binary_compressed": dict(write_ascii=False, compressed=True)}[kind]
    assert o3d.io.write_point_cloud(str(path), o3d_cloud(points), **kw)
    return path


def write_ply(path: Path, points: np.ndarray = CLOUD, ascii: bool = False, comments: int = 0) -> Path:
    n = len(points)
    head = ["ply", f"format {'ascii' if ascii else 'binary_little_endian'} 1.0"]
    head += [f"comment filler line {i:06d} " + "x" * 40 for i in range(comments)]
    head += [f"element vertex {n}", "property float x", "property float y", "property float z", "end_header"]
    header = ("\n".join(head) + "\n").encode()
    if ascii:
        body = "".join(f"{x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in points).encode()
    else:
        body = np.ascontiguousarray(points, dtype="<f4").tobytes()
    path.write_bytes(header + body)
    return path


def lie_about_points(path: Path, factor: float) -> Path:
    """Multiply a PCD header's POINTS and WIDTH by ``factor`` (data unchanged)."""
    raw = path.read_bytes()
    end = raw.index(b"DATA")
    end = raw.index(b"\n", end) + 1
    lines = raw[:end].decode().splitlines()
    out = []
    for ln in lines:
        key = ln.split(" ", 1)[0]
        if key in ("POINTS", "WIDTH"):
            ln = f"{key} {max(1, int(int(ln.split()[1]) * factor))}"
        out.append(ln)
    path.write_bytes(("\n".join(out) + "\n").encode() + raw[end:])
    return path


def pcd_bc_points_x3(d: Path) -> Path:
    return lie_about_points(write_pcd(d / "bc_x3.pcd", kind="binary_compressed"), 3)


def pcd_bc_points_tenth(d: Path) -> Path:
    return lie_about_points(write_pcd(d / "bc_tenth.pcd", kind="binary_compressed"), 0.1)


def pcd_ascii_text_row(d: Path) -> Path:
    p = write_pcd(d / "ascii_text.pcd", kind="ascii")
    lines = p.read_text().splitlines()
    lines[-50] = "hello world again"
    p.write_text("\n".join(lines) + "\n")
    return p


def ply_ascii_text_row(d: Path) -> Path:
    p = write_ply(d / "ascii_text.ply", ascii=True)
    lines = p.read_text().splitlines()
    lines[20] = "one text row"
    p.write_text("\n".join(lines) + "\n")
    return p


def ply_long_header_truncated(d: Path) -> Path:
    p = write_ply(d / "long_header.ply", comments=1500)  # > 64 KiB of header
    raw = p.read_bytes()
    p.write_bytes(raw[: len(raw) - 12 * 1000])
    return p


def ply_fewer_declared(d: Path) -> Path:
    p = write_ply(d / "fewer.ply")
    p.write_bytes(p.read_bytes().replace(b"element vertex 5000", b"element vertex 4000", 1))
    return p
