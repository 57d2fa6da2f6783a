"""Headless Matplotlib (Agg) renders of point cloud pairs.

No OpenGL / Open3D window is needed: points are projected orthographically onto a few
viewpoints and drawn as a depth-sorted 2-D scatter (painter's algorithm, far points
first, with a mild depth shading), so the pictures render anywhere.

Viewpoints come from the PCA of the *target* cloud (axes e1 >= e2 >= e3 by variance,
signs fixed by the skewness of each projection, e3 = e1 x e2): "top" looks along e3 onto
the plane of largest spread (for an indoor scan usually the floor plan), the obliques
look from 35 degrees above that plane from two azimuths. The views therefore follow the
data, not the arbitrary world axes, and stay informative whatever the rotation.

Colours follow the paper: source blue, target yellow. Large clouds are subsampled
(seeded) to at most ``max_points`` points per cloud and panel (default 20,000); the
correspondence plot draws at most ``max_lines`` (default 300) line segments.

Images have a fixed size in pixels (``size=(width, height)``), independent of ``dpi``
(which only scales fonts and markers).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from riga.errors import InputError
from riga.geometry.se3 import transform_points

SOURCE_COLOR = (0.08, 0.40, 0.85)   # blue
TARGET_COLOR = (1.00, 0.76, 0.00)   # yellow
INLIER_COLOR = (0.05, 0.70, 0.15)   # green
OUTLIER_COLOR = (0.90, 0.10, 0.10)  # red
BACKGROUND = (1.0, 1.0, 1.0)

DEFAULT_SIZE = (1600, 800)
DEFAULT_DPI = 100
MAX_POINTS = 20000
MAX_LINES = 300
SHADE = 0.35  # colours vary between (1 - SHADE) * colour (far) and colour (near)

#: name -> (azimuth, elevation) in degrees, in the target's PCA frame.
VIEWS: dict[str, tuple[float, float]] = {
    "top": (-90.0, 90.0),
    "oblique-1": (-125.0, 35.0),
    "oblique-2": (-35.0, 35.0),
    "side": (-90.0, 0.0),
}
DEFAULT_VIEWS = ("top", "oblique-1", "oblique-2")


# ---- checks -----------------------------------------------------------------------------
def as_points(x, name: str) -> np.ndarray:
    """(N, 3) float64 finite points from an array or anything with ``.points``."""
    pts = getattr(x, "points", x)
    pts = np.asarray(pts, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0:
        raise InputError(f"{name} must be a non-empty (N, 3) array, got shape {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise InputError(f"{name} has non-finite coordinates")
    return pts


def as_transform(T, name: str = "transform") -> np.ndarray:
    """A (4, 4) rigid transform, checked (finite, last row 0 0 0 1, orthonormal R)."""
    try:
        T = np.asarray(T, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} is not a 4x4 array of numbers: {exc}") from None
    if T.shape != (4, 4):
        raise InputError(f"{name} must be a 4x4 matrix, got shape {T.shape}")
    if not np.all(np.isfinite(T)):
        raise InputError(f"{name} has non-finite entries")
    if not np.allclose(T[3], [0, 0, 0, 1], atol=1e-6):
        raise InputError(f"{name}: last row must be 0 0 0 1, got {T[3].tolist()}")
    R = T[:3, :3]
    err = float(np.abs(R @ R.T - np.eye(3)).max())
    if err > 1e-3 or np.linalg.det(R) < 0:
        raise InputError(f"{name}: the upper-left 3x3 block is not a rotation (|R R^T - I| = {err:.2g}, "
                         f"det = {np.linalg.det(R):.3g})")
    return T


def parse_size(size) -> tuple[int, int]:
    """(width, height) in pixels from a pair or a ``"WxH"`` string."""
    if isinstance(size, str):
        parts = size.lower().replace("×", "x").split("x")
        try:
            w, h = (int(p) for p in parts)
        except ValueError:
            raise InputError(f"size must look like 1600x800, got {size!r}") from None
    else:
        try:
            w, h = (int(v) for v in size)
        except (TypeError, ValueError):
            raise InputError(f"size must be (width, height), got {size!r}") from None
    if not (16 <= w <= 20000 and 16 <= h <= 20000):
        raise InputError(f"image size {w}x{h} out of range (16..20000 pixels per side)")
    return w, h


def moved(T: np.ndarray | None, pts: np.ndarray) -> np.ndarray:
    """(N, 3) ``pts`` moved by ``T``, or as they are when ``T`` is None."""
    return pts if T is None else transform_points(T, pts)


def subsample(n: int, cap: int | None, seed: int = 0) -> np.ndarray:
    """Sorted seeded row subset of size min(n, cap)."""
    if cap is None or n <= cap:
        return np.arange(n)
    return np.sort(np.random.default_rng(seed).choice(n, int(cap), replace=False))


# ---- camera -----------------------------------------------------------------------------
def pca_frame(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centre (3,) and rotation (3, 3) whose rows e1, e2, e3 are the principal axes.

    Signs are fixed by the skewness of each projection (rotation equivariant, so a rotated
    cloud gets the rotated frame), and e3 = e1 x e2 keeps the frame right-handed.
    """
    pts = as_points(points, "points")
    c = pts.mean(0)
    x = pts - c
    if len(pts) < 3:
        return c, np.eye(3)
    w, V = np.linalg.eigh(x.T @ x / len(x))
    E = V[:, ::-1].T.copy()  # rows by decreasing variance
    for i in range(2):
        proj = x @ E[i]
        if np.sum(proj ** 3) < 0:
            E[i] = -E[i]
    E[2] = np.cross(E[0], E[1])
    return c, E


