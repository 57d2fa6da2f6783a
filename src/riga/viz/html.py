"""Interactive 3-D views of a registration as ONE self-contained, offline HTML file.

From Python::

    result = riga.register(src, tgt, keep_descriptors=True)
    riga.viz.save_html(result, "pair.html", gt_transform=T_gt)   # open in any browser
    fig = riga.viz.registration_figure(result)                    # a Plotly Figure: inline in Jupyter

The page holds the source (blue) and target (yellow) as in the PNGs, three modes
("before": input poses, "after": source moved by the estimate, "t-SNE": both clouds side
by side coloured by the joint descriptor t-SNE of :mod:`riga.viz.tsne`), the
correspondences as line segments (inliers green, outliers red; each mode has a button with
and one without them; at most ``max_lines`` drawn), and a header with the result's numbers. Orbit, zoom and pan are
Plotly's own 3-D camera controls.

Why Plotly: ``include_plotlyjs=True`` inlines its WebGL viewer (plotly.js, ~4.7 MB) into
the page, so the file opens offline with no server and no CDN; the same Figure shows
inline in a notebook; numpy arrays are written as base64 typed arrays (4 bytes a
coordinate), so a 3DMatch pair stays under 10 MB; the mode buttons are Plotly's own
(restyle of trace visibility), so there is no hand-written JavaScript. The alternatives were heavier or
not offline: k3d and pythreejs need a running widget kernel, PyVista's HTML export needs
trame/panel, Open3D's web viewer needs a server.

Large clouds are voxel-subsampled for the view (one voxel size for both clouds, the
smallest that keeps each under ``max_points``); the header says so.
"""

from __future__ import annotations

import html as _html
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from riga.errors import InputError
from riga.geometry.se3 import transform_points
from riga.viz.render import (
    INLIER_COLOR,
    MAX_LINES,
    OUTLIER_COLOR,
    SOURCE_COLOR,
    TARGET_COLOR,
    as_points,
    as_transform,
    correspondence_inliers,
    pca_frame,
    moved,
    subsample,
)
from riga.viz.summary import inlier_threshold, result_title, result_tsne_colors

VIEW_POINTS = 30_000  # per cloud in the pair view (a 3DMatch fragment has ~20k: all kept)
POINT_SIZE = 2.0      # marker diameter in pixels
ELEVATION = 35.0      # degrees above the target's plane of largest spread, as the PNG obliques


# ---- view subsampling -------------------------------------------------------------------
def view_voxel_size(clouds: Sequence[np.ndarray], max_points: int | None, total: bool = False,
                    iterations: int = 18) -> float:
    """The smallest voxel size (approximately) that keeps every cloud under ``max_points``.

    One voxel size for all clouds, so their densities stay comparable. ``total=True``
    bounds the sum over the clouds instead (the map view). 0.0 when nothing needs
    subsampling. Bisection in log space on the voxel edge (18 steps: ~1 % of the edge).
    """
    from riga.geometry.sampling import voxel_downsample

    if max_points is None:
        return 0.0
    if not (isinstance(max_points, (int, np.integer)) and max_points >= 1):
        raise InputError(f"max_points must be a positive integer or None, got {max_points!r}")
    pts = [np.asarray(c, dtype=np.float64) for c in clouds]

    def count(v: float) -> int:
        n = [len(voxel_downsample(p, v)) if v > 0 else len(p) for p in pts]
        return sum(n) if total else max(n)

    if count(0.0) <= max_points:
        return 0.0
    lo_all = np.min([p.min(0) for p in pts], axis=0)
    hi_all = np.max([p.max(0) for p in pts], axis=0)
    diag = float(np.linalg.norm(hi_all - lo_all)) or 1.0
    lo, hi = diag * 1e-6, diag * 2.0  # count(hi) is one voxel per cloud
    if count(hi) > max_points:
        raise InputError(f"cannot show {len(pts)} clouds with at most {max_points} points in all")
    for _ in range(iterations):
        mid = float(np.sqrt(lo * hi))
        if count(mid) <= max_points:
            hi = mid
        else:
            lo = mid
    return hi


def _view_rows(points: np.ndarray, voxel: float) -> np.ndarray:
    from riga.geometry.sampling import voxel_downsample

    return voxel_downsample(points, voxel) if voxel > 0 else np.arange(len(points))


