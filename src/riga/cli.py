"""The ``riga`` command line: register | demo | evaluate | benchmark | train | batch | map | visualize.

Exit codes: 0 success, 2 bad input (one line on stderr naming the problem, no
traceback), 1 for anything else (a bug: please report it with its traceback);
``riga batch`` and ``riga map`` exit 3 when some pairs failed (the rest are done).
"""

from __future__ import annotations

import os
import signal
import sys


def _interrupted_early(signum, frame):  # Ctrl-C before the command runs: nothing to clean up
    os.write(2, b"riga: interrupted\n")
    os._exit(130)


if __name__ == "__main__" or os.path.basename(sys.argv[0] if sys.argv else "") == "riga":
    signal.signal(signal.SIGINT, _interrupted_early)  # before the imports below (python -m / the script)

import argparse
import importlib
import json
import threading
import warnings
from pathlib import Path

from riga.errors import RigaError

LARGE_CLOUD = 100_000  # points; above this `riga register` reports its stages as it goes

# subcommands whose arguments and runner live beside the code they drive
_PLUGINS = {
    "evaluate": ("riga.evaluation.evaluate", "add_evaluate_arguments", "run_evaluate",
                 "score per-scene est.log files against a 3DMatch benchmark folder"),
    "benchmark": ("riga.evaluation.benchmark", "add_benchmark_arguments", "run_benchmark",
                  "the paper's tables on the data here, side by side with baselines"),
    "train": ("riga.training.command", "add_train_arguments", "run_train",
              "train RIGA (checkpoints, --resume, torchrun for several processes)"),
    "batch": ("riga.batch.run", "add_batch_arguments", "run_batch",
              "register many pairs (crash-safe results store, est.log per scene, --workers, --ray)"),
    "map": ("riga.mapping.run", "add_map_arguments", "run_map",
            "a scene map from many scans: pairwise edges + Open3D pose graph with line processes"),
    "visualize": ("riga.viz.command", "add_visualize_arguments", "run_visualize",
                  "PNG pictures (--out) or a 3-D HTML page (--html) of a pair: before/after, "
                  "correspondences, t-SNE"),
}


def _add_common_model_args(p: argparse.ArgumentParser) -> None:
    from riga.config import available_presets

    p.add_argument("--preset", default="indoor",
                   help=f"one of {', '.join(available_presets())}, or a YAML config path (default: indoor)")
    p.add_argument("--weights", default="default",
                   help="a .safetensors file; 'default' = the weights shipped for the preset; 'none' = untrained")
    p.add_argument("--voxel-size", type=float, default=None, metavar="M",
                   help="voxel size in the clouds' units; 0 disables downsampling (default: the preset's)")
    p.add_argument("--seed", type=int, default=0)


