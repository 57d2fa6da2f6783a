"""Registration recall of preset variants, end to end, on held-out validation pairs.

    .venv/bin/python experiments/indoor-presets/variant_sweep.py experiments/tuning-sets/validate-real-posed.yaml \
        src/riga/weights/riga-indoor.safetensors --pairs 90 \
        --variant preset: --variant fused:policies.fpfh_matches.count=2500,policies.fpfh_matches.fusion=0.5

Each ``--variant NAME:section.key=value,...`` is the config's preset with those settings
(values read as YAML); each pair is registered by every variant with the full
:meth:`Registrator.register` (its estimator and ICP), for every sampling draw. Prints, per
variant: RR (RMSE < ``run.rr_threshold``), the pooled inlier ratio of the correspondences
(ground-truth residual < ``run.ir_threshold``), their mean count and the mean seconds a pair;
with ``--json`` each registration's outcome, for experiments/indoor-presets/compare_sweeps.py-style pairing.
Validation pairs of the config's ``data:`` section only (never 3dmatch/).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
import warnings

import numpy as np
import torch
import yaml

from riga.errors import InputError, RigaError
from riga.evaluation.metrics import rmse_rms
from riga.pipeline import Registrator
from riga.registration.policies import second_pose_candidates
from riga.training.config import load_train_config
from riga.training.datasets import add_held_out_arguments, held_out_pairs, held_out_sets


def parse_variant(text: str) -> tuple[str, dict]:
    """'name:matching.a=1,estimator.b=x' -> ('name', {'matching': {'a': 1}, 'estimator': {'b': 'x'}});
    a value may be a YAML list ('matching.s=[2,1]')."""
    name, _, rest = text.partition(":")
    out: dict = {}
    for item in filter(None, re.split(r",(?![^\[]*\])", rest)):  # no split inside [...]: lists are values
        key, eq, value = item.partition("=")
        section, dot, field = key.partition(".")
        if not (eq and dot and name and section and field):
            raise InputError(f"bad --variant {text!r}: want NAME:section.key=value,...")
        out.setdefault(section, {})[field] = yaml.safe_load(value)
    return name, out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_held_out_arguments(ap)
    ap.add_argument("--variant", action="append", default=None, metavar="NAME:section.key=value,...")
    ap.add_argument("--draws", type=int, nargs="+", default=[0], help="sampling draws (Registrator seeds)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--json", default=None)
    ap.add_argument("--set", action="append", default=[])
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    torch.set_num_threads(args.threads)
    try:
        variants = [parse_variant(v) for v in (args.variant or ["preset:"])]
        setup = load_train_config(args.config, args.set)
        _, val = held_out_sets(setup.data, args.first + args.pairs, args.val_overlap)
        regs = {name: Registrator(setup.config.replace(**changes) if changes else setup.config, weights=args.weights)
                for name, changes in variants}
    except (RigaError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    rr_thr, ir_thr = setup.run.rr_threshold, setup.run.ir_threshold
    rows = {name: {"ok": [], "n": [], "inl": [], "s": [], "pair": [], "fpfh_pose": []} for name in regs}
    t0, done, total = time.perf_counter(), 0, len(args.draws) * args.pairs
    for i, pair in held_out_pairs(val, args.first, args.pairs):
        for draw in args.draws:  # each draw is one more registration of the pair
            R, t = pair.transform[:3, :3], pair.transform[:3, 3]
            for name, reg in regs.items():
                reg.seed = draw
                ts = time.perf_counter()
                res = reg.register(pair.source, pair.target)
                r = rows[name]
                r["s"].append(time.perf_counter() - ts)
                r["ok"].append(bool(rmse_rms(pair.source.points, pair.transform, res.transformation) < rr_thr))
                a = pair.source.points[res.correspondences[:, 0]]
                b = pair.target.points[res.correspondences[:, 1]]
                r["n"].append(len(a))
                r["inl"].append(int((np.linalg.norm(a @ R.T + t - b, axis=1) < ir_thr).sum()))
                r["pair"].append([draw, i])
                poses, second = second_pose_candidates(res.info)  # policies.second_pose.enabled: both poses, for rules
                for name, T in poses.items():
                    second[f"{name}_ok"] = bool(rmse_rms(pair.source.points, pair.transform, T) < rr_thr)
                r["fpfh_pose"].append(second)
            done += 1
            summary = " ".join(f"{n}:{sum(r['ok'])}" for n, r in rows.items())
            print(f"[{done}/{total}] {time.perf_counter() - t0:.0f}s  RR so far {summary}", file=sys.stderr, flush=True)
    print(f"{args.config}  pairs={args.pairs} first={args.first} draws={args.draws} overlap={args.val_overlap}")
    print("| variant | RR | IR | correspondences | s / pair |")
    print("|---|---:|---:|---:|---:|")
    for name, r in rows.items():
        ir = np.sum(r["inl"]) / max(np.sum(r["n"]), 1)
        print(f"| {name} | {np.mean(r['ok']):.1%} ({sum(r['ok'])}/{len(r['ok'])}) | {ir:.1%} | "
              f"{np.mean(r['n']):.0f} | {np.mean(r['s']):.2f} |")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"args": vars(args), "variants": dict(variants), "rows": rows}, f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
