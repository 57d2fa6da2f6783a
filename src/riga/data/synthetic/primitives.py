"""Closed triangle solids (box, cylinder, cone, sphere, torus) placed by affine maps, and a
builder that unites them into one Open3D mesh with outward winding.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from riga.geometry.se3 import make_transform, transform_points


# ----------------------------------------------------------------------------- meshes


class _Builder:
    """Accumulates closed triangle solids (numpy arrays) and builds one mesh."""

    def __init__(self) -> None:
        self.V: list[np.ndarray] = []
        self.F: list[np.ndarray] = []
        self.n = 0

    def add(self, V: np.ndarray, F: np.ndarray, T: np.ndarray | None = None) -> None:
        V = np.asarray(V, dtype=np.float64)
        F = np.asarray(F, dtype=np.int64)
        if T is not None:
            T = np.asarray(T, dtype=np.float64)
            V = transform_points(T, V)
            if np.linalg.det(T[:3, :3]) < 0:
                F = F[:, ::-1]
        self.V.append(V)
        self.F.append(F + self.n)
        self.n += len(V)

    def extend(self, other: "_Builder", T: np.ndarray | None = None) -> None:
        for V, F in other.parts():
            self.add(V, F, T)

    def parts(self):
        off = 0
        for V, F in zip(self.V, self.F):
            yield V, F - off
            off += len(V)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        if not self.V:
            return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
        return np.concatenate(self.V), np.concatenate(self.F)

    def mesh(self):
        import open3d as o3d

        V, F = self.arrays()
        m = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(V), o3d.utility.Vector3iVector(F.astype(np.int32)))
        m.compute_triangle_normals()
        return m


@functools.lru_cache(maxsize=32)
def _prim(kind: str, res: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """Unit primitives with outward winding: box [-.5,.5]^3, cylinder / cone radius 1
    height 1 centred on z in [-.5, .5], sphere radius 1, torus (R=1, r=0.3).
    Memoised (pure in its arguments); the arrays are read-only."""
    import open3d as o3d

    G = o3d.geometry.TriangleMesh
    if kind == "box":
        m = G.create_box(1.0, 1.0, 1.0)
        shift = np.array([0.5, 0.5, 0.5])
    elif kind == "cylinder":
        m = G.create_cylinder(1.0, 1.0, res, 1)
        shift = np.zeros(3)
    elif kind == "cone":
        m = G.create_cone(1.0, 1.0, res, 1)
        shift = np.array([0.0, 0.0, 0.5])
    elif kind == "sphere":
        m = G.create_sphere(1.0, max(res // 2, 4))
        shift = np.zeros(3)
    elif kind == "torus":
        m = G.create_torus(1.0, 0.3, res, max(res // 2, 6))
        shift = np.zeros(3)
    else:  # pragma: no cover - internal
        raise ValueError(kind)
    V, F = np.asarray(m.vertices) - shift, np.asarray(m.triangles, dtype=np.int64)
    V.setflags(write=False)
    F.setflags(write=False)
    return V, F


def _rz(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _T(center=(0.0, 0.0, 0.0), size=(1.0, 1.0, 1.0), R=None) -> np.ndarray:
    """Affine: scale by ``size`` then rotate by ``R`` then move to ``center``."""
    A = np.diag(np.asarray(size, dtype=np.float64))
    if R is not None:
        A = np.asarray(R) @ A
    T = np.eye(4)
    T[:3, :3] = A
    T[:3, 3] = center
    return T


def _box(b: _Builder, lo, hi, T: np.ndarray | None = None) -> None:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    V, F = _prim("box")
    M = _T((lo + hi) / 2, np.maximum(hi - lo, 1e-4))
    b.add(V, F, M if T is None else T @ M)


def _cyl(b: _Builder, center, radius, height, T=None, res=20, kind="cylinder") -> None:
    V, F = _prim(kind, res)
    M = _T(center, (radius, radius, height))
    b.add(V, F, M if T is None else T @ M)


def _sphere(b: _Builder, center, radius, T=None, res=16) -> None:
    V, F = _prim("sphere", res)
    M = _T(center, (radius, radius, radius))
    b.add(V, F, M if T is None else T @ M)


def _place(x: float, y: float, yaw: float, z: float = 0.0) -> np.ndarray:
    return make_transform(_rz(yaw), (x, y, z))
