"""The ``riga`` command line: register | demo | evaluate | benchmark | train | batch | map | visualize.

Exit codes: 0 success, 2 bad input (one line on stderr naming the problem, no
traceback), 1 for anything else (a bug: please report it with its traceback);
``riga batch`` and ``riga map`` exit 3 when some pairs failed (the rest are done);
128 + n when stopped by signal n (SIGINT 130, SIGHUP 129, SIGTERM 143).
"""

from __future__ import annotations

import os
import signal
import sys


def _interrupted_early(signum, frame):  # a signal before the command runs: nothing to clean up
    name = "interrupted" if signum == signal.SIGINT else f"stopped by {signal.Signals(signum).name}"
    os.write(2, f"riga: {name}\n".encode())
    os._exit(128 + signum)


if __name__ == "__main__" or os.path.basename(sys.argv[0] if sys.argv else "") == "riga":
    for _s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):  # before the imports below
        if signal.getsignal(_s) is not signal.SIG_IGN:  # nohup, a background job: stays ignored
            signal.signal(_s, _interrupted_early)

import argparse
import importlib
import json
import threading
import warnings
from pathlib import Path

from riga.argtypes import ESTIMATOR_NAMES, MAX_COORDINATE, MAX_RESTARTS, bounds, coordinate, count, preset_names, real, seed
from riga.errors import RigaError, RunFailed

LARGE_CLOUD = 100_000  # points; above this `riga register` reports its stages as it goes
MAX_VOXEL = 1e4

# subcommands whose options (a module that imports no torch) and runner live beside the code they drive:
# name -> (options module, add-arguments function, runner module, runner, help)
_PLUGINS = {
    "evaluate": ("riga.evaluation.options", "add_evaluate_arguments", "riga.evaluation.evaluate", "run_evaluate",
                 "score per-scene est.log files against a 3DMatch benchmark folder"),
    "benchmark": ("riga.evaluation.options", "add_benchmark_arguments", "riga.evaluation.benchmark", "run_benchmark",
                  "the paper's tables on the data here, side by side with baselines"),
    "train": ("riga.training.command", "add_train_arguments", "riga.training.command", "run_train",
              "train RIGA (checkpoints, --resume, torchrun for several processes)"),
    "batch": ("riga.batch.options", "add_batch_arguments", "riga.batch.run", "run_batch",
              "register many pairs (crash-safe results store, est.log per scene, --workers, --ray)"),
    "map": ("riga.mapping.options", "add_map_arguments", "riga.mapping.run", "run_map",
            "a scene map from many scans: pairwise edges + Open3D pose graph with line processes"),
    "visualize": ("riga.viz.options", "add_visualize_arguments", "riga.viz.command", "run_visualize",
                  "PNG pictures (--out) or a 3-D HTML page (--html) of a pair: before/after, "
                  "correspondences, t-SNE"),
}
_BUILT_IN = {"register": "register SOURCE into TARGET and print the 4x4 transform",
             "demo": "register a built-in pair under a large random rotation"}
