"""``riga visualize``: PNGs and/or an HTML page of two clouds and a transform, or of a
registration it runs first (:func:`run_visualize`; flags in :func:`add_visualize_arguments`)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from riga.errors import InputError
from riga.viz.render import DEFAULT_SIZE, as_transform, parse_size
from riga.viz.report import save_pair_figures, save_registration_figures
from riga.viz.summary import result_tsne_colors
from riga.viz.tsne import TSNE_POINTS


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
        from riga.pipeline import register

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
