"""Runtime of RIGA on a real 3DMatch pair, side by side with Open3D FPFH + RANSAC.

    .venv/bin/python benchmarks/runtime.py [--presets indoor paper-3dmatch] [--repeats 5]

Pair: 7-scenes-redkitchen fragments 0 (target) and 5 (source) from
$RIGA_DATA/3dmatch/pairs.json. Each method runs in its own subprocess (so peak memory
is its own), ``--repeats`` times; medians are reported, with the ratio to FPFH + RANSAC
measured in the same run on the same machine, and the stage times of every estimator
(RANSAC, LGR, SC²; FPFH + RANSAC and FPFH + SC² as baselines). ``--weights`` (default: each
preset's shipped ones; for a YAML, the file its ``weights:`` key names, else its base preset's)
matters for ICP, whose run time depends on how far the first pose is; the network's does not.
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path


def _pair(data_root: Path):
    pairs = json.loads((data_root / "3dmatch" / "pairs.json").read_text())["pairs"]
    p = next(q for q in pairs if q["scene"] == "7-scenes-redkitchen" and q["i"] == 0 and q["j"] == 5)
    return data_root / p["source"], data_root / p["target"]


def worker(method: str, repeats: int, data_root: Path, weights: str = "default") -> dict:
    import torch

    torch.set_num_threads(torch.get_num_threads())
    from riga.geometry.io import load_cloud

    src_path, tgt_path = _pair(data_root)
    src, tgt = load_cloud(src_path), load_cloud(tgt_path)
    runs = []
    if method in ("fpfh-ransac", "fpfh-sc2"):
        from riga.evaluation import baselines

        fn = baselines.fpfh_ransac if method == "fpfh-ransac" else baselines.fpfh_sc2
        for i in range(repeats):
            r = fn(src, tgt, voxel_size=0.025, seed=i)
            runs.append({"description_s": r.timings.description_s, "registration_s": r.timings.registration_s,
                         "stages": {"estimation_s": r.timings.registration_s}})
    else:
        import warnings

        from riga.pipeline import Registrator

        preset, estimator = method.split(":")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            reg = Registrator(preset, weights=weights)
            reg.register(src, tgt, estimator=estimator)  # warm-up (first-call allocations)
            for _ in range(repeats):
                r = reg.register(src, tgt, estimator=estimator)
                runs.append(r.timings.to_dict())
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB -> MiB on Linux
    return {"method": method, "runs": runs, "peak_rss_mib": peak, "points": [len(src), len(tgt)]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--presets", nargs="+", default=["indoor", "paper-3dmatch"])
    ap.add_argument("--estimators", nargs="+", default=["ransac", "lgr", "sc2"])
    ap.add_argument("--baselines", nargs="+", default=["fpfh-ransac", "fpfh-sc2"],
                    help="FPFH baselines (the first is the reference of the ratio column)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--data", default=None, help="data root (default: $RIGA_DATA or ../shared/data)")
    ap.add_argument("--json", default=None, help="also write the results here")
    ap.add_argument("--weights", default="default",
                    help="weights of every RIGA preset: 'default' (a preset's shipped ones; a YAML's weights: key, "
                         "else its base preset's) or a file")
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    from riga.paths import data_root

    root = Path(args.data) if args.data else data_root()
    if args.worker:
        print(json.dumps(worker(args.worker, args.repeats, root, args.weights)))
        return 0

    from riga.machine import machine_line

    methods = list(args.baselines) + [f"{p}:{e}" for p in args.presets for e in args.estimators]
    results = []
    for i, m in enumerate(methods, 1):
        print(f"[{i}/{len(methods)}] {m} ...", file=sys.stderr, flush=True)
        t = time.perf_counter()
        cmd = [sys.executable, __file__, "--worker", m, "--repeats", str(args.repeats), "--data", str(root),
               "--weights", args.weights]
        out = subprocess.run(cmd, capture_output=True, text=True)
        if out.returncode != 0:
            print(out.stderr, file=sys.stderr)
            return 1
        res = json.loads(out.stdout.strip().splitlines()[-1])
        res["wall_s"] = time.perf_counter() - t
        results.append(res)

    def med(res, key):
        return statistics.median(r[key] for r in res["runs"])

    base = results[0]
    base_total = med(base, "description_s") + med(base, "registration_s")
    print(f"\nRuntime on 3DMatch 7-scenes-redkitchen 5 -> 0 ({base['points'][0]} / {base['points'][1]} points), "
          f"median of {args.repeats} runs")
    print(f"Machine: {machine_line()}\n")
    print(f"| method | description (s) | registration (s) | total (s) | vs {base['method']} | peak RSS (MiB) |")
    print("|---|---:|---:|---:|---:|---:|")
    for r in results:
        d, g = med(r, "description_s"), med(r, "registration_s")
        print(f"| {r['method']} | {d:.3f} | {g:.3f} | {d + g:.3f} | {(d + g) / base_total:.2f}x | "
              f"{r['peak_rss_mib']:.0f} |")
    print("\nStages (median seconds; FPFH's estimation is its whole registration):")
    stage_names = sorted({k for r in results for run in r["runs"] for k in run["stages"]})
    print("| method | " + " | ".join(stage_names) + " |")
    print("|---|" + "---:|" * len(stage_names))
    for r in results:
        vals = [statistics.median(run["stages"].get(k, 0.0) for run in r["runs"]) for k in stage_names]
        print(f"| {r['method']} | " + " | ".join(f"{v:.3f}" for v in vals) + " |")
    if args.json:
        Path(args.json).write_text(json.dumps({"machine": machine_line(), "results": results}, indent=2))
    return 0


if __name__ == "__main__":
    from riga.errors import exit_on_error

    sys.exit(exit_on_error(main))