COMMANDS = (*_BUILT_IN, *_PLUGINS)
_TRANSACTIONAL = set(COMMANDS) - {"train"}  # train writes checkpoints as it goes, by design


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors: ``riga: error: ...`` and exit code 2, like every other refusal."""

    def error(self, message: str):
        text = " ".join(message.split())
        if text.startswith("argument "):  # "argument --seed: must be ..." -> "--seed must be ..."
            name, _, rest = text[len("argument "):].partition(": ")
            text = f"{name.split('/')[-1]} {rest}" if rest.startswith("must") else f"{name}: {rest}"
        prog = self.prog if self.prog != "riga" or not getattr(self, "command", None) else f"riga {self.command}"
        self.exit(2, f"riga: error: {text} (see '{prog} --help')\n")


def _model_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--preset", default="indoor",
                   help=f"one of {', '.join(preset_names())}, or a YAML config path (default: indoor)")
    p.add_argument("--weights", default="default",
                   help="a .safetensors file; 'default' = the weights shipped for the preset; 'none' = untrained")
    p.add_argument("--voxel-size", type=real(0.0, MAX_VOXEL), default=None, metavar="M",
                   help=f"voxel size in the clouds' units, in {bounds(0.0, MAX_VOXEL)}; 0 disables downsampling "
                        "(default: the preset's)")
    p.add_argument("--seed", type=seed, default=0, help="in [0, 2**32) (default 0)")


def _add_register_arguments(r: argparse.ArgumentParser) -> None:
    r.add_argument("source", metavar="SOURCE")
    r.add_argument("target", metavar="TARGET")
    _model_args(r)
    r.add_argument("--estimator", choices=ESTIMATOR_NAMES, default=None, help="pose estimator (default: the preset's)")
    r.add_argument("--icp", action=argparse.BooleanOptionalAction, default=None,
                   help="refine with point-to-plane ICP (default: the preset's; indoor and outdoor do)")
    r.add_argument("--restarts", type=count(1, MAX_RESTARTS), default=None, metavar="R",
                   help=f"register R times, R in {bounds(1, MAX_RESTARTS)}, each with its own node sampling, and keep "
                        "the result with most inliers (about R times slower; default: the preset's, 1)")
    r.add_argument("--source-sensor", nargs=3, type=coordinate, metavar=("X", "Y", "Z"),
                   help=f"sensor position in the source's frame, each in [-{MAX_COORDINATE:g}, {MAX_COORDINATE:g}] "
                        "(default: its origin)")
    r.add_argument("--target-sensor", nargs=3, type=coordinate, metavar=("X", "Y", "Z"),
                   help="sensor position in the target's frame, in the same range (default: its origin)")
    r.add_argument("--use-file-normals", action="store_true", help="use normals stored in the files")
    r.add_argument("--out-transform", metavar="FILE", help="write the 4x4 as text (np.savetxt)")
    r.add_argument("--out-aligned", metavar="FILE", help="write the aligned source (.ply .pcd .xyz .npy)")
    r.add_argument("--save-descriptors", metavar="FILE.npz", help="write node and point descriptors")
    r.add_argument("--json", action="store_true", help="print a JSON object instead of the matrix")
    r.add_argument("--quiet", action="store_true", help="no warnings")


def _add_demo_arguments(d: argparse.ArgumentParser) -> None:
    d.add_argument("--preset", default="indoor", choices=("indoor", "object"))
    d.add_argument("--weights", default="default")
    d.add_argument("--seed", type=seed, default=0, help="in [0, 2**32) (default 0)")
    d.add_argument("--estimator", choices=ESTIMATOR_NAMES, default=None)
    d.add_argument("--json", action="store_true")
    d.add_argument("--quiet", action="store_true")


def _command_in(argv: list[str]) -> str | None:
    """The subcommand argv names (its first word that is not an option), or None."""
    for word in argv:
        if word == "--":
            return None
        if not word.startswith("-"):
            return word if word in COMMANDS else None
    return None


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The parser. With ``argv``, only the subcommand it names gets its options (and its options
    module imported): ``riga --help`` and an argument error then import nothing heavy."""
    wanted = set(COMMANDS) if argv is None else {_command_in(argv)} - {None}
    parser = Parser(prog="riga", description=__doc__.splitlines()[0])
    parser.command = next(iter(wanted)) if len(wanted) == 1 else None
    parser.add_argument("--version", action="version", version=_version())
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    for name, help_text in _BUILT_IN.items():
        sp = sub.add_parser(name, help=help_text)
        if name in wanted:
            (_add_register_arguments if name == "register" else _add_demo_arguments)(sp)
    for name, (module, add, _runner_module, _run, help_text) in _PLUGINS.items():
        sp = sub.add_parser(name, help=help_text)
        sp.set_defaults(_plugin=name)
        if name not in wanted:
            continue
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
    from riga.pipeline import register, resolve_config, scale_fits_preset, survey_voxel

    validate.stdout("the transform")
    outputs = validate.output_files({"--out-transform": args.out_transform, "--out-aligned": args.out_aligned,
                                     "--save-descriptors": args.save_descriptors})
    if args.out_aligned:
        from riga.geometry.io import SAVE_EXTENSIONS

        if Path(args.out_aligned).suffix.lower() not in SAVE_EXTENSIONS:
            raise RigaError(f"--out-aligned: unsupported extension {Path(args.out_aligned).suffix!r}; "
                            f"use one of {', '.join(SAVE_EXTENSIONS)}")
    preset = validate.preset(args.preset)
    cfg = resolve_config(preset, args.voxel_size)[0]
    voxel = cfg.sampling.voxel_size  # survey files are voxelised while they are read
    src = load_cloud(args.source, use_file_normals=args.use_file_normals, name="source",
                     voxel_size=survey_voxel(args.source, voxel))
    tgt = load_cloud(args.target, use_file_normals=args.use_file_normals, name="target",
                     voxel_size=survey_voxel(args.target, voxel))
    scale_fits_preset((src.points, tgt.points), cfg, preset, quiet=args.quiet)
    large = max(len(src), len(tgt)) > LARGE_CLOUD
    progress = (lambda msg: print(f"riga: {msg}", file=sys.stderr, flush=True)) if large and not args.quiet else None
    result = register(
        src, tgt, preset=preset, progress=progress, weights=parse_weights(args.weights), estimator=args.estimator,
        icp=args.icp, voxel_size=args.voxel_size, seed=args.seed, restarts=args.restarts,
        source_sensor=args.source_sensor, target_sensor=args.target_sensor,
        use_file_normals=args.use_file_normals, keep_descriptors=bool(args.save_descriptors),
    )
    T = result.transformation
    if outputs.get("--out-transform"):
        with atomic_path(outputs["--out-transform"]) as tmp:
            np.savetxt(tmp, T, fmt="%.10f")
    if outputs.get("--out-aligned"):
        save_cloud(outputs["--out-aligned"], src.transformed(T))
    if outputs.get("--save-descriptors"):
        _save_descriptors(outputs["--save-descriptors"], result)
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