def build_parser() -> argparse.ArgumentParser:
    from riga.registration.estimators import ESTIMATORS

    estimators = tuple(sorted(ESTIMATORS))
    parser = argparse.ArgumentParser(prog="riga", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=_version())
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    r = sub.add_parser("register", help="register SOURCE into TARGET and print the 4x4 transform")
    r.add_argument("source", metavar="SOURCE")
    r.add_argument("target", metavar="TARGET")
    _add_common_model_args(r)
    r.add_argument("--estimator", choices=estimators, default=None,
                   help="pose estimator (default: the preset's)")
    r.add_argument("--icp", action=argparse.BooleanOptionalAction, default=None,
                   help="refine with point-to-plane ICP (default: the preset's; indoor and outdoor do)")
    r.add_argument("--restarts", type=int, default=None, metavar="R",
                   help="register R times, each with its own node sampling, and keep the result with most "
                        "inliers (about R times slower; default: the preset's, 1)")
    r.add_argument("--source-sensor", nargs=3, type=float, metavar=("X", "Y", "Z"),
                   help="sensor position in the source's frame (default: its origin)")
    r.add_argument("--target-sensor", nargs=3, type=float, metavar=("X", "Y", "Z"))
    r.add_argument("--use-file-normals", action="store_true", help="use normals stored in the files")
    r.add_argument("--out-transform", metavar="FILE", help="write the 4x4 as text (np.savetxt)")
    r.add_argument("--out-aligned", metavar="FILE", help="write the aligned source (.ply .pcd .xyz .npy)")
    r.add_argument("--save-descriptors", metavar="FILE.npz", help="write node and point descriptors")
    r.add_argument("--json", action="store_true", help="print a JSON object instead of the matrix")
    r.add_argument("--quiet", action="store_true", help="no warnings")

    d = sub.add_parser("demo", help="register a built-in pair under a large random rotation")
    d.add_argument("--preset", default="indoor", choices=("indoor", "object"))
    d.add_argument("--weights", default="default")
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--estimator", choices=estimators, default=None)
    d.add_argument("--json", action="store_true")
    d.add_argument("--quiet", action="store_true")

    for name, (module, add, _run, help_text) in _PLUGINS.items():
        sp = sub.add_parser(name, help=help_text)
        sp.set_defaults(_plugin=name)
        try:
            getattr(importlib.import_module(module), add)(sp)
        except ImportError:  # part not installed in this build
            sp.add_argument("rest", nargs=argparse.REMAINDER)
    return parser


def _version() -> str:
    from riga import __version__

    return f"riga {__version__}"


def cmd_register(args) -> int:
    import numpy as np

    from riga import validate
    from riga.atomic import atomic_path
    from riga.geometry.io import load_cloud, save_cloud
    from riga.model.weights import parse_weights
    from riga.pipeline import register

    validate.stdout("the transform")
    validate.seed(args.seed, "--seed")
    for name, path in (("--out-transform", args.out_transform), ("--out-aligned", args.out_aligned),
                       ("--save-descriptors", args.save_descriptors)):
        validate.output_file(path, name)
    src = load_cloud(args.source, use_file_normals=args.use_file_normals, name="source")
    tgt = load_cloud(args.target, use_file_normals=args.use_file_normals, name="target")
    if args.out_aligned:
        from riga.geometry.io import SAVE_EXTENSIONS

        if Path(args.out_aligned).suffix.lower() not in SAVE_EXTENSIONS:
            raise RigaError(f"--out-aligned: unsupported extension {Path(args.out_aligned).suffix!r}; "
                            f"use one of {', '.join(SAVE_EXTENSIONS)}")
    large = max(len(src), len(tgt)) > LARGE_CLOUD
    progress = (lambda msg: print(f"riga: {msg}", file=sys.stderr, flush=True)) if large and not args.quiet else None
    result = register(
        src, tgt, preset=args.preset, progress=progress, weights=parse_weights(args.weights), estimator=args.estimator,
        icp=args.icp, voxel_size=args.voxel_size, seed=args.seed, restarts=args.restarts,
        source_sensor=args.source_sensor, target_sensor=args.target_sensor,
        use_file_normals=args.use_file_normals, keep_descriptors=bool(args.save_descriptors),
    )
    T = result.transformation
    if args.out_transform:
        with atomic_path(args.out_transform) as tmp:
            np.savetxt(tmp, T, fmt="%.10f")
    if args.out_aligned:
        save_cloud(args.out_aligned, src.transformed(T))
    if args.save_descriptors:
        _save_descriptors(args.save_descriptors, result)
    if args.json:
        print(json.dumps(result.to_json(), indent=2))
    else:
        for row in T:
            print(" ".join(f"{v: .8f}" for v in row))
        if not args.quiet:
            status = "ok" if result.success else "LOW CONFIDENCE: do not trust this transform"
            print(f"# {result.num_inliers}/{result.num_correspondences} inlier correspondences, "
                  f"fitness {result.fitness:.3f}: {status}; description {result.timings.description_s:.2f} s, "
                  f"registration {result.timings.registration_s:.2f} s", file=sys.stderr)
    return 0