def view_basis(frame: np.ndarray, view) -> tuple[str, np.ndarray]:
    """(name, (3, 3) rows right, up, towards-camera) in world coordinates for ``view``.

    ``view`` is a name of :data:`VIEWS` or ``(name, azimuth_deg, elevation_deg)``.
    """
    if isinstance(view, str):
        if view not in VIEWS:
            raise InputError(f"unknown view {view!r}; choose from {sorted(VIEWS)} or pass (name, azimuth, elevation)")
        name, (az, el) = view, VIEWS[view]
    else:
        try:
            name, az, el = view
            az, el = float(az), float(el)
        except (TypeError, ValueError):
            raise InputError(f"a view is a name or (name, azimuth, elevation), got {view!r}") from None
    a, e = np.deg2rad(az), np.deg2rad(el)
    d = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    r = np.array([-np.sin(a), np.cos(a), 0.0])
    u = np.cross(d, r)
    B = np.stack([r, u, d]) @ frame  # PCA coordinates -> world
    return str(name), B


def project(points: np.ndarray, centre: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """(N, 3): screen x, screen y, depth (larger = nearer the camera)."""
    return (points - centre) @ basis.T


def resolve_views(views) -> list:
    if views is None:
        return list(DEFAULT_VIEWS)
    if isinstance(views, str) or (isinstance(views, tuple) and len(views) == 3 and isinstance(views[1], (int, float))):
        return [views]
    views = list(views)
    if not views:
        raise InputError("views must name at least one view")
    return views


# ---- figure plumbing --------------------------------------------------------------------
def new_figure(size=DEFAULT_SIZE, dpi: int = DEFAULT_DPI):
    """An Agg-backed Figure of exactly ``size`` pixels (no pyplot, no display needed)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    w, h = parse_size(size)
    if not (isinstance(dpi, (int, float)) and 10 <= dpi <= 1000):
        raise InputError(f"dpi must be a number in 10..1000, got {dpi!r}")
    fig = Figure(figsize=(w / dpi, h / dpi), dpi=dpi, facecolor=BACKGROUND)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig, path: str | Path) -> Path:
    """Write ``fig`` as PNG at its own size in pixels (never ``bbox_inches='tight'``)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    from riga.atomic import atomic_path

    with atomic_path(path) as tmp:  # a crash never leaves half a PNG
        fig.savefig(tmp, dpi=fig.dpi, facecolor=fig.get_facecolor(), format="png")
    return path


def _marker_size(n_points: int, panel_px: float, dpi: float) -> float:
    """Scatter size (points^2) so a panel of ``n_points`` looks filled but not blotted."""
    diameter_px = float(np.clip(1.6 * panel_px / np.sqrt(max(n_points, 1)), 1.2, 8.0))
    return (diameter_px * 72.0 / dpi) ** 2


def _shaded(base: np.ndarray, depth: np.ndarray, shade: float) -> np.ndarray:
    """(N, 3) colours: ``base`` (N, 3) dimmed towards the far end of ``depth``."""
    if shade <= 0 or len(depth) == 0 or np.ptp(depth) == 0:
        return base
    lo, hi = np.percentile(depth, [2, 98])
    t = np.clip((depth - lo) / max(hi - lo, 1e-12), 0, 1)
    return base * ((1 - shade) + shade * t)[:, None]


def draw_points(ax, xyz: np.ndarray, colors: np.ndarray, marker_size: float, shade: float = SHADE) -> None:
    """Depth-sorted scatter of screen-space ``xyz`` (N, 3) with (N, 3) ``colors``."""
    if len(xyz) == 0:
        return
    order = np.argsort(xyz[:, 2], kind="stable")
    cols = _shaded(np.asarray(colors, dtype=np.float64), xyz[:, 2], shade)
    ax.scatter(xyz[order, 0], xyz[order, 1], c=np.clip(cols[order], 0, 1), s=marker_size,
               marker="o", linewidths=0, edgecolors="none", rasterized=False)


def _frame_axes(ax, xy: np.ndarray, pad: float = 0.04) -> None:
    # equal aspect by growing the data limits (never squashing the panel)
    ax.update_datalim(np.stack([xy.min(0), xy.max(0)]))
    ax.set_aspect("equal", adjustable="datalim")
    ax.margins(pad)
    ax.autoscale_view()
    ax.set_xticks([])
    ax.set_yticks([])
    for s in ax.spines.values():
        s.set_visible(False)


def _legend(fig, items: Sequence[tuple[str, tuple]], fontsize: float) -> None:
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], marker="o" if kind == "point" else None, linestyle="-" if kind == "line" else "",
                      color=color, markersize=fontsize * 0.9, linewidth=2, label=label)
               for label, color, kind in items]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), frameon=False, fontsize=fontsize,
               bbox_to_anchor=(0.5, 0.0))


