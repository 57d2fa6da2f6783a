"""Registration recall of variants of the FPFH second pose (``policies.second_pose.enabled``) on
held-out validation pairs, each pair described and matched once.

    .venv/bin/python experiments/indoor-presets/second_pose_sweep.py experiments/tuning-sets/validate-real-posed.yaml \
        src/riga/weights/riga-indoor.safetensors --pairs 90 \
        --variant fine:policies.second_pose.icp_scales=[1] --variant none:policies.second_pose.icp_scales=[]

Each pair is registered once with the config's preset (:meth:`Registrator.register`). Where
that estimates the second pose, every ``--variant`` (``matching.*`` settings of the second
pose only, as in experiments/indoor-presets/variant_sweep.py) estimates it again from the same RIGA pose (and the
same FPFH matches where its FPFH settings are the preset's), and its own choice between the two
gives its final pose. A variant's result therefore equals the full pipeline run with its
settings (RIGA's part does not depend on them), at a fraction of the cost. Prints RR per
variant (the preset's first) and the mean seconds of its second pose (matches it shares with
an earlier variant are not timed again) and, with ``--json``, each pair's outcome and each
variant's second-pose record (supports, fitness, whether each candidate pose is right, seconds).
Validation pairs of the config's ``data:`` section only.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings

import numpy as np
import torch

from riga.errors import InputError, RigaError
from riga.evaluation.metrics import rmse_rms
from riga.pipeline import Registrator
from riga.registration.policies import SecondPose, build_pose_stage
from riga.training.config import load_train_config
from riga.training.datasets import add_held_out_arguments, held_out_pairs, held_out_sets

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from variant_sweep import parse_variant  # noqa: E402


class SweepRegistrator(Registrator):
    """The preset's Registrator; its second pose is also estimated under each variant config
    (each variant's :class:`~riga.registration.policies.SecondPose` policy run on the same RIGA
    outcome), whose final poses and second-pose records land in ``self.outcomes`` ({name: ((4, 4)
    pose, info)}; the preset's record under "preset", its pose None: it is the result's)."""

    def __init__(self, config, variants: dict, **kwargs):
        super().__init__(config, **kwargs)
        self.variants, self.outcomes = variants, {}
        self.variant_policies = {name: build_pose_stage(c, self.estimator, self.seed).policy
                                 for name, c in variants.items()}

    def register_pair(self, source, target):
        """``register``'s result of the pair, with every variant's second pose in ``self.outcomes``."""
        pair = self.match_pair(source, target)
        stage, _ = self.pose_stage()
        if not isinstance(stage.policy, SecondPose):
            raise InputError("the config's preset has no second pose (policies.second_pose.enabled: false)")
        sets = stage.sets(pair, lambda msg: None)
        inner = stage.policy.inner(pair, sets, lambda msg: None)
        for name, policy in self.variant_policies.items():
            t = time.perf_counter()
            second, info, _ = policy._second(pair, inner, lambda msg: None)
            info = {**info, "seconds": time.perf_counter() - t}  # FPFH matches shared with an earlier variant are not re-timed
            self.outcomes[name] = (inner.pose.transformation if second is None else second[0].transformation, info)
        t = time.perf_counter()
        res = self.estimate_matched(pair)
        self.outcomes["preset"] = (None, {**res.info.get("fpfh_pose", {}), "seconds": time.perf_counter() - t})
        return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_held_out_arguments(ap)
    ap.add_argument("--variant", action="append", default=[], metavar="NAME:policies.second_pose.key=value,...")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--json", default=None)
    ap.add_argument("--set", action="append", default=[])
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    torch.set_num_threads(args.threads)
    try:
        variants = [parse_variant(v) for v in args.variant]
        if any(set(changes) - {"matching", "policies"} for _, changes in variants):
            raise InputError("a --variant may change the second pose's settings only "
                             "(policies.second_pose.*, or their older matching.fpfh_pose_* spellings)")
        setup = load_train_config(args.config, args.set)
        _, val = held_out_sets(setup.data, args.first + args.pairs, args.val_overlap)
        reg = SweepRegistrator(setup.config, {name: setup.config.replace(**changes) for name, changes in variants},
                               weights=args.weights)
    except (RigaError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    names = ["preset", *reg.variants]
    rows: list[dict] = []
    rr_thr = setup.run.rr_threshold
    t0 = time.perf_counter()
    for i, pair in held_out_pairs(val, args.first, args.pairs):
        reg.outcomes = {}  # this pair's, filled by register_pair
        res = reg.register_pair(pair.source, pair.target)
        poses = {"preset": res.transformation}
        poses.update({n: reg.outcomes[n][0] if n in reg.outcomes else res.transformation for n in reg.variants})
        good = lambda T: bool(rmse_rms(pair.source.points, pair.transform, np.asarray(T)) < rr_thr)  # noqa: E731
        ok = {n: good(T) for n, T in poses.items()}
        records = {}  # each variant's second-pose record, with whether each candidate pose is right
        for n, (_, info) in reg.outcomes.items():
            info = dict(info)
            for key in ("transformation", "riga_transformation"):
                if key in info:
                    info[key + "_ok"] = good(info.pop(key))
            records[n] = info
        rows.append({"pair": i, "second_pose": bool(records.get("preset", {}).get("estimated")), "ok": ok,
                     "records": records})
        summary = " ".join(f"{n}:{sum(r['ok'][n] for r in rows)}" for n in names)
        print(f"[{len(rows)}/{args.pairs}] {time.perf_counter() - t0:.0f}s  RR so far {summary}",
              file=sys.stderr, flush=True)
    print(f"{args.config}  pairs={args.pairs} first={args.first} overlap={args.val_overlap}  "
          f"second pose estimated on {sum(r['second_pose'] for r in rows)}")
    print("| variant | RR | s / second pose |")
    print("|---|---:|---:|")
    for n in names:
        k = sum(r["ok"][n] for r in rows)
        sec = [r["records"][n]["seconds"] for r in rows if r["second_pose"] and n in r["records"]]
        print(f"| {n} | {k / max(len(rows), 1):.1%} ({k}/{len(rows)}) | {np.mean(sec) if sec else float('nan'):.2f} |")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"args": vars(args), "variants": dict(variants), "rows": rows}, f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
