"""The flags of ``riga visualize`` (standard library only; tests/test_cli_fast.py holds the
defaults equal to riga.viz.render.DEFAULT_SIZE, riga.viz.tsne.TSNE_POINTS and riga.viz.html.VIEW_POINTS)."""

from __future__ import annotations

import argparse

from riga.argtypes import MAX_COORDINATE, bounds, coordinate, count, real, seed

DEFAULT_SIZE = (1600, 800)
TSNE_POINTS = 3000
VIEW_POINTS = 30_000
MAX_TSNE_POINTS = 100_000  # Barnes-Hut t-SNE of 1e5 points already takes many minutes
MAX_VIEW_POINTS = 10_000_000


def size_arg(text: str) -> tuple[int, int]:
    """``WxH`` in pixels, each side in [16, 20000] (as riga.viz.render.parse_size)."""
    parts = text.lower().replace("×", "x").split("x")
    try:
        if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
            raise ValueError
        w, h = (int(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must look like 1600x800, got {text!r}") from None
    if not (16 <= w <= 20000 and 16 <= h <= 20000):
        raise argparse.ArgumentTypeError(f"image size {w}x{h} out of range (16..20000 pixels per side)")
    return w, h


def add_visualize_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Arguments of ``riga visualize``."""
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
    parser.add_argument("--voxel-size", type=real(0.0, 1e4), default=None,
                        help="override the preset's voxel size, in [0, 1e4]")
    parser.add_argument("--seed", type=seed, default=0,
                        help="seed of registration, subsampling and t-SNE, in [0, 2**32)")
    parser.add_argument("--source-sensor", type=coordinate, nargs=3, metavar=("X", "Y", "Z"), default=None,
                        help=f"each in [-{MAX_COORDINATE:g}, {MAX_COORDINATE:g}]")
    parser.add_argument("--target-sensor", type=coordinate, nargs=3, metavar=("X", "Y", "Z"), default=None,
                        help=f"each in [-{MAX_COORDINATE:g}, {MAX_COORDINATE:g}]")
    parser.add_argument("--gt", metavar="FILE", default=None,
                        help="ground-truth transform (as --transform): judges the correspondences (--register) "
                             "and adds RRE/RTE to the titles")
    parser.add_argument("--tsne-points", type=count(1, MAX_TSNE_POINTS), default=TSNE_POINTS,
                        help=f"descriptors embedded by t-SNE, in {bounds(1, MAX_TSNE_POINTS)}, the rest coloured "
                             f"by nearest neighbour (default {TSNE_POINTS}; t-SNE dominates the run time)")
    parser.add_argument("--out", metavar="DIR", help="output folder for the PNGs")
    parser.add_argument("--html", metavar="FILE.html",
                        help="write one self-contained, offline HTML page to turn the pair around in 3-D "
                             "(before/after/t-SNE, correspondences); --out and/or --html is required")
    parser.add_argument("--view-points", type=count(1, MAX_VIEW_POINTS), default=None, metavar="N",
                        help=f"HTML view: voxel-subsample each cloud to at most N points, N in "
                             f"{bounds(1, MAX_VIEW_POINTS)} (default {VIEW_POINTS})")
    parser.add_argument("--size", type=size_arg, default=DEFAULT_SIZE, metavar="WxH",
                        help=f"image size in pixels (default {DEFAULT_SIZE[0]}x{DEFAULT_SIZE[1]})")
    return parser
