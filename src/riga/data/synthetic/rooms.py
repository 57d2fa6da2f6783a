"""Procedural indoor rooms: shell, furniture against the walls and in the room, clutter.

World frame: z up, floor at z = 0, the room occupies x, y >= 0. Every mesh is a set of
closed solids with outward winding (the free-space test for cameras relies on it).
"""

from __future__ import annotations

import math

import numpy as np

from riga.data.synthetic.primitives import _Builder, _box, _cyl, _place, _sphere
from riga.geometry.se3 import transform_points


# Furniture builders: local frame, footprint [-w/2, w/2] x [-d/2, d/2] on the floor,
# back side at -y. They return (builder, support surfaces [(x0, x1, y0, y1, z)]).


def _table(rng, w=None, d=None, h=None):
    b = _Builder()
    w = w or rng.uniform(0.7, 1.8)
    d = d or rng.uniform(0.6, 1.0)
    h = h or rng.uniform(0.70, 0.78)
    th = rng.uniform(0.025, 0.05)
    _box(b, (-w / 2, -d / 2, h - th), (w / 2, d / 2, h))
    leg = rng.uniform(0.04, 0.07)
    inset = rng.uniform(0.02, 0.1)
    round_legs = rng.random() < 0.4
    for sx in (-1, 1):
        for sy in (-1, 1):
            cx, cy = sx * (w / 2 - inset - leg / 2), sy * (d / 2 - inset - leg / 2)
            if round_legs:
                _cyl(b, (cx, cy, (h - th) / 2), leg / 2, h - th)
            else:
                _box(b, (cx - leg / 2, cy - leg / 2, 0), (cx + leg / 2, cy + leg / 2, h - th))
    if rng.random() < 0.5:  # apron
        a = 0.08
        _box(b, (-w / 2 + inset, -d / 2 + inset, h - th - a), (w / 2 - inset, -d / 2 + inset + 0.02, h - th))
        _box(b, (-w / 2 + inset, d / 2 - inset - 0.02, h - th - a), (w / 2 - inset, d / 2 - inset, h - th))
    return b, [(-w / 2, w / 2, -d / 2, d / 2, h)]


def _chair(rng):
    b = _Builder()
    s = rng.uniform(0.4, 0.5)
    h = rng.uniform(0.42, 0.48)
    _box(b, (-s / 2, -s / 2, h - 0.04), (s / 2, s / 2, h))
    leg = 0.035
    for sx in (-1, 1):
        for sy in (-1, 1):
            cx, cy = sx * (s / 2 - leg), sy * (s / 2 - leg)
            _box(b, (cx - leg / 2, cy - leg / 2, 0), (cx + leg / 2, cy + leg / 2, h - 0.04))
    bh = rng.uniform(0.35, 0.5)
    _box(b, (-s / 2, -s / 2, h), (s / 2, -s / 2 + 0.04, h + bh))
    return b, []


def _shelf(rng):
    b = _Builder()
    w = rng.uniform(0.6, 1.6)
    d = rng.uniform(0.28, 0.42)
    h = rng.uniform(1.0, 2.1)
    t = 0.025
    _box(b, (-w / 2, -d / 2, 0), (-w / 2 + t, d / 2, h))
    _box(b, (w / 2 - t, -d / 2, 0), (w / 2, d / 2, h))
    _box(b, (-w / 2, -d / 2, 0), (w / 2, -d / 2 + 0.01, h))  # back
    n = int(rng.integers(2, 6))
    surfaces = []
    for i in range(n + 1):
        z = 0.05 + i * (h - 0.05 - t) / n
        _box(b, (-w / 2 + t, -d / 2, z), (w / 2 - t, d / 2, z + t))
        if i < n:
            surfaces.append((-w / 2 + t, w / 2 - t, -d / 2 + 0.01, d / 2, z + t))
        else:
            surfaces.append((-w / 2, w / 2, -d / 2, d / 2, z + t))
    _box(b, (-w / 2, -d / 2, 0), (w / 2, d / 2, 0.05))
    return b, surfaces


