"""The FPFH second pose with the fixes of the ``fpfh-sc2`` baseline, measured on the tuning pairs
(the held-out HoloLens walk; never 3DMatch): per pair, each preset's final pose, RIGA's own pose and
the FPFH pose where the second pose was estimated, and the ``fpfh-sc2`` baseline on the same pair.

    .venv/bin/python experiments/judge-own-pose/second_pose_variants.py --seeds 0 1 2 --n 57 \
        --presets indoor experiments/judge-own-pose/indoor-resample.yaml \
                  experiments/judge-own-pose/indoor-resample-2500.yaml --json runs/judge/variants.json
    .venv/bin/python experiments/judge-own-pose/second_pose_variants.py --table runs/judge/variants.json

A pose registers when its RMSE under the ground truth is below 0.2 m (3DMatch's recall).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from choice_signals import pairs_of  # noqa: E402

RECALL_RMSE = 0.2


def measure(args) -> int:
    from riga.evaluation.baselines import fpfh_sc2
    from riga.evaluation.metrics import rmse_rms
    from riga.pipeline import Registrator

    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    records, done = [], set()
    if args.resume and out.exists():  # keep the pairs already measured with every preset asked for
        for r in json.loads(out.read_text())["records"]:
            if all(p in r["presets"] for p in args.presets):
                r["presets"] = {p: r["presets"][p] for p in args.presets}
                records.append(r)
                done.add((r["seed"], r["pair"]))
    for seed in args.seeds:
        regs = {p: Registrator(p, seed=seed) for p in args.presets}
        for pair in pairs_of("posed-fragments", seed, args.n, "val", 5, (0.1, 1.0)):
            if (seed, pair.name) in done:
                continue
            Tg = pair.transform
            rec = {"seed": seed, "pair": pair.name, "overlap": pair.overlap, "presets": {}}
            for name, reg in regs.items():
                t = time.perf_counter()
                res = reg.register(pair.source, pair.target)
                r = {"final": rmse_rms(pair.source.points, Tg, res.transformation), "seconds": time.perf_counter() - t}
                info = res.info.get("fpfh_pose") or {}
                if info.get("estimated"):
                    r.update(chosen=bool(info["chosen"]),
                             riga=rmse_rms(pair.source.points, Tg, np.asarray(info["riga_transformation"])),
                             fpfh=rmse_rms(pair.source.points, Tg, np.asarray(info["transformation"])))
                rec["presets"][name] = r
            t = time.perf_counter()
            b = fpfh_sc2(pair.source, pair.target, seed=seed)
            rec["fpfh-sc2"] = {"final": rmse_rms(pair.source.points, Tg, b.transformation),
                               "seconds": time.perf_counter() - t}
            records.append(rec)
            print(f"seed {seed} {pair.name} ({pair.overlap:.2f}): "
                  + " ".join(f"{k.split('/')[-1]} {v['final']:.3f}" for k, v in rec["presets"].items())
                  + f" fpfh-sc2 {rec['fpfh-sc2']['final']:.3f}", file=sys.stderr, flush=True)
            out.write_text(json.dumps({"args": vars(args), "records": records}, indent=1))
    return 0


def table(path: str) -> int:
    records = json.loads(Path(path).read_text())["records"]
    names = list(records[0]["presets"]) if records else []
    bins = (("10-30 %", lambda o: o < 0.3), (">= 30 %", lambda o: o >= 0.3))
    print(f"{len(records)} pairs; registered = RMSE < {RECALL_RMSE} m")
    print("| method | " + " | ".join(f"{b} ({sum(f(r['overlap']) for r in records)})" for b, f in bins)
          + " | own pose 10-30 % | FPFH pose 10-30 % (of estimated) | mean s |")
    print("|---|" + "---:|" * (len(bins) + 3))
    for name in names:
        rows = [r["presets"][name] for r in records]
        lo = [r["presets"][name] for r in records if r["overlap"] < 0.3]
        cells = [sum(r["presets"][name]["final"] < RECALL_RMSE for r in records if f(r["overlap"])) for _, f in bins]
        own = sum((x.get("riga", x["final"]) < RECALL_RMSE) for x in lo)
        est = [x for x in lo if "fpfh" in x]
        fp = sum(x["fpfh"] < RECALL_RMSE for x in est)
        secs = sum(x["seconds"] for x in rows) / max(len(rows), 1)
        print(f"| {name} | " + " | ".join(map(str, cells)) + f" | {own} | {fp} of {len(est)} | {secs:.2f} |")
    cells = [sum(r["fpfh-sc2"]["final"] < RECALL_RMSE for r in records if f(r["overlap"])) for _, f in bins]
    secs = sum(r["fpfh-sc2"]["seconds"] for r in records) / max(len(records), 1)
    print("| fpfh-sc2 | " + " | ".join(map(str, cells)) + f" | – | – | {secs:.2f} |")
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[0])
    p.add_argument("--n", type=int, default=57, help="pairs per seed")
    p.add_argument("--presets", nargs="+", default=["indoor"])
    p.add_argument("--json")
    p.add_argument("--resume", action="store_true", help="keep the pairs --json already holds")
    p.add_argument("--table", help="print the table of a --json file and stop")
    args = p.parse_args(argv)
    warnings.simplefilter("ignore")
    if args.table:
        return table(args.table)
    if not args.json:
        p.error("--json is needed to measure")
    return measure(args)


if __name__ == "__main__":
    sys.exit(main())
