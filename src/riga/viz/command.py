"""``riga visualize``: PNGs and/or an HTML page of two clouds and a transform, or of a
registration it runs first (:func:`run_visualize`; flags in :func:`add_visualize_arguments`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from riga.errors import InputError
from riga.viz.options import add_visualize_arguments  # noqa: F401 (re-exported)
from riga.viz.render import as_transform, parse_size
from riga.viz.report import save_pair_figures, save_registration_figures
from riga.viz.summary import result_tsne_colors


def load_transform(path) -> np.ndarray:
    """A 4x4 transform from a text file (``np.savetxt``) or JSON (``{"transformation": ...}``)."""
    from riga.validate import structured_file

    p = Path(path)
    if not p.is_file():
        raise InputError(f"transform file {p} does not exist")
    try:
        raw = p.read_bytes()
        text = raw.decode("utf-8")
    except OSError as exc:
        raise InputError(f"cannot read transform file {p}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise InputError(f"transform file {p} is not UTF-8 text (byte {exc.start})") from None
    if p.suffix.lower() == ".json" or text.lstrip("\ufeff \t\r\n").startswith(("{", "[")):
        obj = structured_file(p, "transform file", "json")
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


def run_visualize(args: argparse.Namespace) -> int:
    """``riga visualize``: write the PNGs and/or the HTML page and print their paths, one per line."""
    from riga import validate
    from riga.geometry.io import load_cloud

    from riga.atomic import atomic_path, make_dirs

    html_out = getattr(args, "html", None)
    if args.out is None and html_out is None:
        raise InputError("give --out DIR (PNGs) and/or --html FILE.html")
    if args.out is not None:  # every output checked before the (slow) registration
        validate.output_dir(args.out, "--out")
    validate.seed(args.seed, "--seed")
    validate.integer(args.tsne_points, "--tsne-points", minimum=1)
    validate.real(args.voxel_size, "--voxel-size", minimum=0.0, allow_none=True)
    if html_out is not None:
        from riga.viz.html import VIEW_POINTS, _check_html_path

        _check_html_path(html_out)
        validate.output_file(html_out, "--html")
        view_points = VIEW_POINTS if args.view_points is None else args.view_points
        if view_points < 1:
            raise InputError(f"--view-points must be at least 1, got {view_points}")
    if args.register:
        validate.preset(args.preset)
    size = parse_size(args.size)
    if args.out is not None:
        make_dirs(args.out)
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
            with atomic_path(html_out, keep_name=True) as tmp:  # staged with the PNGs: all or none
                save_pair_html(src, tgt, T, tmp, gt_transform=gt, max_points=view_points)
            paths["html"] = Path(html_out)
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
            with atomic_path(html_out, keep_name=True) as tmp:
                save_html(result, tmp, gt_transform=gt, max_points=view_points, colors=colors, seed=args.seed)
        if args.out is not None:
            paths = save_registration_figures(result, Path(args.out), gt_transform=gt, size=size, seed=args.seed,
                                              tsne_points=args.tsne_points, tsne_colors=colors)
        if html_out is not None:
            paths["html"] = Path(html_out)
    for p in paths.values():
        print(p, file=sys.stdout)
    return 0