def _cabinet(rng):
    b = _Builder()
    w = rng.uniform(0.5, 1.6)
    d = rng.uniform(0.4, 0.6)
    h = rng.uniform(0.6, 1.1)
    _box(b, (-w / 2, -d / 2, 0.08), (w / 2, d / 2, h))
    _box(b, (-w / 2 + 0.03, -d / 2 + 0.03, 0), (w / 2 - 0.03, d / 2 - 0.05, 0.08))  # plinth
    ndoor = max(1, int(round(w / rng.uniform(0.35, 0.6))))
    dw = w / ndoor
    drawers = rng.random() < 0.4
    for i in range(ndoor):
        x0 = -w / 2 + i * dw + 0.005
        x1 = x0 + dw - 0.01
        rows = int(rng.integers(2, 5)) if drawers else 1
        for r in range(rows):
            z0 = 0.1 + r * (h - 0.12) / rows
            z1 = z0 + (h - 0.12) / rows - 0.01
            _box(b, (x0, d / 2, z0), (x1, d / 2 + 0.015, z1))
            hx = (x0 + x1) / 2 if drawers else (x1 - 0.05 if i % 2 == 0 else x0 + 0.05)
            hz = (z0 + z1) / 2 if drawers else z1 - 0.12
            _box(b, (hx - 0.04, d / 2 + 0.015, hz - 0.01), (hx + 0.04, d / 2 + 0.04, hz + 0.01))
    top = rng.random() < 0.5
    if top:
        _box(b, (-w / 2 - 0.01, -d / 2, h), (w / 2 + 0.01, d / 2 + 0.03, h + 0.03))
    return b, [(-w / 2, w / 2, -d / 2, d / 2, h + (0.03 if top else 0.0))]


def _sofa(rng):
    b = _Builder()
    w = rng.uniform(1.4, 2.4)
    d = rng.uniform(0.8, 1.0)
    sh = rng.uniform(0.38, 0.45)
    arm = rng.uniform(0.12, 0.22)
    ah = sh + rng.uniform(0.1, 0.25)
    bh = rng.uniform(0.75, 0.95)
    _box(b, (-w / 2, -d / 2, 0.08), (w / 2, d / 2, sh - 0.1))
    _box(b, (-w / 2, -d / 2, 0.08), (w / 2, -d / 2 + 0.2, bh))
    _box(b, (-w / 2, -d / 2, 0.08), (-w / 2 + arm, d / 2, ah))
    _box(b, (w / 2 - arm, -d / 2, 0.08), (w / 2, d / 2, ah))
    nc = int(rng.integers(2, 4))
    cw = (w - 2 * arm) / nc
    for i in range(nc):
        x0 = -w / 2 + arm + i * cw + 0.01
        _box(b, (x0, -d / 2 + 0.2, sh - 0.1), (x0 + cw - 0.02, d / 2, sh))
        _box(b, (x0, -d / 2 + 0.2, sh), (x0 + cw - 0.02, -d / 2 + 0.32, bh - 0.05))
    for sx in (-1, 1):
        for sy in (-1, 1):
            _cyl(b, (sx * (w / 2 - 0.06), sy * (d / 2 - 0.06), 0.04), 0.025, 0.08)
    return b, []


def _bed(rng):
    b = _Builder()
    w = rng.uniform(0.9, 1.8)
    L = rng.uniform(1.9, 2.1)
    _box(b, (-w / 2, -L / 2, 0), (w / 2, L / 2, 0.3))
    _box(b, (-w / 2 + 0.02, -L / 2 + 0.02, 0.3), (w / 2 - 0.02, L / 2 - 0.02, 0.5))
    _box(b, (-w / 2, -L / 2, 0), (w / 2, -L / 2 + 0.06, rng.uniform(0.8, 1.1)))
    _box(b, (-w / 2 + 0.1, -L / 2 + 0.1, 0.5), (-0.03, -L / 2 + 0.5, 0.62))  # pillows
    _box(b, (0.03, -L / 2 + 0.1, 0.5), (w / 2 - 0.1, -L / 2 + 0.5, 0.62))
    return b, []