def _save_descriptors(path: str, result) -> None:
    import numpy as np

    out = {}
    for prefix, d in (("src", result.source_descriptors), ("tgt", result.target_descriptors)):
        out[f"{prefix}_node_indices"] = d.node_rows
        out[f"{prefix}_node_local"] = d.node_local.astype(np.float32)
        if d.node_structural is not None:
            out[f"{prefix}_node_structural"] = d.node_structural.astype(np.float32)
        out[f"{prefix}_node_final"] = d.node_final.astype(np.float32)
        out[f"{prefix}_point_indices"] = d.point_rows
        out[f"{prefix}_point_desc"] = d.point_desc.astype(np.float32)
        out[f"{prefix}_point_desc_proj"] = d.point_desc_proj.astype(np.float32)
    out["transformation"] = result.transformation
    out["correspondences"] = result.correspondences
    from riga.atomic import atomic_open

    with atomic_open(path, "wb") as fh:  # a handle: np.savez would append .npz to other names
        np.savez(fh, **out)


def cmd_demo(args) -> int:
    from riga.demo import run_demo
    from riga.model.weights import parse_weights

    report = run_demo(preset=args.preset, weights=parse_weights(args.weights), seed=args.seed,
                      estimator=args.estimator)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(report["text"])
    return 0


def _configure_warnings(quiet: bool) -> None:
    if quiet:
        warnings.simplefilter("ignore")
        return

    def show(message, category, filename, lineno, file=None, line=None):
        print(f"riga: warning: {message}", file=sys.stderr)

    warnings.showwarning = show


def main(argv: list[str] | None = None) -> int:
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.getsignal(signal.SIGINT) if main_thread else None
    if main_thread:  # while the parser imports torch, Open3D...: exit 130 at once, one line
        signal.signal(signal.SIGINT, _interrupted_early)
    try:
        return _main(argv, main_thread)
    except KeyboardInterrupt:
        print("riga: interrupted", file=sys.stderr)
        return 130
    finally:
        if main_thread and previous is not None:
            signal.signal(signal.SIGINT, previous if previous is not _interrupted_early else signal.default_int_handler)


def _main(argv: list[str] | None, main_thread: bool) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    _configure_warnings(getattr(args, "quiet", False))
    try:
        import torch

        if main_thread:  # the command runs: Ctrl-C is a KeyboardInterrupt it may handle (train checkpoints)
            signal.signal(signal.SIGINT, signal.default_int_handler)

        torch.set_num_threads(int(os.environ.get("RIGA_THREADS", torch.get_num_threads())))
        if getattr(args, "_plugin", None):
            module, _add, run, _help = _PLUGINS[args._plugin]
            try:
                runner = getattr(importlib.import_module(module), run)
            except ImportError as e:
                raise RigaError(f"'riga {args._plugin}' is not available in this build ({e})") from e
            code = int(runner(args) or 0)
        else:
            code = {"register": cmd_register, "demo": cmd_demo}[args.command](args)
        if sys.stdout is not None:
            sys.stdout.flush()  # a full device or closed pipe fails here, not silently at exit
        return code
    except RigaError as e:
        print(f"riga: error: {_one_line(e)}", file=sys.stderr)
        return 2
    except OSError as e:
        if getattr(e, "filename", None) is None and e.errno is not None:  # stdout / stderr themselves
            _quiet_stdout()
            print(f"riga: error: could not write the output: {e.strerror or e}", file=sys.stderr)
            return 2
        raise
    except KeyboardInterrupt:
        print("riga: interrupted", file=sys.stderr)
        return 130


def _one_line(e: BaseException) -> str:
    text = " ".join(str(e).split())
    return text or type(e).__name__


def _quiet_stdout() -> None:
    """After a failed write to stdout, point it at /dev/null so the exit flush cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass


if __name__ == "__main__":
    sys.exit(main())