def _view_note(voxel: float, counts: Sequence[tuple[str, int, int]]) -> str:
    if voxel <= 0:
        return "view: all points shown (" + ", ".join(f"{name} {n:,}" for name, n, _ in counts) + ")"
    parts = ", ".join(f"{name} {n:,} → {m:,}" for name, n, m in counts)
    return f"view: voxel-subsampled at {voxel:.3g} (cloud units) for display: {parts} points"


# ---- plotly plumbing --------------------------------------------------------------------
def _hex(rgb) -> str:
    r, g, b = (int(round(255 * float(np.clip(c, 0, 1)))) for c in rgb)
    return f"#{r:02x}{g:02x}{b:02x}"


def _hex_array(rgb: np.ndarray) -> list[str]:
    q = np.clip(np.rint(np.asarray(rgb, dtype=np.float64) * 255), 0, 255).astype(np.int64)
    return [f"#{r:02x}{g:02x}{b:02x}" for r, g, b in q]


def _segments(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(3K, 3) polyline a0 b0 NaN a1 b1 NaN ...: K separate segments in one trace."""
    out = np.full((3 * len(a), 3), np.nan, dtype=np.float32)
    out[0::3], out[1::3] = a, b
    return out


def _camera(points: np.ndarray, azimuth: float = -125.0, elevation: float = ELEVATION) -> dict:
    """Camera looking at ``points`` from the target's PCA frame (as the PNG "oblique-1").

    With ``aspectmode="data"`` Plotly scales every axis alike, so a world direction is
    also the eye direction in Plotly's normalised scene coordinates.
    """
    from riga.viz.render import view_basis

    _, frame = pca_frame(points)
    _, B = view_basis(frame, ("oblique", azimuth, elevation))
    d, up = B[2], B[1]
    eye = 1.7 * d
    return {"eye": dict(zip("xyz", map(float, eye))), "up": dict(zip("xyz", map(float, up))),
            "center": {"x": 0.0, "y": 0.0, "z": 0.0}}


def _layout(title_lines: Sequence[str], camera: dict, menus: list) -> dict:
    """Header: the first line as the title, the others as one left-aligned annotation below
    it (Plotly places multi-line titles badly)."""
    rest = "<br>".join(_html.escape(t) for t in title_lines[1:])
    axis = {"showbackground": False, "gridcolor": "#dddddd", "zerolinecolor": "#bbbbbb", "title": {"text": ""}}
    notes = [{"text": rest, "x": 0.0, "y": 1.0, "xref": "paper", "yref": "paper", "xanchor": "left",
              "yanchor": "bottom", "align": "left", "showarrow": False, "font": {"size": 12, "color": "#333333"}}]
    return {
        "title": {"text": "<b>" + _html.escape(title_lines[0]) + "</b>", "x": 0.005, "xanchor": "left", "y": 1.0,
                  "yref": "container", "yanchor": "top", "pad": {"t": 8}, "font": {"size": 15}},
        "annotations": notes if rest else [],
        "scene": {"aspectmode": "data", "dragmode": "orbit", "camera": camera,
                  "xaxis": dict(axis), "yaxis": dict(axis), "zaxis": dict(axis)},
        "margin": {"l": 8, "r": 8, "b": 0, "t": 34 + 17 * (len(title_lines) - 1)},
        "legend": {"x": 0.99, "xanchor": "right", "y": 0.02, "yanchor": "bottom", "itemsizing": "constant",
                   "bgcolor": "rgba(255,255,255,0.7)"},
        "updatemenus": menus,
        "paper_bgcolor": "white",
        "template": "none",
        "uirevision": "keep",  # keep the camera when the buttons restyle the data
    }


def header_text(fig) -> str:
    """The header of a figure made here, as plain lines (title, then the notes)."""
    import re

    parts = [fig.layout.title.text or ""] + [a.text or "" for a in fig.layout.annotations]
    return _html.unescape(re.sub(r"<br>", "\n", re.sub(r"</?b>", "", "<br>".join(parts))))


def _menu(buttons: list, active: int = 0) -> dict:
    """A row of buttons along the bottom-left corner (the header is at the top)."""
    return {"type": "buttons", "direction": "right", "buttons": buttons, "x": 0.01, "y": 0.01, "xanchor": "left",
            "yanchor": "bottom", "active": active, "showactive": True, "pad": {"r": 4, "t": 4},
            "bgcolor": "#f4f4f4", "font": {"size": 12}}


def _scatter(points: np.ndarray, color, name: str, size: float = POINT_SIZE, **kw):
    import plotly.graph_objects as go

    p = np.asarray(points, dtype=np.float32)
    return go.Scatter3d(x=p[:, 0], y=p[:, 1], z=p[:, 2], mode="markers", name=name,
                        marker={"size": size, "color": color, "line": {"width": 0}}, hoverinfo="name", **kw)


def _lines(segments: np.ndarray, color, name: str, width: float = 2.0, **kw):
    import plotly.graph_objects as go

    s = np.asarray(segments, dtype=np.float32).reshape(-1, 3)
    return go.Scatter3d(x=s[:, 0], y=s[:, 1], z=s[:, 2], mode="lines", name=name, connectgaps=False,
                        line={"color": color, "width": width}, hoverinfo="name", **kw)


# ---- the pair / registration view -------------------------------------------------------
def pair_figure(src_points, tgt_points, transform=None, *, title: str | None = None, gt_transform=None,
                src_corr=None, tgt_corr=None, inliers=None, threshold: float | None = None,
                tsne_colors=None, tsne_points=None, max_points: int | None = VIEW_POINTS,
                max_lines: int | None = MAX_LINES, seed: int = 0, show_lines: bool = False, mode: str | None = None):
    """A Plotly Figure of a pair: modes before / after (/ t-SNE), correspondence lines.

    Args:
        src_points, tgt_points: (N, 3) and (M, 3) arrays or clouds (``.points``).
        transform: (4, 4) source -> target; None shows the input poses only.
        title: the first header line (the second says how the clouds were subsampled).
        gt_transform: (4, 4) ground truth; with ``threshold`` it judges the matches.
        src_corr, tgt_corr: (C, 3) matched points in their own clouds' frames; inliers:
            (C,) bool (used unless ``gt_transform`` judges).
        tsne_colors: (rgb_src (N', 3), rgb_tgt (M', 3)) of the points ``tsne_points``
            = (src (N', 3), tgt (M', 3)); adds the "t-SNE" mode.
        max_points: per-cloud cap of the view (voxel subsampling); None shows all.
        max_lines: correspondences drawn (seeded uniform subset); None draws all.
        show_lines: lines visible when the page opens.
        mode: the mode the page opens in ("before", "after", "t-SNE"; default "after", or
            "before" without a transform).
    Returns:
        plotly.graph_objects.Figure (``fig.show()`` or just ``fig`` in a notebook).
    """
    import plotly.graph_objects as go

    src = as_points(src_points, "source points")
    tgt = as_points(tgt_points, "target points")
    T = None if transform is None else as_transform(transform)
    voxel = view_voxel_size([src, tgt], max_points)
    si, ti = _view_rows(src, voxel), _view_rows(tgt, voxel)
    s0, t0 = src[si], tgt[ti]
    s1 = moved(T, s0)
    note = _view_note(voxel, [("source", len(src), len(si)), ("target", len(tgt), len(ti))])

    # modes: (name, source xyz, target xyz, source colour, target colour, how the source is placed)
    sc, tc = _hex(SOURCE_COLOR), _hex(TARGET_COLOR)
    modes = [("before", s0, t0, sc, tc, None)]
    if T is not None:
        modes.append(("after", s1, t0, sc, tc, T))
    if tsne_colors is not None:
        if T is None or tsne_points is None:
            raise InputError("the t-SNE mode needs a transform and the described points (tsne_points)")
        sp, tp = as_points(tsne_points[0], "t-SNE source points"), as_points(tsne_points[1], "t-SNE target points")
        cs, ct = (np.asarray(c, dtype=np.float64) for c in tsne_colors)
        if cs.shape != sp.shape or ct.shape != tp.shape:
            raise InputError(f"t-SNE colours {cs.shape} / {ct.shape} do not match points {sp.shape} / {tp.shape}")
        ks, kt = _view_rows(sp, voxel), _view_rows(tp, voxel)
        # side by side along the target's first principal axis (source first), as the PNG
        _, frame = pca_frame(t0)
        sa, tq = moved(T, sp[ks]), tp[kt]
        ext = lambda p: np.ptp(p @ frame[0])  # noqa: E731
        off = -(1.15 * max(ext(sa), ext(tq))) * frame[0]
        modes.append(("t-SNE", sa + off, tq, _hex_array(cs[ks]), _hex_array(ct[kt]), (T, off)))

    # correspondences
    has_corr = src_corr is not None and tgt_corr is not None and len(np.asarray(src_corr).reshape(-1, 3)) > 0
    line_title = ""
    if has_corr:
        a = np.asarray(src_corr, dtype=np.float64).reshape(-1, 3)
        b = np.asarray(tgt_corr, dtype=np.float64).reshape(-1, 3)
        if len(a) != len(b):
            raise InputError(f"{len(a)} source and {len(b)} target correspondence points")
        inl = correspondence_inliers(a, b, inliers, gt_transform, threshold)
        k = subsample(len(a), max_lines, seed + 2)
        a, b, good = a[k], b[k], inl[k]
        judge = "ground truth" if gt_transform is not None else "estimate"
        line_title = (f"correspondences: {int(inl.sum())}/{len(inl)} inliers by the {judge}"
                      + (f" (threshold {threshold:g})" if threshold is not None else "") + f", {len(k)} drawn")

    def place(pts: np.ndarray, how) -> np.ndarray:
        if how is None:
            return pts
        if isinstance(how, tuple):
            return transform_points(how[0], pts) + how[1]
        return transform_points(how, pts)

    def lines_of(how) -> tuple[np.ndarray, np.ndarray]:
        pa = place(a, how)
        return _segments(pa[good], b[good]), _segments(pa[~good], b[~good])

    # one trace per (mode, cloud) and per (mode, inliers/outliers); a button shows one
    # mode with or without its lines. (A separate lines toggle would need per-trace
    # "leave as is" in restyle(), which Plotly's JSON arguments cannot express.)
    traces, groups = [], []  # groups[i] = (mode index, "cloud" | "lines")
    tgt_trace: dict[int, int] = {}
    for m, (name, sx, tx, scol, tcol, how) in enumerate(modes):
        traces.append(_scatter(sx, scol, "source"))
        groups.append((m, "cloud"))
        key = id(tx)
        if key not in tgt_trace:  # before and after share one target trace
            tgt_trace[key] = len(traces)
            traces.append(_scatter(tx, tcol, "target"))
            groups.append(({m}, "cloud"))
        else:
            groups[tgt_trace[key]][0].add(m)
        if has_corr:
            li, lo = lines_of(how)
            traces += [_lines(li, _hex(INLIER_COLOR), "inliers"), _lines(lo, _hex(OUTLIER_COLOR), "outliers")]
            groups += [(m, "lines"), (m, "lines")]

    def shown(m: int, with_lines: bool) -> list[bool]:
        out = []
        for where, kind in groups:
            here = m in where if isinstance(where, set) else m == where
            out.append(bool(here and (kind == "cloud" or with_lines)))
        return out

    names = [m[0] for m in modes]
    mode = mode or ("after" if T is not None else "before")
    if mode not in names:
        raise InputError(f"mode must be one of {', '.join(names)} here, got {mode!r}")
    start = names.index(mode)
    states = [(m, False) for m in range(len(modes))] + ([(m, True) for m in range(len(modes))] if has_corr else [])
    buttons = [{"label": modes[m][0] + (" + lines" if w else ""), "method": "restyle",
                "args": [{"visible": shown(m, w)}]} for m, w in states]
    active = states.index((start, bool(show_lines and has_corr)))
    for trace, vis in zip(traces, shown(*states[active])):
        trace.visible = vis
    menus = [_menu(buttons, active=active)]
    lines = [title or ("source moved by the given transform" if T is not None else "input poses")]
    if line_title:
        lines.append(line_title)
    lines.append(note)
    fig = go.Figure(traces, layout=_layout(lines, _camera(t0), menus))
    fig.layout.meta = {"riga": {"modes": [m[0] for m in modes], "voxel": voxel,
                                "view_points": [int(len(si)), int(len(ti))],
                                "buttons": [b["label"] for b in buttons]}}
    return fig


def _header(result, gt_transform) -> str:
    return result_title(result, gt_transform)


def registration_figure(result, gt_transform=None, threshold: float | None = None, *,
                        max_points: int | None = VIEW_POINTS, max_lines: int | None = MAX_LINES,
                        tsne: bool = True, tsne_points: int | None = None, colors=None, seed: int = 0,
                        show_lines: bool = False, mode: str | None = None):
    """The interactive view of a :class:`~riga.pipeline.RegistrationResult`.

    Header: estimator, inliers, fitness, success (and RRE / RTE against ``gt_transform``).
    The t-SNE mode is added when the result carries descriptors (``keep_descriptors=True``)
    and ``tsne`` is true; ``colors`` = precomputed ``(rgb_src, rgb_tgt)`` skips the t-SNE
    (as :func:`riga.viz.summary.result_tsne_colors` returns them). In a notebook the
    returned Figure displays inline.
    """
    from riga.viz.tsne import TSNE_POINTS

    thr = inlier_threshold(result, threshold) if gt_transform is not None else None
    tsne_pts = tsne_cols = None
    if tsne and result.source_descriptors is not None and result.target_descriptors is not None:
        if colors is None:
            sp, tp, cs, ct = result_tsne_colors(result, seed, tsne_points or TSNE_POINTS)
        else:
            sp = result.source.points[result.source_descriptors.point_rows]
            tp = result.target.points[result.target_descriptors.point_rows]
            cs, ct = colors
        tsne_pts, tsne_cols = (sp, tp), (cs, ct)
    return pair_figure(result.source.points, result.target.points, result.transformation,
                       title=_header(result, gt_transform), gt_transform=gt_transform, src_corr=result.source_points,
                       tgt_corr=result.target_points, inliers=result.inliers, threshold=thr, tsne_colors=tsne_cols,
                       tsne_points=tsne_pts, max_points=max_points, max_lines=max_lines, seed=seed,
                       show_lines=show_lines, mode=mode)


# ---- writing ----------------------------------------------------------------------------
def _check_html_path(path) -> Path:
    p = Path(path)
    if p.suffix.lower() not in (".html", ".htm"):
        raise InputError(f"HTML output must end in .html or .htm, got {str(p)!r}")
    if p.is_dir():
        raise InputError(f"HTML output {p} is a folder")
    if not p.resolve().parent.is_dir():
        raise InputError(f"folder of the HTML output does not exist: {p.parent}")
    return p


def figure_html(fig, page_title: str = "riga") -> str:
    """The page: Plotly's full HTML with plotly.js inlined (no CDN, no MathJax)."""
    text = fig.to_html(include_plotlyjs=True, include_mathjax=False, full_html=True, default_height="100vh",
                       config={"displaylogo": False, "responsive": True, "scrollZoom": True})
    title = f"<title>{_html.escape(page_title)}</title><style>body{{margin:0}}</style>"
    return text.replace("<head>", "<head>" + title, 1)


def write_figure_html(fig, path, page_title: str = "riga") -> Path:
    """Write ``fig`` as one self-contained HTML file, atomically (temporary file + rename,
    so a reader never sees half a page and a failed write leaves no partial file)."""
    p = _check_html_path(path)
    text = figure_html(fig, page_title)
    tmp = p.with_name(f".{p.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, p)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return p


def save_html(result, path, gt_transform=None, threshold: float | None = None, **kw) -> Path:
    """Write the interactive view of ``result`` (or of a ready Plotly Figure) to ``path``.

    ``kw`` as :func:`registration_figure` (max_points, max_lines, tsne, tsne_points,
    colors, seed, show_lines, mode). Returns the path.
    """
    import plotly.graph_objects as go

    fig = result if isinstance(result, go.Figure) else registration_figure(result, gt_transform, threshold, **kw)
    return write_figure_html(fig, path, page_title=f"riga: {Path(path).stem}")


def save_pair_html(src_cloud, tgt_cloud, transform, path, gt_transform=None,
                   max_points: int | None = VIEW_POINTS) -> Path:
    """The view of two clouds and a (4, 4) source -> target transform (before / after)."""
    T = as_transform(transform)
    title = "source moved by the given transform"
    if gt_transform is not None:
        from riga.geometry.se3 import rotation_angle

        G = as_transform(gt_transform, "ground-truth transform")
        D = np.linalg.inv(G) @ T
        title += (f" · vs ground truth: RRE {np.rad2deg(rotation_angle(D[:3, :3])):.2f} deg, "
                  f"RTE {np.linalg.norm(T[:3, 3] - G[:3, 3]):.3f}")
    fig = pair_figure(src_cloud, tgt_cloud, T, title=title, max_points=max_points)
    return write_figure_html(fig, path, page_title=f"riga: {Path(path).stem}")
