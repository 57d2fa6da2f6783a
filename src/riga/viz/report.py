"""Figures of a registration, from Python (notebooks) and for ``riga visualize``.

From Python::

    result = riga.register(src, tgt, keep_descriptors=True)
    paths = save_registration_figures(result, "figs/", gt_transform=T_gt)
    fig = show_before_after(result)        # a matplotlib Figure, displays in Jupyter

``save_registration_figures`` writes ``before_after.png``, ``correspondences.png`` and,
when the result carries descriptors, ``tsne.png``. ``save_pair_figures`` writes
``before_after.png`` for two clouds and a transform only.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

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
from riga.viz.tsne import TSNE_POINTS, render_tsne_pair, tsne_colors

def _threshold(result, threshold: float | None) -> float:
    """The inlier threshold to colour by: the caller's, else the one the result was scored with
    (``info["inlier_threshold"]``), else its preset's, else the indoor preset's."""
    from riga.errors import RigaError
    from riga.model.config import RigaConfig

    if threshold is not None:
        return float(threshold)
    if "inlier_threshold" in result.info:
        return float(result.info["inlier_threshold"])
    try:
        return float(RigaConfig.preset(result.info.get("config", "indoor")).estimator.inlier_threshold)
    except RigaError:  # a custom config's name is no preset
        return float(RigaConfig.preset("indoor").estimator.inlier_threshold)


def _title(result, gt_transform) -> str:
    parts = [f"{result.estimator}", f"{result.num_inliers}/{result.num_correspondences} inliers",
             f"fitness {result.fitness:.2f}", "success" if result.success else "NOT successful"]
    if gt_transform is not None:
        from riga.geometry.se3 import rotation_angle

        T = as_transform(gt_transform, "ground-truth transform")
        D = np.linalg.inv(T) @ result.transformation
        parts.append(f"vs ground truth: RRE {np.rad2deg(rotation_angle(D[:3, :3])):.2f} deg, "
                     f"RTE {np.linalg.norm(result.transformation[:3, 3] - T[:3, 3]):.3f}")
    return " · ".join(parts)


# ---- Figures (for notebooks) ------------------------------------------------------------
def show_before_after(result, gt_transform=None, size=DEFAULT_SIZE, dpi: int = DEFAULT_DPI, views=None,
                      max_points: int | None = MAX_POINTS, seed: int = 0):
    """Before / after alignment by the estimated transform (Figure)."""
    return render_pair(result.source.points, result.target.points, result.transformation, views=views, size=size,
                       dpi=dpi, max_points=max_points, seed=seed, title=_title(result, gt_transform))


def show_correspondences(result, gt_transform=None, threshold: float | None = None, size=DEFAULT_SIZE,
                         dpi: int = DEFAULT_DPI, view="top", max_lines: int | None = MAX_LINES,
                         max_points: int | None = MAX_POINTS, seed: int = 0):
    """Correspondences, inliers green / outliers red (Figure).

    With ``gt_transform`` the matches are judged by the ground truth at ``threshold``
    (default: the preset's inlier threshold) and the source is placed by it; otherwise by
    ``result.inliers`` and the estimate.
    """
    thr = _threshold(result, threshold)
    place = result.transformation if gt_transform is None else as_transform(gt_transform, "ground-truth transform")
    return render_correspondences(result.source.points, result.target.points, result.source_points,
                                  result.target_points, inliers=result.inliers, gt_transform=gt_transform,
                                  threshold=thr, transform=place, view=view, size=size, dpi=dpi,
                                  max_lines=max_lines, max_points=max_points, seed=seed,
                                  title=f"correspondences (threshold {thr:g})")


def result_tsne_colors(result, seed: int = 0, max_points: int = TSNE_POINTS, which: str = "point_desc"):
    """(src_points, tgt_points, rgb_src, rgb_tgt) of the described points of ``result``."""
    sd, td = result.source_descriptors, result.target_descriptors
    if sd is None or td is None:
        raise InputError("the result carries no descriptors: register with keep_descriptors=True")
    if which not in ("point_desc", "point_desc_proj"):
        raise InputError(f"which must be point_desc or point_desc_proj, got {which!r}")
    rgb_s, rgb_t = tsne_colors(getattr(sd, which), getattr(td, which), seed=seed, max_points=max_points)
    return result.source.points[sd.point_rows], result.target.points[td.point_rows], rgb_s, rgb_t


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
        result: a :class:`~riga.registration.pipeline.RegistrationResult`.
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


# ---- command line glue ------------------------------------------------------------------
def load_transform(path) -> np.ndarray:
    """A 4x4 transform from a text file (``np.savetxt``) or JSON (``{"transformation": ...}``)."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"transform file {p} does not exist")
    try:
        text = p.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read transform file {p}: {exc}") from None
    if p.suffix.lower() == ".json" or text.lstrip().startswith(("{", "[")):
        try:
            obj = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputError(f"transform file {p} is not valid JSON: {exc}") from None
        if isinstance(obj, dict):
            if "transformation" not in obj:
                raise InputError(f"transform file {p}: JSON has no key 'transformation' (keys: {sorted(obj)[:8]})")
            obj = obj["transformation"]
        T = obj
    else:
        import warnings

        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                T = np.loadtxt(p, dtype=np.float64, ndmin=2)
        except ValueError as exc:
            raise InputError(f"transform file {p} is not a 4x4 table of numbers: {exc}") from None
    return as_transform(T, f"transform in {p}")


def _size_arg(text: str) -> tuple[int, int]:
    try:
        return parse_size(text)
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_visualize_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Arguments of ``riga visualize`` (used by riga.cli)."""
    parser.add_argument("source", metavar="SOURCE", help="source cloud file")
    parser.add_argument("target", metavar="TARGET", help="target cloud file")
    how = parser.add_mutually_exclusive_group(required=True)
    how.add_argument("--transform", metavar="FILE",
                     help="4x4 source->target transform: text (np.savetxt) or JSON with key 'transformation'")
    how.add_argument("--register", action="store_true",
                     help="register the pair with RIGA first (adds correspondences.png and tsne.png)")
    parser.add_argument("--preset", default="indoor", help="configuration preset for --register (default indoor)")
    parser.add_argument("--weights", default="default",
                        help="weights for --register: 'default', 'none' (untrained) or a .safetensors path")
    parser.add_argument("--voxel-size", type=float, default=None, help="override the preset's voxel size")
    parser.add_argument("--seed", type=int, default=0, help="seed of registration, subsampling and t-SNE")
    parser.add_argument("--source-sensor", type=float, nargs=3, metavar=("X", "Y", "Z"), default=None)
    parser.add_argument("--target-sensor", type=float, nargs=3, metavar=("X", "Y", "Z"), default=None)
    parser.add_argument("--gt", metavar="FILE", default=None,
                        help="ground-truth transform (as --transform): judges the correspondences (--register) "
                             "and adds RRE/RTE to the titles")
    parser.add_argument("--tsne-points", type=int, default=TSNE_POINTS,
                        help=f"descriptors embedded by t-SNE, the rest coloured by nearest neighbour "
                             f"(default {TSNE_POINTS}; t-SNE dominates the run time)")
    parser.add_argument("--out", metavar="DIR", help="output folder for the PNGs")
    parser.add_argument("--html", metavar="FILE.html",
                        help="write one self-contained, offline HTML page to turn the pair around in 3-D "
                             "(before/after/t-SNE, correspondences); --out and/or --html is required")
    parser.add_argument("--view-points", type=int, default=None, metavar="N",
                        help="HTML view: voxel-subsample each cloud to at most N points (default 30000)")
    parser.add_argument("--size", type=_size_arg, default=DEFAULT_SIZE, metavar="WxH",
                        help=f"image size in pixels (default {DEFAULT_SIZE[0]}x{DEFAULT_SIZE[1]})")
    return parser


def run_visualize(args: argparse.Namespace) -> int:
    """``riga visualize``: write the PNGs and/or the HTML page and print their paths, one per line."""
    from riga import validate
    from riga.geometry.io import load_cloud

    html_out = getattr(args, "html", None)
    if args.out is None and html_out is None:
        raise InputError("give --out DIR (PNGs) and/or --html FILE.html")
    if args.out is not None:
        validate.output_dir(args.out, "--out")
    validate.seed(args.seed, "--seed")
    validate.integer(args.tsne_points, "--tsne-points", minimum=1)
    validate.real(args.voxel_size, "--voxel-size", minimum=0.0, allow_none=True)
    if html_out is not None:
        from riga.viz.html import VIEW_POINTS, _check_html_path

        _check_html_path(html_out)  # before the (slow) registration
        view_points = VIEW_POINTS if args.view_points is None else args.view_points
        if view_points < 1:
            raise InputError(f"--view-points must be at least 1, got {view_points}")
    size = parse_size(args.size)
    paths: dict[str, Path] = {}
    if args.transform is not None:
        T = load_transform(args.transform)
        src = load_cloud(args.source, name="source")
        tgt = load_cloud(args.target, name="target")
        if args.out is not None:
            paths = save_pair_figures(src, tgt, T, Path(args.out), size=size, seed=args.seed)
        if html_out is not None:
            from riga.viz.html import save_pair_html

            gt = None if args.gt is None else load_transform(args.gt)
            paths["html"] = save_pair_html(src, tgt, T, html_out, gt_transform=gt, max_points=view_points)
    else:
        from riga.model.weights import parse_weights
        from riga.registration.pipeline import register

        gt = None if args.gt is None else load_transform(args.gt)
        weights = parse_weights(args.weights)
        result = register(args.source, args.target, preset=args.preset, weights=weights, voxel_size=args.voxel_size,
                          seed=args.seed, source_sensor=args.source_sensor, target_sensor=args.target_sensor,
                          keep_descriptors=True)
        colors = None
        if html_out is not None:
            from riga.viz.html import save_html

            colors = result_tsne_colors(result, args.seed, args.tsne_points)[2:]  # one t-SNE for PNG and HTML
            save_html(result, html_out, gt_transform=gt, max_points=view_points, colors=colors, seed=args.seed)
        if args.out is not None:
            paths = save_registration_figures(result, Path(args.out), gt_transform=gt, size=size, seed=args.seed,
                                              tsne_points=args.tsne_points, tsne_colors=colors)
        if html_out is not None:
            paths["html"] = Path(html_out)
    for p in paths.values():
        print(p, file=sys.stdout)
    return 0
