"""``riga batch PAIRS --out DIR``: register many pairs into a crash-safe results store.

PAIRS is a folder of scans (every pair, or ``--pairs sequence``), a text list of
``source target`` lines, a 3DMatch ``gt.log`` (fragments from ``--scans``) or a
``pairs.json``. Writes ``DIR/results.sqlite`` (one row per pair, committed as each pair
finishes) and ``DIR/<scene>/est.log``. A rerun skips the pairs already stored for the
same two files' bytes and the same settings, and registers again what changed
(``--redo-failed`` also redoes the failed ones). Exit codes: 0 every pair registered,
3 some pairs failed (each with its reason in the store and on stderr), 2 bad
arguments, 128 + n stopped by signal n after the pair in hand was stored (rerun to finish).
"""

from __future__ import annotations

import sys
from pathlib import Path

from riga.batch.executors import RegistrationSettings, make_executor
from riga.batch.options import METHODS, add_batch_arguments, add_executor_arguments  # noqa: F401 (re-exported)
from riga.batch.pairs import jobs_from_input, with_digests
from riga.batch.store import ResultStore, pending, settings_digest, write_est_logs

EXIT_SOME_FAILED = 3


def settings_from_args(args, information: bool = False) -> RegistrationSettings:
    w = args.weights
    weights = None if w is not None and w.lower() == "none" else w
    return RegistrationSettings(args.method, args.preset, weights, args.voxel_size, args.seed, args.estimator,
                                args.icp, information, args.threads)


def settings_key(settings: RegistrationSettings) -> str:
    """The digest of what decides a pair's result: every setting but the thread count, and the
    bytes of the preset YAML and the weights file where they are paths."""
    d = settings.to_dict()
    d.pop("threads", None)
    files = tuple(p for p in (settings.preset, settings.weights) if p and Path(str(p)).is_file())
    return settings_digest(d, files)


def executor_from_args(args, information: bool = False):
    ray = getattr(args, "ray", None)
    return make_executor(settings_from_args(args, information), args.workers,
                         None if ray == "local" else ray, use_ray=ray is not None, ray_send=args.ray_send)


def run_batch(args) -> int:
    from riga import interrupts, validate
    from riga.atomic import make_dirs

    out = validate.output_dir(args.out, "--out")
    store_path = out / "results.sqlite"
    if store_path.exists() and not store_path.is_file():
        raise validate.InputError(f"--out: {store_path} exists and is not a file")
    validate.preset(args.preset)
    jobs = jobs_from_input(args.pairs, args.mode, args.scans)
    settings = settings_from_args(args)
    say = (lambda m: None) if args.quiet else (lambda m: print(f"riga: {m}", file=sys.stderr, flush=True))
    with interrupts.graceful():  # a signal: finish the pair in hand, store it, stop
        jobs = with_digests(jobs)
        make_dirs(out)
        new_store = not store_path.exists()
        store = ResultStore(store_path, settings_key(settings))
        executor = None
        stored_before = store.count()
        try:
            known = store.done()
            todo = pending(jobs, store, args.redo_failed)
            stored = len(jobs) - len(todo)
            changed = sum(1 for j in todo if j.key in known
                          and known[j.key][1:] != (j.source_digest, j.target_digest, store.settings))
            later = ""
            if args.limit is not None and len(todo) > args.limit:
                later = f" ({len(todo) - args.limit} left for a later run by --limit)"
                todo = todo[: args.limit]
            again = (f", {changed} of them again: their files or the settings changed since they were stored"
                     if changed else "")
            say(f"{len(jobs)} pair{'s' * (len(jobs) != 1)}, {stored} already stored, {len(todo)} to register"
                f"{again}{later}")
            interrupts.checkpoint()
            if todo:
                from tqdm import tqdm

                executor = executor_from_args(args)
                interrupts.checkpoint()
                bar = tqdm(total=len(todo), unit="pair", disable=args.quiet, file=sys.stderr, dynamic_ncols=True,
                           desc=f"batch ({executor.name}, {executor.workers} worker{'s' * (executor.workers > 1)})")
                failed = 0
                try:
                    for r in executor.map(todo):
                        store.put(r)
                        if r.status == "failed":
                            failed += 1
                            bar.write(f"riga: failed {r.job.key}: {r.error}", file=sys.stderr)
                        bar.set_postfix(failed=failed, refresh=False)
                        bar.update(1)
                        interrupts.checkpoint()
                finally:
                    bar.close()
        except interrupts.Stopped as stop:
            n = store.count()
            stop.args = (f"{interrupts.message(stop.signum)}: {n - stored_before} pairs stored now, {n} in "
                         f"{store_path}; rerun to finish",)
            raise
        finally:
            if executor is not None:
                executor.close()
            results = store.results()
            empty = store.count() == 0
            store.close()
            if new_store and empty:  # nothing of this run to keep: leave no store behind
                for p in (store_path, store_path.with_name(store_path.name + "-journal")):
                    p.unlink(missing_ok=True)
    keys = {j.key for j in jobs}
    mine = [r for r in results if r.job.key in keys]
    logs = write_est_logs(mine, out)
    n_fail = sum(r.status == "failed" for r in mine)
    n_ok = sum(r.status == "ok" for r in mine)
    n_succ = sum(bool(r.success) for r in mine)
    print(f"{n_ok}/{len(jobs)} pairs registered ({n_succ} confident), {n_fail} failed; "
          f"est.log: {', '.join(str(p) for p in logs) or 'none'}")
    return EXIT_SOME_FAILED if n_fail else 0
