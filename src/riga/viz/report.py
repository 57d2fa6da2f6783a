"""Figures of a registration, from Python (notebooks) and for ``riga visualize``.

From Python::

    result = riga.register(src, tgt, keep_descriptors=True)
    paths = save_registration_figures(result, "figs/", gt_transform=T_gt)
    fig = show_before_after(result)        # a matplotlib Figure, displays in Jupyter

``save_registration_figures`` writes ``before_after.png``, ``correspondences.png`` and,
when the result carries descriptors, ``tsne.png``. ``save_pair_figures`` writes
``before_after.png`` for two clouds and a transform only. The ``riga visualize`` command
is :mod:`riga.viz.command`.
"""

from __future__ import annotations

from pathlib import Path

from riga.errors import InputError
from riga.viz.render import (
    DEFAULT_DPI,
    DEFAULT_SIZE,
    MAX_LINES,
    MAX_POINTS,
    as_points,
    as_transform,
    parse_size,
    render_correspondences,
    render_pair,
    save_figure,
)
from riga.viz.summary import inlier_threshold, result_title, result_tsne_colors
from riga.viz.tsne import TSNE_POINTS, render_tsne_pair


# ---- Figures (for notebooks) ------------------------------------------------------------
def show_before_after(result, gt_transform=None, size=DEFAULT_SIZE, dpi: int = DEFAULT_DPI, views=None,
                      max_points: int | None = MAX_POINTS, seed: int = 0):
    """Before / after alignment by the estimated transform (Figure)."""
    return render_pair(result.source.points, result.target.points, result.transformation, views=views, size=size,
                       dpi=dpi, max_points=max_points, seed=seed, title=result_title(result, gt_transform))


def show_correspondences(result, gt_transform=None, threshold: float | None = None, size=DEFAULT_SIZE,
                         dpi: int = DEFAULT_DPI, view="top", max_lines: int | None = MAX_LINES,
                         max_points: int | None = MAX_POINTS, seed: int = 0):
    """Correspondences, inliers green / outliers red (Figure).

    With ``gt_transform`` the matches are judged by the ground truth at ``threshold``
    (default: the preset's inlier threshold) and the source is placed by it; otherwise by
    ``result.inliers`` and the estimate.
    """
    thr = inlier_threshold(result, threshold)
    place = result.transformation if gt_transform is None else as_transform(gt_transform, "ground-truth transform")
    return render_correspondences(result.source.points, result.target.points, result.source_points,
                                  result.target_points, inliers=result.inliers, gt_transform=gt_transform,
                                  threshold=thr, transform=place, view=view, size=size, dpi=dpi,
                                  max_lines=max_lines, max_points=max_points, seed=seed,
                                  title=f"correspondences (threshold {thr:g})")


def show_tsne(result, gt_transform=None, size=DEFAULT_SIZE, dpi: int = DEFAULT_DPI, views=("top",), seed: int = 0,
              tsne_points: int = TSNE_POINTS, which: str = "point_desc", colors=None):
    """Both clouds coloured by a joint t-SNE of their point descriptors (Figure).

    The source is shown aligned by ``gt_transform`` if given, else by the estimate.
    ``colors``: precomputed ``(rgb_src, rgb_tgt)`` to skip the t-SNE.
    """
    if colors is None:
        sp, tp, cs, ct = result_tsne_colors(result, seed, tsne_points, which)
    else:
        if result.source_descriptors is None or result.target_descriptors is None:
            raise InputError("the result carries no descriptors: register with keep_descriptors=True")
        sp = result.source.points[result.source_descriptors.point_rows]
        tp = result.target.points[result.target_descriptors.point_rows]
        cs, ct = colors
    T = result.transformation if gt_transform is None else gt_transform
    return render_tsne_pair(sp, tp, cs, ct, transform=T, views=views, size=size, dpi=dpi, seed=seed)


def _fig_path(out_dir, prefix: str, name: str) -> Path:
    return Path(out_dir) / f"{prefix}{name}.png"


def save_registration_figures(result, out_dir, prefix: str = "", gt_transform=None, dpi: int = DEFAULT_DPI,
                              size=DEFAULT_SIZE, threshold: float | None = None, seed: int = 0,
                              tsne_points: int = TSNE_POINTS, tsne_colors=None) -> dict[str, Path]:
    """Write ``before_after.png``, ``correspondences.png`` and (with descriptors) ``tsne.png``.

    Args:
        result: a :class:`~riga.pipeline.RegistrationResult`.
        out_dir: folder (created).
        prefix: prepended to each file name.
        gt_transform: (4, 4) ground truth; judges the correspondences and places the
            source in the correspondence and t-SNE pictures.
        size: (width, height) pixels or ``"WxH"``; dpi scales text and markers.
        tsne_points: size of the embedded t-SNE subset (t-SNE dominates the run time).
        tsne_colors: precomputed ``(rgb_src, rgb_tgt)`` (skips the t-SNE).
    Returns:
        {"before_after": path, "correspondences": path[, "tsne": path]}.
    """
    size = parse_size(size)
    out: dict[str, Path] = {}
    figs = [("before_after", lambda: show_before_after(result, gt_transform, size, dpi, seed=seed)),
            ("correspondences", lambda: show_correspondences(result, gt_transform, threshold, size, dpi, seed=seed))]
    if result.source_descriptors is not None and result.target_descriptors is not None:
        figs.append(("tsne", lambda: show_tsne(result, gt_transform, size, dpi, seed=seed, tsne_points=tsne_points,
                                                    colors=tsne_colors)))
    for name, make in figs:
        out[name] = save_figure(make(), _fig_path(out_dir, prefix, name))
    return out


def save_pair_figures(src_cloud, tgt_cloud, transform, out_dir, prefix: str = "", dpi: int = DEFAULT_DPI,
                      size=DEFAULT_SIZE, seed: int = 0) -> dict[str, Path]:
    """``before_after.png`` for two clouds and a (4, 4) source -> target transform."""
    T = as_transform(transform)
    fig = render_pair(as_points(src_cloud, "source"), as_points(tgt_cloud, "target"), T, size=parse_size(size),
                      dpi=dpi, seed=seed, title="source moved by the given transform")
    return {"before_after": save_figure(fig, _fig_path(out_dir, prefix, "before_after"))}