def _fontsize(size) -> float:
    w, h = parse_size(size)
    return float(np.clip(min(w, 2 * h) / 110.0, 7, 20))


# ---- renders ----------------------------------------------------------------------------
def render_pair(src_points, tgt_points, transform=None, views=None, size=DEFAULT_SIZE, dpi: int = DEFAULT_DPI,
                max_points: int | None = MAX_POINTS, seed: int = 0, title: str | None = None,
                before: bool = True, shade: float = SHADE):
    """The pair before (input poses) and after alignment by ``transform``.

    Args:
        src_points, tgt_points: (N, 3) arrays or clouds (``.points``).
        transform: (4, 4) source -> target; None shows only the input poses.
        views: names of :data:`VIEWS` or (name, azimuth, elevation) tuples, one column each
            (default top + two obliques, from the target's PCA).
        size: (width, height) in pixels of the whole image.
        max_points: per-cloud cap for drawing (seeded subsample); None draws all.
        before: add the "before" row (only used when ``transform`` is given).
    Returns:
        matplotlib Figure (Agg), rows "before" / "after", one column per view.
    """
    src = as_points(src_points, "source points")
    tgt = as_points(tgt_points, "target points")
    T = None if transform is None else as_transform(transform)
    views = resolve_views(views)
    si, ti = subsample(len(src), max_points, seed), subsample(len(tgt), max_points, seed + 1)
    src, tgt = src[si], tgt[ti]
    rows = [("before", src)] if T is None else ([("before", src)] if before else []) + [("after", transform_points(T, src))]
    w, h = parse_size(size)
    fs = _fontsize(size)
    fig = new_figure(size, dpi)
    centre, frame = pca_frame(tgt)
    nr, nc = len(rows), len(views)
    bottom = min(0.12, 2.6 * fs / h)
    top = 1 - (1.8 * fs + (1.8 * fs if title else 0.0)) / h
    gs = fig.add_gridspec(nr, nc, left=0.01, right=0.99, bottom=bottom, top=top, wspace=0.02, hspace=0.12)
    panel_px = min(w / nc, h * (top - bottom) / nr)
    colors = np.concatenate([np.tile(SOURCE_COLOR, (len(src), 1)), np.tile(TARGET_COLOR, (len(tgt), 1))])
    for r, (label, s) in enumerate(rows):
        for c, view in enumerate(views):
            name, B = view_basis(frame, view)
            ax = fig.add_subplot(gs[r, c])
            xyz = project(np.concatenate([s, tgt]), centre, B)
            draw_points(ax, xyz, colors, _marker_size(len(xyz) * 0.6, panel_px, dpi), shade)
            _frame_axes(ax, xyz[:, :2])
            ax.set_title(f"{label} · {name}", fontsize=fs, pad=2)
    _legend(fig, [("source", SOURCE_COLOR, "point"), ("target", TARGET_COLOR, "point")], fs)
    if title:
        fig.suptitle(title, fontsize=fs * 1.1, y=0.995, va="top")
    return fig


