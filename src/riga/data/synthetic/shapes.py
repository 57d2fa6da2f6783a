"""Procedural object shapes of many families, for training shape-general object descriptors.

Families (:data:`SHAPE_KINDS`), each a closed triangle mesh in the unit sphere:

* ``superquadric``: a superellipsoid with random exponents and semi-axes, tapered and bent;
* ``lathe``: a random smooth profile revolved about an axis, with an elliptic cross-section
  and one off-axis part (a spout, a handle, a knob), so no turn about the axis fits it;
* ``extrusion``: a random star-shaped polygon extruded, twisted and tapered along its height;
* ``bumps``: a sphere or superquadric pushed in and out by random smooth Gaussian bumps;
* ``csg``: a union of 2–4 shapes of the families above and of primitives (boxes, cylinders,
  cones, spheres, tori); faces buried inside the union are culled when sampled
  (:func:`~riga.data.synthetic.raycast.sample_surface`);
* ``near-symmetric``: a shape united with its own copy turned 180° about an axis (or mirrored
  across a plane), then broken by one small part or bump — the airplanes, bones and teapots
  whose flip riga has to tell from the truth;
* ``primitives``: :func:`~riga.data.synthetic.objects.make_object` (the original generator).

:func:`make_shape` draws a family by the shares it is given and returns the mesh and its
family. Everything is deterministic in the generator.
"""

from __future__ import annotations

import math

import numpy as np

from riga.data.synthetic.objects import make_object, normalize_mesh
from riga.data.synthetic.primitives import _Builder, _T, _prim
from riga.errors import InputError
from riga.geometry.se3 import axis_angle_to_matrix, random_rotation

SHAPE_KINDS = ("superquadric", "lathe", "extrusion", "bumps", "csg", "near-symmetric", "primitives")
DEFAULT_SHARES = {"superquadric": 1.0, "lathe": 1.0, "extrusion": 1.0, "bumps": 1.0, "csg": 1.5,
                  "near-symmetric": 2.5, "primitives": 1.0}


# ----------------------------------------------------------------------------- grid meshes


