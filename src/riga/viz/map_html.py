"""Interactive 3-D view of a map (many scans and their pose graph) as one offline HTML file.

For ``riga map --html`` and from Python::

    save_map_html(clouds, poses, edges, "map.html")

Each scan gets its own colour (a qualitative palette); the pose graph is drawn on the
scans' positions (their poses' translations): odometry edges (sequence neighbours) dark
grey, loop closures magenta, and edges the optimisation pruned (if given) light and
dashed. Buttons show scans and graph together or either alone; the legend toggles
single scans. Takes plain arrays and lists, so any mapper can call it. The clouds are
voxel-subsampled together for the view (one voxel size, at most ``max_points`` points in
all); the header says so. See :mod:`riga.viz.html` for the page and why it is Plotly.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from riga.errors import InputError
from riga.geometry.se3 import transform_points
from riga.viz.html import (
    _camera,
    _layout,
    _lines,
    _menu,
    _scatter,
    _segments,
    _view_note,
    _view_rows,
    view_voxel_size,
    write_figure_html,
)
from riga.viz.render import as_points, as_transform

MAP_POINTS = 200_000  # points in all scans together
EDGE_KINDS = ("odometry", "loop", "pruned")
EDGE_COLORS = {"odometry": "#444444", "loop": "#d6249f", "pruned": "#b0b0b0"}
# Plotly's "D3" + "Dark24"-like qualitative colours, without the blue / yellow of the pair view's
# source and target (so a scan is never mistaken for those)
PALETTE = ("#e6194b", "#3cb44b", "#4363d8", "#f58231", "#911eb4", "#42d4f4", "#f032e6", "#469990",
           "#9a6324", "#800000", "#808000", "#000075", "#a9a9a9", "#e377c2", "#17becf", "#bcbd22",
           "#8c564b", "#2ca02c", "#ff7f0e", "#7f7f7f")


def scan_colors(n: int) -> list[str]:
    """``n`` distinct-looking colours (the palette, then evenly spaced hues past 20)."""
    if n <= len(PALETTE):
        return list(PALETTE[:n])
    import colorsys

    return [PALETTE[i] if i < len(PALETTE) else
            "#%02x%02x%02x" % tuple(int(255 * c) for c in colorsys.hsv_to_rgb((i * 0.618034) % 1.0, 0.75, 0.85))
            for i in range(n)]


def parse_edges(edges, n_scans: int) -> list[tuple[int, int, str]]:
    """Edges as (i, j, kind) with kind in ``EDGE_KINDS``.

    Each edge is ``(i, j)`` (a loop closure unless ``|i - j| == 1``, the convention of
    Open3D's pose-graph examples), ``(i, j, kind)`` with kind a name of ``EDGE_KINDS``, or
    ``(i, j, is_loop)`` with a bool.
    """
    out = []
    for e in edges if edges is not None else []:
        try:
            e = tuple(e)
        except TypeError:
            raise InputError(f"an edge is (i, j) or (i, j, kind), got {e!r}") from None
        if len(e) not in (2, 3):
            raise InputError(f"an edge is (i, j) or (i, j, kind), got {e!r}")
        try:
            i, j = int(e[0]), int(e[1])
        except (TypeError, ValueError):
            raise InputError(f"edge scan indices must be integers, got {e!r}") from None
        if not (0 <= i < n_scans and 0 <= j < n_scans) or i == j:
            raise InputError(f"edge {e!r} does not join two of the {n_scans} scans (indices 0..{n_scans - 1})")
        if len(e) == 2:
            kind = "odometry" if abs(i - j) == 1 else "loop"
        elif isinstance(e[2], (bool, np.bool_)):
            kind = "loop" if e[2] else "odometry"
        else:
            kind = str(e[2])
            if kind not in EDGE_KINDS:
                raise InputError(f"edge kind must be one of {', '.join(EDGE_KINDS)}, got {kind!r}")
        out.append((i, j, kind))
    return out


def map_figure(clouds: Sequence, poses, edges=(), names: Sequence[str] | None = None, title: str | None = None,
               max_points: int | None = MAP_POINTS, point_size: float = 1.5):
    """A Plotly Figure of a map.

    Args:
        clouds: K clouds, each (N_k, 3) in its own frame (arrays or objects with ``.points``).
        poses: (K, 4, 4) scan -> map transforms (x_map = R x_scan + t).
        edges: pose-graph edges, see :func:`parse_edges`.
        names: K labels (default ``scan 0`` ...).
        title: the first header line (default: counts of scans and edges).
        max_points: all scans together at most this many points in the view; None: all.
    Returns:
        plotly.graph_objects.Figure.
    """
    import plotly.graph_objects as go

    pts = [as_points(c, f"cloud {k}") for k, c in enumerate(clouds)]
    if not pts:
        raise InputError("a map needs at least one cloud")
    P = np.asarray(poses, dtype=np.float64)
    if P.shape != (len(pts), 4, 4):
        raise InputError(f"poses must be ({len(pts)}, 4, 4) for {len(pts)} clouds, got shape {P.shape}")
    P = np.stack([as_transform(T, f"pose {k}") for k, T in enumerate(P)])
    names = [f"scan {k}" for k in range(len(pts))] if names is None else [str(n) for n in names]
    if len(names) != len(pts):
        raise InputError(f"{len(names)} names for {len(pts)} clouds")
    E = parse_edges(edges, len(pts))

    voxel = view_voxel_size(pts, max_points, total=True)
    rows = [_view_rows(p, voxel) for p in pts]
    world = [transform_points(P[k], pts[k][rows[k]]) for k in range(len(pts))]
    total_in, total_out = sum(len(p) for p in pts), sum(len(r) for r in rows)
    note = _view_note(voxel, [(f"{len(pts)} scans", total_in, total_out)])

    colors = scan_colors(len(pts))
    traces = [_scatter(w, c, n, size=point_size, legendgroup="scans", legendgrouptitle_text="scans" if k == 0 else None)
              for k, (w, c, n) in enumerate(zip(world, colors, names))]
    n_scan_traces = len(traces)
    nodes = P[:, :3, 3]
    traces.append(go.Scatter3d(x=nodes[:, 0], y=nodes[:, 1], z=nodes[:, 2], mode="markers+text", text=names,
                               textposition="top center", name="scan positions", hoverinfo="text",
                               marker={"size": 4, "color": "#000000", "symbol": "diamond"},
                               textfont={"size": 10, "color": "#000000"}, legendgroup="graph"))
    counts = {k: 0 for k in EDGE_KINDS}
    for kind in EDGE_KINDS:
        sel = [(i, j) for i, j, kd in E if kd == kind]
        counts[kind] = len(sel)
        if not sel:
            continue
        a = nodes[[i for i, _ in sel]]
        b = nodes[[j for _, j in sel]]
        label = {"odometry": "odometry edges", "loop": "loop closures", "pruned": "pruned edges"}[kind]
        tr = _lines(_segments(a, b), EDGE_COLORS[kind], f"{label} ({len(sel)})", width=5 if kind == "loop" else 4,
                    legendgroup="graph")
        if kind == "pruned":
            tr.line.dash = "dash"
        traces.append(tr)
    n = len(traces)
    scans_only = [k < n_scan_traces for k in range(n)]
    graph_only = [k >= n_scan_traces for k in range(n)]
    buttons = [{"label": "scans + graph", "method": "restyle", "args": [{"visible": [True] * n}]},
               {"label": "scans", "method": "restyle", "args": [{"visible": scans_only}]},
               {"label": "graph", "method": "restyle", "args": [{"visible": graph_only}]}]
    head = title or (f"map: {len(pts)} scans, {len(E)} pose-graph edges ({counts['odometry']} odometry, "
                     f"{counts['loop']} loop closures" + (f", {counts['pruned']} pruned" if counts["pruned"] else "")
                     + ")")
    fig = go.Figure(traces, layout=_layout([head, note], _camera(np.concatenate(world)), [_menu(buttons)]))
    fig.layout.meta = {"riga": {"scans": len(pts), "edges": counts, "voxel": voxel, "view_points": int(total_out)}}
    return fig


def save_map_html(clouds: Sequence, poses, edges, path, names: Sequence[str] | None = None,
                  title: str | None = None, max_points: int | None = MAP_POINTS) -> Path:
    """Write the map view (see :func:`map_figure`) as one self-contained HTML file."""
    fig = map_figure(clouds, poses, edges, names=names, title=title, max_points=max_points)
    return write_figure_html(fig, path, page_title=f"riga map: {Path(path).stem}")