def side_by_side(src: np.ndarray, tgt: np.ndarray, centre: np.ndarray, basis: np.ndarray,
                 gap: float = 0.15) -> tuple[np.ndarray, np.ndarray]:
    """Screen coordinates of ``src`` (left) and ``tgt`` (right), without overlap.

    Both are projected with the same camera; the source is shifted along screen x so its
    right edge sits ``gap`` x the larger width left of the target's left edge.
    """
    ps, pt = project(src, centre, basis), project(tgt, centre, basis)
    ws, wt = np.ptp(ps[:, 0]), np.ptp(pt[:, 0])
    shift = (pt[:, 0].min() - gap * max(ws, wt, 1e-9)) - ps[:, 0].max()
    ps = ps.copy()
    ps[:, 0] += shift
    ps[:, 1] += np.median(pt[:, 1]) - np.median(ps[:, 1])
    return ps, pt


def correspondence_inliers(src_corr: np.ndarray, tgt_corr: np.ndarray, inliers=None, gt_transform=None,
                           threshold: float | None = None) -> np.ndarray:
    """(C,) bool: ``inliers`` if given, else ``|T_gt s - t| < threshold``."""
    if gt_transform is not None:
        if threshold is None or not threshold > 0:
            raise InputError(f"a ground-truth transform needs a positive inlier threshold, got {threshold!r}")
        T = as_transform(gt_transform, "ground-truth transform")
        return np.linalg.norm(transform_points(T, src_corr) - tgt_corr, axis=1) < float(threshold)
    if inliers is None:
        raise InputError("pass an inlier mask or a ground-truth transform with a threshold")
    m = np.asarray(inliers).astype(bool).reshape(-1)
    if len(m) != len(src_corr):
        raise InputError(f"inlier mask has {len(m)} entries for {len(src_corr)} correspondences")
    return m