def grid_mesh(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(V, F) of a closed surface given as rows of rings: X (rows, cols, 3), each row a closed
    ring (column 0 follows the last); the first and last rows are caps (all their points are
    collapsed to the row's centroid). Winding is made outward (positive signed volume)."""
    X = np.asarray(X, dtype=np.float64)
    r, c, _ = X.shape
    if r < 3 or c < 3:
        raise InputError(f"a grid mesh needs at least 3 rows and 3 columns, got {X.shape[:2]}")
    bottom, top = X[0].mean(0), X[-1].mean(0)
    ring = X[1:-1].reshape(-1, 3)
    V = np.concatenate([bottom[None], ring, top[None]])
    n_rings = r - 2

    def idx(i, j):  # ring i (0-based among the inner rows), column j
        return 1 + i * c + (j % c)

    F = []
    for j in range(c):
        F.append((0, idx(0, j + 1), idx(0, j)))
        F.append((len(V) - 1, idx(n_rings - 1, j), idx(n_rings - 1, j + 1)))
    for i in range(n_rings - 1):
        for j in range(c):
            a, b, d, e = idx(i, j), idx(i, j + 1), idx(i + 1, j), idx(i + 1, j + 1)
            F.append((a, b, e))
            F.append((a, e, d))
    F = np.asarray(F, dtype=np.int64)
    tri = V[F]
    vol = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6.0
    if vol < 0:
        F = F[:, ::-1]
    return V, F


def _spow(x: np.ndarray, e: float) -> np.ndarray:
    return np.sign(x) * np.abs(x) ** e


def _sphere_grid(rows: int = 24, cols: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """(latitude (rows,), longitude (cols,)) of a pole-to-pole grid."""
    return np.linspace(-math.pi / 2, math.pi / 2, rows), np.linspace(-math.pi, math.pi, cols, endpoint=False)


def _bend_taper(X: np.ndarray, rng: np.random.Generator, strength: float = 1.0) -> np.ndarray:
    """Taper along z (x, y scaled linearly in z) and bend in the xz plane (a parabola)."""
    z = X[..., 2]
    k = rng.uniform(-0.5, 0.5) * strength
    out = X.copy()
    out[..., 0] *= 1 + k * z
    out[..., 1] *= 1 + k * z
    out[..., 0] += rng.uniform(-0.4, 0.4) * strength * z ** 2
    return out


# ----------------------------------------------------------------------------- families


def superquadric(rng: np.random.Generator, rows: int = 24, cols: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """A tapered, bent superellipsoid with exponents in [0.25, 2.5] and semi-axes in [0.25, 1]."""
    lat, lon = _sphere_grid(rows, cols)
    e1, e2 = rng.uniform(0.25, 2.5, size=2)
    a = rng.uniform(0.25, 1.0, size=3)
    cl, sl = np.cos(lat)[:, None], np.sin(lat)[:, None]
    X = np.stack([a[0] * _spow(cl, e1) * _spow(np.cos(lon)[None], e2),
                  a[1] * _spow(cl, e1) * _spow(np.sin(lon)[None], e2),
                  a[2] * _spow(sl, e1) * np.ones_like(lon)[None]], axis=-1)
    return grid_mesh(_bend_taper(X, rng))


def _smooth_profile(rng: np.random.Generator, n: int, lo: float = 0.15, hi: float = 1.0) -> np.ndarray:
    """(n,) a positive smooth random function on [0, 1] (a few low-frequency cosines)."""
    s = np.linspace(0, 1, n)
    f = np.full(n, rng.uniform(0.3, 0.7))
    for k in range(1, 5):
        f += rng.normal(0, 0.25 / k) * np.cos(math.pi * k * s + rng.uniform(0, 2 * math.pi))
    return np.clip(f, lo, hi)


def lathe(rng: np.random.Generator, rows: int = 28, cols: int = 36) -> tuple[np.ndarray, np.ndarray]:
    """A revolved profile (vase, bottle, spool) with an elliptic section and one off-axis part."""
    r = _smooth_profile(rng, rows - 2)
    h = rng.uniform(0.8, 2.0)
    z = np.linspace(-h / 2, h / 2, rows - 2)
    ex = rng.uniform(0.7, 1.0)
    u = np.linspace(-math.pi, math.pi, cols, endpoint=False)
    ring = np.stack([r[:, None] * np.cos(u)[None], ex * r[:, None] * np.sin(u)[None],
                     np.repeat(z[:, None], cols, 1)], axis=-1)
    X = np.concatenate([ring[:1] * [0, 0, 1], ring, ring[-1:] * [0, 0, 1]])
    V, F = grid_mesh(X)
    b = _Builder()
    b.add(V, F)
    zi = int(rng.integers(len(z) // 4, 3 * len(z) // 4))
    ang = rng.uniform(-math.pi, math.pi)
    anchor = np.array([r[zi] * math.cos(ang), ex * r[zi] * math.sin(ang), z[zi]])
    kind = str(rng.choice(["spout", "handle", "knob"]))
    if kind == "handle":
        Vt, Ft = _prim("torus", 20)
        s = rng.uniform(0.2, 0.4)
        R = axis_angle_to_matrix(np.array([-math.sin(ang), math.cos(ang), 0.0]), math.pi / 2) @ \
            axis_angle_to_matrix(np.array([0.0, 0.0, 1.0]), ang)
        b.add(Vt, Ft, _T(anchor * 1.05, (s, s * 0.8, s), R))
    else:
        Vc, Fc = _prim("cone" if kind == "spout" else "sphere", 16)
        s = rng.uniform(0.08, 0.2)
        d = anchor / max(np.linalg.norm(anchor[:2]), 1e-9) * [1, 1, 0]
        R = _rotation_to(np.array([0.0, 0.0, 1.0]), d + [0, 0, rng.uniform(-0.3, 0.6)])
        b.add(Vc, Fc, _T(anchor + 0.5 * s * d, (s, s, rng.uniform(0.3, 0.7) if kind == "spout" else s), R))
    return b.arrays()


def _rotation_to(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The rotation turning direction a onto direction b (any, for opposite ones)."""
    a = a / np.linalg.norm(a)
    b = b / np.linalg.norm(b)
    axis = np.cross(a, b)
    s = np.linalg.norm(axis)
    if s < 1e-9:
        return np.eye(3) if a @ b > 0 else axis_angle_to_matrix(np.array([1.0, 0.0, 0.0]), math.pi)
    return axis_angle_to_matrix(axis / s, math.atan2(s, float(a @ b)))


def extrusion(rng: np.random.Generator, cols: int = 48, levels: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """A random star-shaped polygon (radius a smooth function of the angle, with corners) extruded
    along z, twisted up to ±60° and tapered."""
    u = np.linspace(-math.pi, math.pi, cols, endpoint=False)
    k = int(rng.integers(3, 8))
    rad = 0.6 + 0.35 * np.cos(k * u + rng.uniform(0, 2 * math.pi)) * rng.uniform(0.0, 1.0)
    rad += 0.2 * np.cos(u * int(rng.integers(1, 3)) + rng.uniform(0, 2 * math.pi)) * rng.uniform(0, 1)
    rad = np.clip(rad, 0.2, 1.2)
    h = rng.uniform(0.2, 1.6)
    twist = math.radians(rng.uniform(-60, 60))
    taper = rng.uniform(0.5, 1.3)
    rows = []
    for z in np.linspace(0, 1, levels):
        s = 1 + (taper - 1) * z
        a = u + twist * z
        rows.append(np.stack([s * rad * np.cos(a), s * rad * np.sin(a), np.full(cols, (z - 0.5) * h)], -1))
    X = np.stack(rows)
    X = np.concatenate([X[:1] * [0.2, 0.2, 1], X, X[-1:] * [0.2, 0.2, 1]])
    return grid_mesh(X)


def bumps(rng: np.random.Generator, rows: int = 30, cols: int = 48) -> tuple[np.ndarray, np.ndarray]:
    """A sphere (or a mild superquadric) pushed radially by 3–9 random smooth Gaussian bumps and dents."""
    lat, lon = _sphere_grid(rows, cols)
    e1, e2 = (1.0, 1.0) if rng.random() < 0.5 else tuple(rng.uniform(0.6, 1.4, size=2))
    a = rng.uniform(0.5, 1.0, size=3)
    cl, sl = np.cos(lat)[:, None], np.sin(lat)[:, None]
    D = np.stack([_spow(cl, e1) * _spow(np.cos(lon)[None], e2), _spow(cl, e1) * _spow(np.sin(lon)[None], e2),
                  _spow(sl, e1) * np.ones_like(lon)[None]], axis=-1)
    U = D / np.maximum(np.linalg.norm(D, axis=-1, keepdims=True), 1e-9)
    r = np.ones(U.shape[:2])
    for _ in range(int(rng.integers(3, 10))):
        c = rng.standard_normal(3)
        c /= np.linalg.norm(c)
        w = rng.uniform(0.2, 0.6)
        r += rng.uniform(-0.35, 0.6) * np.exp(-(1 - U @ c) / (w * w))
    X = D * np.clip(r, 0.3, None)[..., None] * a
    return grid_mesh(X)


_FAMILIES = {"superquadric": superquadric, "lathe": lathe, "extrusion": extrusion, "bumps": bumps}


def _place(V: np.ndarray, rng: np.random.Generator, scale: float, offset: float) -> np.ndarray:
    c = (V.min(0) + V.max(0)) / 2
    r = np.linalg.norm(V - c, axis=1).max()
    return (V - c) / r * scale @ random_rotation(rng).T + rng.normal(0, offset, size=3)


def csg(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A union of 2–4 parts, each a shape of another family or a primitive, overlapping."""
    b = _Builder()
    for i in range(int(rng.integers(2, 5))):
        if rng.random() < 0.6:
            V, F = _FAMILIES[str(rng.choice(list(_FAMILIES)))](rng)
        else:
            V, F = _prim(str(rng.choice(["box", "cylinder", "cone", "sphere", "torus"])), 20)
            V = V * rng.uniform(0.3, 1.0, size=3)
        b.add(_place(V, rng, rng.uniform(0.35, 0.8), 0.0 if i == 0 else 0.3), F)
    return b.arrays()


def near_symmetric(rng: np.random.Generator, with_symmetry: bool = False):
    """A shape united with its copy turned 180° about an axis through the origin (or mirrored
    across a plane through it), then made asymmetric by one small part (3–15 % of the size).
    (V, F), and with ``with_symmetry`` the (4, 4) turn or mirror the shape nearly keeps."""
    b = _Builder()
    if rng.random() < 0.5:
        base = _Builder()
        for i in range(int(rng.integers(1, 4))):
            V, F = _FAMILIES[str(rng.choice(list(_FAMILIES)))](rng) if rng.random() < 0.5 else _prim(
                str(rng.choice(["box", "cylinder", "sphere", "cone"])), 20)
            base.add(_place(V, rng, rng.uniform(0.3, 0.8), 0.35), F)
        V, F = base.arrays()
    else:
        V, F = _FAMILIES[str(rng.choice(list(_FAMILIES)))](rng)
        V = _place(V, rng, 0.8, 0.2)
    b.add(V, F)
    axis = rng.standard_normal(3)
    axis /= np.linalg.norm(axis)
    if rng.random() < 0.6:  # 2-fold turn: the flip a registration must not take
        M = np.eye(4)
        M[:3, :3] = axis_angle_to_matrix(axis, math.pi)
    else:  # mirror: a reflection of a chiral part, symmetric under no turn but alike in parts
        M = np.eye(4)
        M[:3, :3] = np.eye(3) - 2 * np.outer(axis, axis)
    b.add(V, F, M)
    Vs, Fs = _prim(str(rng.choice(["box", "sphere", "cone", "cylinder"])), 16)
    allV = b.arrays()[0]
    anchor = allV[int(rng.integers(len(allV)))]
    s = rng.uniform(0.03, 0.15) * np.linalg.norm(allV - allV.mean(0), axis=1).max()
    b.add(Vs, Fs, _T(anchor, s * rng.uniform(0.5, 1.5, size=3), random_rotation(rng)))
    V, F = b.arrays()
    return (V, F, M) if with_symmetry else (V, F)


# ----------------------------------------------------------------------------- draw


def shape_shares(shares: dict | None) -> tuple[list[str], np.ndarray]:
    """(kinds, probabilities) of a ``{kind: share}`` mapping (default :data:`DEFAULT_SHARES`)."""
    s = dict(DEFAULT_SHARES if shares is None else shares)
    bad = sorted(set(s) - set(SHAPE_KINDS))
    if bad:
        raise InputError(f"unknown shape kinds {', '.join(bad)}; choose from {', '.join(SHAPE_KINDS)}")
    kinds = [k for k in SHAPE_KINDS if float(s.get(k, 0)) > 0]
    if not kinds or any(float(v) < 0 for v in s.values()):
        raise InputError("shape shares must be non-negative with at least one positive")
    p = np.array([float(s[k]) for k in kinds])
    return kinds, p / p.sum()


def make_shape(rng: np.random.Generator | int | None = None, kind: str | None = None, shares: dict | None = None):
    """(Open3D TriangleMesh in the unit sphere, its family) of one random shape; ``kind`` picks
    the family, else it is drawn by ``shares``."""
    import open3d as o3d

    rng = np.random.default_rng(rng)
    if kind is None:
        kinds, p = shape_shares(shares)
        kind = kinds[int(rng.choice(len(kinds), p=p))]
    if kind == "primitives":
        return make_object(rng), kind
    if kind not in SHAPE_KINDS:
        raise InputError(f"unknown shape kind {kind!r}; choose from {', '.join(SHAPE_KINDS)}")
    gen = {"csg": csg, "near-symmetric": near_symmetric, **_FAMILIES}[kind]
    V, F = gen(rng)
    mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(V), o3d.utility.Vector3iVector(F.astype(np.int32)))
    return normalize_mesh(mesh), kind