def _lamp(rng):
    b = _Builder()
    h = rng.uniform(1.2, 1.8)
    _cyl(b, (0, 0, 0.015), 0.15, 0.03)
    _cyl(b, (0, 0, h / 2), 0.015, h, res=10)
    r = rng.uniform(0.15, 0.25)
    _cyl(b, (0, 0, h + 0.1), r, 0.25, kind="cone")
    return b, []


def _bin(rng):
    b = _Builder()
    r = rng.uniform(0.12, 0.3)
    h = rng.uniform(0.3, 1.0)
    _cyl(b, (0, 0, h / 2), r, h, res=24)
    return b, [(-r * 0.6, r * 0.6, -r * 0.6, r * 0.6, h)]


def _plant(rng):
    b = _Builder()
    r = rng.uniform(0.12, 0.25)
    h = rng.uniform(0.2, 0.45)
    _cyl(b, (0, 0, h / 2), r, h, res=20)
    _sphere(b, (0, 0, h + r * 1.2), r * rng.uniform(1.2, 2.0))
    return b, []


def _crates(rng):
    b = _Builder()
    z = 0.0
    surfaces = []
    for _ in range(int(rng.integers(1, 4))):
        w, d, h = rng.uniform(0.25, 0.7, size=3)
        yaw = rng.uniform(-0.3, 0.3)
        M = _place(rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), yaw, z)
        _box(b, (-w / 2, -d / 2, 0), (w / 2, d / 2, h), M)
        z += h
        surfaces = [(-w / 4, w / 4, -d / 4, d / 4, z)]
    return b, surfaces


def _ball(rng):
    b = _Builder()
    r = rng.uniform(0.1, 0.35)
    _sphere(b, (0, 0, r), r, res=24)
    return b, []


def _column(rng, height):
    b = _Builder()
    r = rng.uniform(0.12, 0.3)
    _cyl(b, (0, 0, height / 2), r, height, res=32)
    return b, []


_WALL_FURNITURE = {"shelf": _shelf, "cabinet": _cabinet, "sofa": _sofa, "bed": _bed, "table": _table}
_FREE_FURNITURE = {"table": _table, "chair": _chair, "lamp": _lamp, "bin": _bin, "plant": _plant,
                   "crates": _crates, "ball": _ball}


def _clutter(rng, b: _Builder, surf, T: np.ndarray, density: float) -> None:
    x0, x1, y0, y1, z = surf
    area = max(x1 - x0, 0) * max(y1 - y0, 0)
    n = rng.poisson(density * area + 0.3)
    for _ in range(int(min(n, 12))):
        kind = rng.choice(["box", "box", "book", "cyl", "sphere", "cone", "monitor"], p=[0.25, 0.1, 0.2, 0.2, 0.1, 0.05, 0.1])
        x, y = rng.uniform(x0, x1), rng.uniform(y0, y1)
        M = T @ _place(x, y, rng.uniform(-math.pi, math.pi), z)
        if kind == "box":
            s = rng.uniform(0.05, 0.3, size=3) * np.array([1, 1, 0.8])
            _box(b, (-s[0] / 2, -s[1] / 2, 0), (s[0] / 2, s[1] / 2, s[2]), M)
        elif kind == "book":
            M = T @ _place(x, y, rng.uniform(-0.2, 0.2), z)
            for k in range(int(rng.integers(2, 8))):
                th, hh, dd = rng.uniform(0.02, 0.05), rng.uniform(0.15, 0.3), rng.uniform(0.12, 0.22)
                _box(b, (k * 0.05, -dd / 2, 0), (k * 0.05 + th, dd / 2, hh), M)
        elif kind == "cyl":
            r, h = rng.uniform(0.03, 0.08), rng.uniform(0.06, 0.3)
            _cyl(b, (0, 0, h / 2), r, h, M, res=16)
        elif kind == "sphere":
            r = rng.uniform(0.03, 0.1)
            _sphere(b, (0, 0, r), r, M, res=12)
        elif kind == "cone":
            r, h = rng.uniform(0.04, 0.1), rng.uniform(0.08, 0.25)
            _cyl(b, (0, 0, h / 2), r, h, M, res=16, kind="cone")
        else:  # monitor
            w = rng.uniform(0.4, 0.6)
            _box(b, (-0.1, -0.08, 0), (0.1, 0.08, 0.02), M)
            _box(b, (-0.02, -0.02, 0.02), (0.02, 0.02, 0.12), M)
            _box(b, (-w / 2, -0.03, 0.12), (w / 2, 0.0, 0.12 + w * 0.6), M)


