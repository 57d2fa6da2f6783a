"""Closed objects from random primitives in the unit sphere, and user meshes normalised the same way.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from riga.data.synthetic.primitives import _Builder, _T, _prim
from riga.errors import InputError
from riga.geometry.se3 import random_rotation


def make_object(rng: np.random.Generator | int | None = None, n_parts: tuple[int, int] = (1, 4), shear: float = 0.25):
    """A random closed object from primitives, normalised into the unit sphere.

    Parts (boxes, cylinders, cones, frusta, spheres/ellipsoids, tori) with random
    anisotropic sizes, rotations and offsets are united (overlapping solids; the
    inner faces are invisible to scans and culled by :func:`sample_surface`), and
    the whole is randomly sheared and scaled. The result is centred on its bounding
    box and scaled so that its farthest vertex lies on the unit sphere.
    """
    rng = np.random.default_rng(rng)
    b = _Builder()
    k = int(rng.integers(n_parts[0], n_parts[1] + 1))
    anchor = np.zeros(3)
    for i in range(k):
        kind = str(rng.choice(["box", "box", "cylinder", "cone", "frustum", "sphere", "torus"]))
        size = rng.uniform(0.2, 1.0, size=3)
        if rng.random() < 0.4:
            size[1] = size[0]
        R = random_rotation(rng) if rng.random() < 0.7 else np.eye(3)
        center = anchor + (rng.normal(0, 0.35, size=3) if i else 0.0)
        if kind == "frustum":
            # a cylinder whose top ring is shrunk: build explicitly
            V, F = _prim("cylinder", 24)
            V = V.copy()
            top = V[:, 2] > 0
            V[top, :2] *= rng.uniform(0.2, 0.8)
            b.add(V, F, _T(center, size, R))
        elif kind == "torus":
            V, F = _prim("torus", 24)
            s = rng.uniform(0.3, 0.7)
            b.add(V, F, _T(center, (s, s * rng.uniform(0.6, 1.0), s * rng.uniform(0.6, 2.0)), R))
        else:
            V, F = _prim(kind, 24)
            b.add(V, F, _T(center, size * (0.5 if kind == "sphere" else 1.0), R))
        if rng.random() < 0.5:
            anchor = center
    A = np.eye(3) + rng.uniform(-shear, shear, size=(3, 3)) * (1 - np.eye(3))
    A = A @ np.diag(rng.uniform(0.6, 1.4, size=3))
    T = np.eye(4)
    T[:3, :3] = A
    out = _Builder()
    out.extend(b, T)
    return normalize_mesh(out.mesh())


def normalize_mesh(mesh):
    """Centre a mesh on its bounding box and scale it so its farthest vertex has norm 1."""
    import open3d as o3d

    V = np.asarray(mesh.vertices, dtype=np.float64)
    if len(V) == 0:
        raise InputError("mesh has no vertices")
    c = (V.min(0) + V.max(0)) / 2
    r = np.linalg.norm(V - c, axis=1).max()
    if not np.isfinite(r) or r <= 0:
        raise InputError("mesh is degenerate (all vertices coincide)")
    out = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector((V - c) / r), mesh.triangles)
    out.compute_triangle_normals()
    return out


def load_mesh_file(path: str | Path, normalize: bool = False):
    """Read a user mesh (.obj, .off, .stl, .ply) as an ``open3d.geometry.TriangleMesh``.

    Raises :class:`~riga.errors.InputError` when the file is missing, of an unknown
    type, unreadable, or holds no triangles / non-finite vertices. With
    ``normalize`` the mesh is centred and scaled into the unit sphere.
    """
    import open3d as o3d

    from riga.geometry.io import read_mesh

    p = Path(path)
    V, F = read_mesh(p)
    if len(F) == 0:
        raise InputError(f"{p}: no triangles could be read")
    mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(V), o3d.utility.Vector3iVector(F.astype(np.int32)))
    mesh.compute_triangle_normals()
    return normalize_mesh(mesh) if normalize else mesh