def render_correspondences(src_points, tgt_points, src_corr, tgt_corr, inliers=None, gt_transform=None,
                           threshold: float | None = None, transform=None, view="top", size=DEFAULT_SIZE,
                           dpi: int = DEFAULT_DPI, max_lines: int | None = MAX_LINES,
                           max_points: int | None = MAX_POINTS, seed: int = 0, title: str | None = None):
    """Correspondences as line segments between the two clouds placed side by side.

    Args:
        src_points, tgt_points: the clouds (drawn faintly).
        src_corr, tgt_corr: (C, 3) matched points (in their own clouds' frames).
        inliers: (C,) bool mask; or ``gt_transform`` + ``threshold`` to judge each match by
            the ground truth (takes precedence over ``inliers``).
        transform: (4, 4) applied to the source before placing it (e.g. the estimate or
            the ground truth), so that true matches are parallel lines; None keeps it as is.
        view: one view (name or (name, azimuth, elevation)) from the target's PCA.
        max_lines: draw at most this many correspondences (seeded uniform subset, so the
            drawn inlier ratio matches the full one in expectation); the title counts all.
    Returns:
        matplotlib Figure: green lines inliers, red outliers.
    """
    src = as_points(src_points, "source points")
    tgt = as_points(tgt_points, "target points")
    sc = np.asarray(src_corr, dtype=np.float64).reshape(-1, 3)
    tc = np.asarray(tgt_corr, dtype=np.float64).reshape(-1, 3)
    if len(sc) != len(tc):
        raise InputError(f"{len(sc)} source and {len(tc)} target correspondence points")
    inl = correspondence_inliers(sc, tc, inliers, gt_transform, threshold) if len(sc) else np.zeros(0, bool)
    T = None if transform is None else as_transform(transform)
    src = src[subsample(len(src), max_points, seed)]
    tgt = tgt[subsample(len(tgt), max_points, seed + 1)]
    centre, frame = pca_frame(tgt)
    name, B = view_basis(frame, view)
    w, h = parse_size(size)
    fs = _fontsize(size)
    fig = new_figure(size, dpi)
    bottom = min(0.12, 2.6 * fs / h)
    ax = fig.add_axes((0.01, bottom, 0.98, 1 - bottom - min(0.1, 2.2 * fs / h)))
    src_w = moved(T, src)
    ps, pt = side_by_side(src_w, tgt, centre, B)
    shift = ps[:, :2].mean(0) - project(src_w, centre, B)[:, :2].mean(0)
    n = len(ps) + len(pt)
    faint_s = tuple(0.55 + 0.45 * np.asarray(SOURCE_COLOR))
    faint_t = tuple(0.55 + 0.45 * np.asarray(TARGET_COLOR))
    cols = np.concatenate([np.tile(faint_s, (len(ps), 1)), np.tile(faint_t, (len(pt), 1))])
    draw_points(ax, np.concatenate([ps, pt]), cols, _marker_size(n * 0.5, min(w / 2, h), dpi), shade=0.15)
    if len(sc):
        k = subsample(len(sc), max_lines, seed + 2)
        a = project(moved(T, sc[k]), centre, B)[:, :2] + shift
        b = project(tc[k], centre, B)[:, :2]
        from matplotlib.collections import LineCollection

        good = inl[k]
        lw = float(np.clip(w / 1600.0, 0.5, 2.0))
        # outliers below inliers so the structure of the inliers stays visible
        for mask, color, z in ((~good, OUTLIER_COLOR, 3), (good, INLIER_COLOR, 4)):
            if mask.any():
                ax.add_collection(LineCollection(np.stack([a[mask], b[mask]], 1), colors=[color], linewidths=lw,
                                                 alpha=0.75, zorder=z))
        ax.scatter(np.r_[a[:, 0], b[:, 0]], np.r_[a[:, 1], b[:, 1]], s=(lw * 2.2) ** 2, c="k", zorder=5,
                   linewidths=0)
    _frame_axes(ax, np.concatenate([ps[:, :2], pt[:, :2]]))
    judge = "ground truth" if gt_transform is not None else "estimate"
    head = title or "correspondences"
    ni = int(inl.sum())
    drawn = min(len(sc), max_lines) if max_lines is not None else len(sc)
    ax.set_title(f"{head}: {ni}/{len(sc)} inliers ({100.0 * ni / max(len(sc), 1):.1f}%, by the {judge}); "
                 f"{drawn} drawn · source left, target right · {name} view", fontsize=fs, pad=3)
    _legend(fig, [("source", SOURCE_COLOR, "point"), ("target", TARGET_COLOR, "point"),
                  ("inlier", INLIER_COLOR, "line"), ("outlier", OUTLIER_COLOR, "line")], fs)
    return fig
