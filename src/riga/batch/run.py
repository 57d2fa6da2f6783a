"""``riga batch PAIRS --out DIR``: register many pairs into a crash-safe results store.

PAIRS is a folder of scans (every pair, or ``--pairs sequence``), a text list of
``source target`` lines, a 3DMatch ``gt.log`` (fragments from ``--scans``) or a
``pairs.json``. Writes ``DIR/results.sqlite`` (one row per pair, committed as each pair
finishes) and ``DIR/<scene>/est.log``. A rerun skips the pairs already stored
(``--redo-failed`` redoes the failed ones). Exit codes: 0 every pair registered,
3 some pairs failed (each with its reason in the store and on stderr), 2 bad
arguments, 143 stopped by SIGTERM (rerun to finish).
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from riga.batch.executors import METHODS, RegistrationSettings, make_executor
from riga.batch.pairs import jobs_from_input
from riga.batch.store import ResultStore, pending, write_est_logs

EXIT_SOME_FAILED = 3
EXIT_TERMINATED = 143


class Terminated(BaseException):
    """SIGTERM arrived: stop handing out pairs; stored results stay. A BaseException, so the
    per-pair ``except Exception`` that records failures does not swallow it."""


def add_executor_arguments(p: argparse.ArgumentParser) -> None:
    """``--workers N``, ``--ray [ADDRESS]``, ``--ray-send`` and the model options (shared with ``riga map``)."""
    p.add_argument("--method", choices=METHODS, default="riga",
                   help="riga, or fpfh (Open3D FPFH + RANSAC + ICP, the baseline) (default: riga)")
    p.add_argument("--preset", default="indoor", help="a preset name or a YAML config (default: indoor)")
    p.add_argument("--weights", default="default", help="'default', a .safetensors path, or 'none'")
    p.add_argument("--voxel-size", type=float, default=None, metavar="M")
    p.add_argument("--seed", type=int, default=0)
    from riga.registration.estimators import ESTIMATORS

    p.add_argument("--estimator", choices=tuple(sorted(ESTIMATORS)), default=None)
    p.add_argument("--icp", action=argparse.BooleanOptionalAction, default=None)
    p.add_argument("--workers", type=int, default=1, metavar="N",
                   help="local processes, each holding one model (with --ray: the number of actors)")
    p.add_argument("--ray", nargs="?", const="local", default=None, metavar="ADDRESS",
                   help="run on Ray actors: no ADDRESS starts a local instance, 'auto' joins a running "
                        "cluster, or host:port / ray://host:port (needs riga[cluster])")
    p.add_argument("--ray-send", choices=("path", "object"), default="path",
                   help="path: workers read scans from shared storage; object: the driver ships them "
                        "through Ray's object store (default: path)")
    p.add_argument("--threads", type=int, default=1, help="torch threads per worker (default: 1)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def settings_from_args(args, information: bool = False) -> RegistrationSettings:
    w = args.weights
    weights = None if w is not None and w.lower() == "none" else w
    return RegistrationSettings(args.method, args.preset, weights, args.voxel_size, args.seed, args.estimator,
                                args.icp, information, args.threads)


def executor_from_args(args, information: bool = False):
    ray = getattr(args, "ray", None)
    return make_executor(settings_from_args(args, information), args.workers,
                         None if ray == "local" else ray, use_ray=ray is not None, ray_send=args.ray_send)


def add_batch_arguments(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    p.add_argument("pairs", metavar="PAIRS", help="folder of scans, 'source target' list, gt.log or pairs.json")
    p.add_argument("--out", required=True, metavar="DIR", help="results.sqlite and <scene>/est.log go here")
    p.add_argument("--pairs", dest="mode", choices=("all", "sequence"), default="all",
                   help="for a folder: every pair (all) or neighbours in id order (sequence)")
    p.add_argument("--scans", metavar="DIR", help="for a gt.log: the folder of its cloud_bin_N fragments")
    p.add_argument("--redo-failed", action="store_true", help="register the pairs stored as failed again")
    p.add_argument("--limit", type=int, default=None, metavar="K", help="register at most K pending pairs")
    add_executor_arguments(p)
    return p


_STOP = {"requested": False}


def _on_sigterm(signum, frame):
    # only note it; the loop raises Terminated after the pair in hand is stored. Raising here
    # unwound the main thread while SciPy's KD-tree worker threads (cKDTree.query(workers=-1))
    # still read its arrays, and the process segfaulted about one time in six.
    _STOP["requested"] = True


def run_batch(args) -> int:
    if args.limit is not None and args.limit < 1:
        from riga.errors import InputError

        raise InputError(f"--limit must be at least 1, got {args.limit}")
    jobs = jobs_from_input(args.pairs, args.mode, args.scans)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    store = ResultStore(out / "results.sqlite")
    todo = pending(jobs, store, args.redo_failed)
    stored = len(jobs) - len(todo)
    later = ""
    if args.limit is not None and len(todo) > args.limit:
        later = f" ({len(todo) - args.limit} left for a later run by --limit)"
        todo = todo[: args.limit]
    say = (lambda m: None) if args.quiet else (lambda m: print(f"riga: {m}", file=sys.stderr, flush=True))
    say(f"{len(jobs)} pairs, {stored} already stored, {len(todo)} to register{later}")
    _STOP["requested"] = False
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    executor = None
    try:
        if todo:
            from tqdm import tqdm

            executor = executor_from_args(args)
            bar = tqdm(total=len(todo), unit="pair", disable=args.quiet, file=sys.stderr, dynamic_ncols=True,
                       desc=f"batch ({executor.name}, {executor.workers} worker{'s' * (executor.workers > 1)})")
            failed = 0
            for r in executor.map(todo):
                store.put(r)
                if r.status == "failed":
                    failed += 1
                    bar.write(f"riga: failed {r.job.key}: {r.error}", file=sys.stderr)
                bar.set_postfix(failed=failed, refresh=False)
                bar.update(1)
                if _STOP["requested"]:
                    raise Terminated()
            bar.close()
    except Terminated:
        say(f"terminated: {store.count()} pairs stored in {out / 'results.sqlite'}; rerun to finish")
        return EXIT_TERMINATED
    finally:
        signal.signal(signal.SIGTERM, previous)
        if executor is not None:
            executor.close()
        results = store.results()
        store.close()
    keys = {j.key for j in jobs}
    mine = [r for r in results if r.job.key in keys]
    logs = write_est_logs(mine, out)
    n_fail = sum(r.status == "failed" for r in mine)
    n_ok = sum(r.status == "ok" for r in mine)
    n_succ = sum(bool(r.success) for r in mine)
    print(f"{n_ok}/{len(jobs)} pairs registered ({n_succ} confident), {n_fail} failed; "
          f"est.log: {', '.join(str(p) for p in logs) or 'none'}")
    return EXIT_SOME_FAILED if n_fail else 0
