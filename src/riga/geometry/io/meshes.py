"""Meshes: ``.obj`` and ``.stl`` read with Open3D, ``.off`` with riga's own parser (it
accepts ModelNet's glued ``OFF1892 3780 0`` header), PLY faces through
:mod:`riga.geometry.io.ply`.

As a cloud (:func:`load_mesh`) a mesh gives ``mesh_samples`` points sampled uniformly
on its surface (seeded, in NumPy), with the face normals; a mesh without faces (or
with zero area) gives its vertices.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from riga.errors import InputError
from riga.geometry.cloud import PointCloud
from riga.geometry.io._base import decode_text, finish, first_line, open3d, quiet, warn
from riga.geometry.io.ply import read_ply
from riga.geometry.sampling import sample_triangles


def load_mesh(path: Path, ext: str, label: str, use_file_normals: bool, mesh_samples: int, seed: int,
              extra: dict) -> PointCloud:
    vertices, triangles, vnormals = _read_mesh(path, ext, label)
    return mesh_to_cloud(label, vertices, triangles, vnormals, use_file_normals, mesh_samples, seed, extra)


def read_mesh(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) float64 and triangles (F, 3) int64 of a mesh file (.obj .off .stl .ply).

    OFF files are parsed here (ModelNet's glued ``OFF1892 3780 0`` header included);
    the others through Open3D. Raises InputError for missing/unreadable files.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"mesh file not found: {p}")
    ext = p.suffix.lower()
    if ext not in (".obj", ".off", ".stl", ".ply"):
        raise InputError(f"{p}: unsupported mesh type {ext!r} (use .obj, .off, .stl or .ply)")
    v, f, _ = _read_mesh(p, ext, str(p))
    if not np.all(np.isfinite(v)):
        raise InputError(f"{p}: mesh has non-finite vertices")
    if len(f) and (f.min() < 0 or f.max() >= len(v)):
        raise InputError(f"{p}: triangle indices out of range")
    return v, f


def _read_mesh(path: Path, ext: str, label: str) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(vertices (V,3) float64, triangles (F,3) int64, vertex normals (V,3) or None)."""
    if ext == ".off":
        v, f = _read_off(path, label)
        return v, f, None
    if ext == ".ply":
        ply = read_ply(path, label, faces=True)
        if len(ply.points) == 0:
            raise InputError(f"could not read {label}: the PLY mesh has no vertices")
        return ply.points, ply.faces, ply.normals
    o3d = open3d()
    with quiet(o3d):
        mesh = o3d.io.read_triangle_mesh(str(path))
    vertices = np.asarray(mesh.vertices, dtype=np.float64).copy()
    if vertices.shape[0] == 0:
        raise InputError(f"could not read {label}: not a valid {ext[1:].upper()} mesh, or it has no vertices")
    triangles = np.asarray(mesh.triangles, dtype=np.int64).copy().reshape(-1, 3)
    vnormals = None
    if mesh.has_vertex_normals():
        vn = np.asarray(mesh.vertex_normals, dtype=np.float64).copy()
        if vn.shape == vertices.shape:
            vnormals = vn
    return vertices, triangles, vnormals


_OFF_HEADER = re.compile(r"^\s*((?:ST)?C?N?4?n?OFF)(.*)$")