def _overlaps(rect, rects, margin=0.05) -> bool:
    x0, x1, y0, y1 = rect
    for a0, a1, b0, b1 in rects:
        if x0 < a1 + margin and a0 < x1 + margin and y0 < b1 + margin and b0 < y1 + margin:
            return True
    return False


def _footprint(b: _Builder, T: np.ndarray) -> tuple[float, float, float, float]:
    V, _ = b.arrays()
    P = transform_points(T, V)
    return float(P[:, 0].min()), float(P[:, 0].max()), float(P[:, 1].min()), float(P[:, 1].max())


def _room_builder(
    rng: np.random.Generator,
    size_range: tuple[float, float] = (3.0, 8.0),
    height_range: tuple[float, float] = (2.4, 3.2),
    n_furniture: tuple[int, int] | None = None,
    l_shape_prob: float = 0.35,
    interior_wall_prob: float = 0.3,
    clutter_density: float = 6.0,
    details: bool = True,
) -> _Builder:
    b = _Builder()
    W, D = rng.uniform(*size_range, size=2)
    H = rng.uniform(*height_range)
    t = 0.1
    _box(b, (-t, -t, -t), (W + t, D + t, 0))  # floor
    _box(b, (-t, -t, H), (W + t, D + t, H + t))  # ceiling
    _box(b, (-t, -t, 0), (0, D + t, H))
    _box(b, (W, -t, 0), (W + t, D + t, H))
    _box(b, (0, -t, 0), (W, 0, H))
    _box(b, (0, D, 0), (W, D + t, H))
    occupied: list[tuple[float, float, float, float]] = []
    # wall segments: (x0, y0, x1, y1, inward yaw) where furniture may stand with its back
    walls = [(0, 0, W, 0, 0.0), (W, 0, W, D, math.pi / 2), (W, D, 0, D, math.pi), (0, D, 0, 0, -math.pi / 2)]
    if rng.random() < l_shape_prob:  # a solid block in one corner -> L-shaped room
        a, c = W * rng.uniform(0.3, 0.5), D * rng.uniform(0.3, 0.5)
        cx, cy = int(rng.integers(2)), int(rng.integers(2))
        x0, x1 = (0, a) if cx == 0 else (W - a, W)
        y0, y1 = (0, c) if cy == 0 else (D - c, D)
        _box(b, (x0, y0, 0), (x1, y1, H))
        occupied.append((x0, x1, y0, y1))
        # its two faces into the room
        fx = x1 if cx == 0 else x0
        fy = y1 if cy == 0 else y0
        walls.append((fx, y0, fx, y1, -math.pi / 2 if cx == 0 else math.pi / 2))
        walls.append((x0, fy, x1, fy, 0.0 if cy == 0 else math.pi))
    if rng.random() < interior_wall_prob:  # a partition wall with a doorway
        along_x = rng.random() < 0.5
        L, S = (W, D) if along_x else (D, W)
        pos = S * rng.uniform(0.35, 0.65)
        length = L * rng.uniform(0.4, 0.8)
        start = 0.0 if rng.random() < 0.5 else L - length
        door0 = start + rng.uniform(0.1, max(length - 1.0, 0.11))
        for s0, s1 in ((start, door0), (door0 + 0.9, start + length)):
            if s1 - s0 > 0.05:
                if along_x:
                    _box(b, (s0, pos - 0.05, 0), (s1, pos + 0.05, H))
                    occupied.append((s0, s1, pos - 0.05, pos + 0.05))
                else:
                    _box(b, (pos - 0.05, s0, 0), (pos + 0.05, s1, H))
                    occupied.append((pos - 0.05, pos + 0.05, s0, s1))
        if along_x:
            _box(b, (door0, pos - 0.05, 2.05), (door0 + 0.9, pos + 0.05, H))
        else:
            _box(b, (pos - 0.05, door0, 2.05), (pos + 0.05, door0 + 0.9, H))
    if details:
        for x0, y0, x1, y1, yaw in walls:  # skirting boards, door/window frames, pictures, radiators
            L = math.hypot(x1 - x0, y1 - y0)
            if L < 0.3:
                continue
            M = _place(x0, y0, math.atan2(y1 - y0, x1 - x0))  # local x along the wall, +y into the room
            _box(b, (0, 0, 0), (L, 0.012, 0.08), M)
            for _ in range(int(rng.poisson(0.35 * L + 0.5))):
                kind = rng.choice(["picture", "window", "door", "radiator", "switch"], p=[0.35, 0.25, 0.15, 0.15, 0.1])
                if kind == "picture":
                    w, h = rng.uniform(0.2, 1.2), rng.uniform(0.2, 0.9)
                    s, z = rng.uniform(0, max(L - w, 0.01)), rng.uniform(1.0, max(H - h - 0.2, 1.01))
                    _box(b, (s, 0, z), (s + w, rng.uniform(0.01, 0.04), z + h), M)
                elif kind in ("window", "door"):
                    w = rng.uniform(0.7, 1.6) if kind == "window" else rng.uniform(0.8, 1.0)
                    z0, z1 = (rng.uniform(0.7, 1.0), min(H - 0.2, 2.3)) if kind == "window" else (0.0, 2.05)
                    s = rng.uniform(0, max(L - w, 0.01))
                    f, p = 0.06, rng.uniform(0.015, 0.03)
                    _box(b, (s, 0, z0), (s + f, p, z1), M)
                    _box(b, (s + w - f, 0, z0), (s + w, p, z1), M)
                    _box(b, (s, 0, z1 - f), (s + w, p, z1), M)
                    if kind == "window":
                        _box(b, (s - 0.05, 0, z0 - 0.03), (s + w + 0.05, 0.15, z0), M)  # sill
                        _box(b, (s + w / 2 - 0.02, 0, z0), (s + w / 2 + 0.02, p * 0.6, z1), M)
                    else:
                        _box(b, (s + 0.8 * w, 0, 1.0), (s + 0.8 * w + 0.12, 0.06, 1.03), M)  # handle
                elif kind == "radiator":
                    w = rng.uniform(0.5, 1.4)
                    s = rng.uniform(0, max(L - w, 0.01))
                    for k in range(int(w / 0.06)):
                        _box(b, (s + k * 0.06, 0.03, 0.15), (s + k * 0.06 + 0.04, 0.11, 0.75), M)
                else:
                    s = rng.uniform(0, max(L - 0.1, 0.01))
                    _box(b, (s, 0, 1.05), (s + 0.08, 0.015, 1.13), M)
        for _ in range(int(rng.integers(0, 3))):  # ceiling lamps
            x, y = rng.uniform(0.5, W - 0.5), rng.uniform(0.5, D - 0.5)
            r = rng.uniform(0.1, 0.35)
            if rng.random() < 0.5:
                _cyl(b, (x, y, H - 0.04), r, 0.08)
            else:
                _cyl(b, (x, y, H - 0.3), 0.01, 0.6, res=8)
                _sphere(b, (x, y, H - 0.6 - r * 0.5), r * 0.6)
    area = W * D
    n_lo, n_hi = n_furniture if n_furniture is not None else (3, int(4 + area / 3.5))
    n = int(rng.integers(n_lo, max(n_hi, n_lo) + 1))
    for _ in range(n):
        for _try in range(15):
            if rng.random() < 0.55:
                name = str(rng.choice(list(_WALL_FURNITURE)))
                fb, surfs = _WALL_FURNITURE[name](rng)
                x0, y0, x1, y1, yaw = walls[int(rng.integers(len(walls)))]
                V, _ = fb.arrays()
                dmin = -V[:, 1].min()
                s = rng.uniform(0.0, 1.0)
                px, py = x0 + s * (x1 - x0), y0 + s * (y1 - y0)
                nrm = np.array([-math.sin(yaw), math.cos(yaw)])
                gap = rng.uniform(0.0, 0.03)
                px, py = px + nrm[0] * (dmin + gap), py + nrm[1] * (dmin + gap)
                M = _place(px, py, yaw + rng.normal(0, 0.01))
            else:
                name = str(rng.choice(list(_FREE_FURNITURE)))
                fb, surfs = _FREE_FURNITURE[name](rng)
                M = _place(rng.uniform(0.3, W - 0.3), rng.uniform(0.3, D - 0.3), rng.uniform(-math.pi, math.pi))
            fp = _footprint(fb, M)
            if fp[0] < -0.01 or fp[2] < -0.01 or fp[1] > W + 0.01 or fp[3] > D + 0.01 or _overlaps(fp, occupied):
                continue
            occupied.append(fp)
            b.extend(fb, M)
            if name == "table" and rng.random() < 0.6:  # chairs around a table
                V, _ = fb.arrays()
                hw, hd = V[:, 0].max(), V[:, 1].max()
                for side in range(4):
                    if rng.random() < 0.5:
                        continue
                    cb, _ = _chair(rng)
                    off = [(0, hd + 0.25, math.pi), (0, -hd - 0.25, 0.0), (hw + 0.25, 0, math.pi / 2), (-hw - 0.25, 0, -math.pi / 2)][side]
                    Mc = M @ _place(off[0], off[1], off[2] + rng.normal(0, 0.2))
                    fpc = _footprint(cb, Mc)
                    if fpc[0] > 0 and fpc[2] > 0 and fpc[1] < W and fpc[3] < D and not _overlaps(fpc, occupied[:-1], 0.0):
                        b.extend(cb, Mc)
            for sf in surfs:
                _clutter(rng, b, sf, M, clutter_density)
            break
    if rng.random() < 0.15:
        cb, _ = _column(rng, H)
        M = _place(rng.uniform(0.5, W - 0.5), rng.uniform(0.5, D - 0.5), 0.0)
        if not _overlaps(_footprint(cb, M), occupied):
            b.extend(cb, M)
    return b