def _save_descriptors(path, result) -> None:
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
    """Run one command. ``argv`` None (the ``riga`` program itself) ends the process with
    ``os._exit`` once stdout and stderr are flushed: no interpreter teardown runs beside the
    C threads of torch / Open3D, and a late signal finds the policy still installed."""
    from riga import interrupts

    console = argv is None
    words = sys.argv[1:] if console else list(argv)
    main_thread = threading.current_thread() is threading.main_thread()
    saved = {s: signal.getsignal(s) for s in interrupts.SIGNALS} if main_thread else {}
    command = _command_in(words)
    if main_thread:
        interrupts.install_for_train() if command == "train" else interrupts.install()
    try:
        code = _main(words, command)
    except SystemExit as e:  # argparse: --help, --version (0) or a usage error (2, its one line printed)
        code = e.code if isinstance(e.code, int) else (0 if e.code is None else 2)
    except interrupts.Stopped as e:
        print(str(e) or interrupts.message(e.signum), file=sys.stderr)
        code = interrupts.exit_code(e.signum)
    except KeyboardInterrupt:  # riga train: the trainer wrote its checkpoint
        code = interrupts.exit_code(interrupts.requested() or signal.SIGINT)
        print(interrupts.message(interrupts.requested() or signal.SIGINT), file=sys.stderr)
    finally:
        if main_thread and not console:
            for s, h in saved.items():
                signal.signal(s, h if h is not None else signal.SIG_DFL)
            interrupts.clear()
    if console:
        code = _flush_all(code)
        os._exit(code)
    return code


def _flush_all(code: int) -> int:
    for stream in (sys.stdout, sys.stderr):
        try:
            if stream is not None:
                stream.flush()
        except (OSError, ValueError):
            if stream is sys.stdout and code == 0:
                code = 2
    return code


def _main(words: list[str], command: str | None) -> int:
    from riga import atomic, interrupts

    parser = build_parser(words)
    args = parser.parse_args(words)
    _configure_warnings(getattr(args, "quiet", False))
    try:
        _set_threads(args.command)
        if args.command not in _TRANSACTIONAL:
            code = _run(args)
            signum = interrupts.requested()
            if signum is None and code == 130:  # the trainer's own SIGTERM handler stopped it (checkpoint written)
                signum = signal.SIGTERM
            if signum is not None:
                print(interrupts.message(signum), file=sys.stderr)
                return interrupts.exit_code(signum)
            return code
        with atomic.transaction() as tx:
            code = _run(args)
            interrupts.checkpoint()  # a command that finished after a signal noted in graceful mode
            if sys.stdout is not None:
                sys.stdout.flush()  # a full device or closed pipe fails here, before any output is committed
            tx.commit()
        return code
    except RunFailed as e:
        print(f"riga: error: {_one_line(e)}", file=sys.stderr)
        return e.code
    except RigaError as e:
        print(f"riga: error: {_one_line(e)}", file=sys.stderr)
        return 2
    except UnicodeDecodeError as e:  # a user's file read as text: riga's own files are UTF-8
        print(f"riga: error: an input file is not UTF-8 text ({e.reason} at byte {e.start})", file=sys.stderr)
        return 2
    except OSError as e:
        if getattr(e, "filename", None) is None and e.errno is not None:  # stdout / stderr themselves
            _quiet_stdout()
            print(f"riga: error: could not write the output: {e.strerror or e}", file=sys.stderr)
            return 2
        if e.errno is not None:  # a path of the user's: missing, a file where a folder is needed, no permission
            print(f"riga: error: {e.filename}: {e.strerror or e}", file=sys.stderr)
            return 2
        raise


def _set_threads(command: str) -> None:
    if command == "evaluate":
        return
    import torch

    threads = os.environ.get("RIGA_THREADS")
    if threads is not None:
        if not threads.strip().isdigit() or not 1 <= int(threads) <= 1024:
            raise RigaError(f"RIGA_THREADS must be an integer in [1, 1024], got {threads!r}")
        torch.set_num_threads(int(threads))


def _run(args) -> int:
    if args.command == "train" and getattr(args, "config", None) and Path(args.config).is_file():
        from riga import validate

        validate.structured_file(args.config, "--config", "yaml")  # UTF-8, not absurdly nested
    if getattr(args, "_plugin", None):
        _opts, _add, module, run, _help = _PLUGINS[args._plugin]
        try:
            runner = getattr(importlib.import_module(module), run)
        except ImportError as e:
            raise RigaError(f"'riga {args._plugin}' is not available in this build ({e})") from e
        return int(runner(args) or 0)
    return {"register": cmd_register, "demo": cmd_demo}[args.command](args)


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