def _read_off(path: Path, label: str) -> tuple[np.ndarray, np.ndarray]:
    """Parse an ASCII OFF file, including ModelNet's glued ``OFF1892 3780 0`` header."""
    text = decode_text(path.read_bytes(), label, "a text OFF file")
    lines = [ln.split("#", 1)[0].strip() for ln in text.splitlines()]
    lines = [ln for ln in lines if ln]
    if not lines:
        raise InputError(f"{label} contains no points")
    m = _OFF_HEADER.match(lines[0])
    i = 0
    if m:
        if "4" in m.group(1) or "BINARY" in m.group(2).upper():
            raise InputError(f"could not read {label}: only 3-D ASCII OFF files are supported (got {lines[0]!r})")
        rest = m.group(2).split()
        i = 1
        if not rest:
            if len(lines) < 2:
                raise InputError(f"could not read {label}: OFF header without vertex/face counts")
            rest = lines[1].split()
            i = 2
    else:
        rest = lines[0].split()  # header keyword is optional
        i = 1
    try:
        nv, nf = int(rest[0]), int(rest[1])
    except (IndexError, ValueError) as exc:
        raise InputError(f"could not read {label}: not an OFF file (bad header {lines[0]!r})") from exc
    if nv < 0 or nf < 0:
        raise InputError(f"could not read {label}: negative counts in OFF header")
    if nv == 0:
        raise InputError(f"{label} contains no points (OFF header declares 0 vertices)")
    if len(lines) < i + nv + nf:
        raise InputError(
            f"could not read {label}: the file is truncated (header declares {nv} vertices and {nf} faces, "
            f"found {len(lines) - i} data lines)"
        )
    if len(lines) > i + nv + nf:
        raise InputError(
            f"could not read {label}: {len(lines) - i - nv - nf} data lines follow the {nv} vertices and "
            f"{nf} faces its header declares (the header's counts are wrong)"
        )
    try:
        vertices = np.array([ln.split()[:3] for ln in lines[i : i + nv]], dtype=np.float64)
    except ValueError as exc:
        raise InputError(f"could not read {label}: bad vertex lines ({first_line(exc)})") from exc
    if vertices.ndim != 2 or vertices.shape[1] != 3:
        raise InputError(f"could not read {label}: every vertex line needs 3 coordinates")
    tris: list[tuple[int, int, int]] = []
    try:
        for ln in lines[i + nv : i + nv + nf]:
            tok = ln.split()
            k = int(tok[0])
            idx = [int(t) for t in tok[1 : 1 + k]]
            if len(idx) != k:
                raise ValueError(f"face line {ln!r} has fewer than {k} indices")
            for j in range(1, k - 1):  # fan triangulation of polygons
                tris.append((idx[0], idx[j], idx[j + 1]))
    except ValueError as exc:
        raise InputError(f"could not read {label}: bad face line ({first_line(exc)})") from exc
    triangles = np.array(tris, dtype=np.int64).reshape(-1, 3)
    return vertices, triangles


def mesh_to_cloud(
    label: str,
    vertices: np.ndarray,
    triangles: np.ndarray,
    vnormals: np.ndarray | None,
    use_file_normals: bool,
    mesh_samples: int,
    seed: int,
    extra: dict,
) -> PointCloud:
    if triangles.size and (triangles.min() < 0 or triangles.max() >= len(vertices)):
        raise InputError(f"could not read {label}: face indices outside the {len(vertices)} vertices")
    if triangles.size:
        finite_v = np.isfinite(vertices).all(axis=1)
        tri_ok = finite_v[triangles].all(axis=1)
        if not tri_ok.all():
            warn(
                f"{label}: dropped {int((~tri_ok).sum())} of {len(triangles)} faces with non-finite vertices"
            )
            triangles = triangles[tri_ok]
    if triangles.size:
        a, b, c = (vertices[triangles[:, k]] for k in range(3))
        cross = np.cross(b - a, c - a)
        double_area = np.linalg.norm(cross, axis=1)
        total = double_area.sum()
        if np.isfinite(total) and total > 0:
            points, normals, _ = sample_triangles(vertices, triangles, mesh_samples, np.random.default_rng(seed))
            extra["mesh"] = {"vertices": len(vertices), "triangles": len(triangles), "samples": mesh_samples}
            return finish(label, points, normals=normals if use_file_normals else None, extra=extra)
        warn(f"{label}: every face has zero area; using the {len(vertices)} vertices as points")
    return finish(label, vertices, normals=vnormals if use_file_normals else None, extra=extra)