def make_room(
    rng: np.random.Generator | int | None = None,
    size_range: tuple[float, float] = (3.0, 8.0),
    height_range: tuple[float, float] = (2.4, 3.2),
    n_furniture: tuple[int, int] | None = None,
    l_shape_prob: float = 0.35,
    interior_wall_prob: float = 0.3,
    clutter_density: float = 6.0,
    details: bool = True,
):
    """A random indoor room as one ``open3d.geometry.TriangleMesh`` (metres, z up).

    A box room of ``size_range`` x ``size_range`` x ``height_range`` (floor, ceiling and
    walls are 10 cm solid slabs), optionally L-shaped (a solid block in one corner)
    and/or split by a partition wall with a doorway; wall details (skirting boards,
    door and window frames, pictures, radiators, switches, ceiling lamps); furniture
    made of boxes, cylinders, cones and spheres (tables with chairs, chairs,
    shelves, cabinets, sofas, beds, lamps, bins, plants, crates, balls, columns),
    against the walls or free-standing; clutter (boxes, books, cups, balls,
    monitors) on tables, shelves and cabinets. Deterministic given ``rng``.
    """
    rng = np.random.default_rng(rng)
    return _room_builder(
        rng, size_range, height_range, n_furniture, l_shape_prob, interior_wall_prob, clutter_density, details
    ).mesh()


# ----------------------------------------------------------------------------- ray casting


ROOM_SHELL_TRIANGLES = 72  # make_room meshes start with floor, ceiling and 4 walls (6 boxes)
