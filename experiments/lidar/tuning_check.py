"""A preset change for speed, checked on pairs that are free for tuning (not BALM): the
KITTI-format HDL-64 pair and the Velodyne pair of ``outdoor/``, each scan under the suite's
seeded motions (common.kitti_velodyne_pairs), every preset on every pair, RRE / RTE / seconds.
``--pairs cropped``: discs of the same scans apart, a lens of overlap (common.cropped_pairs).

    RIGA_THREADS=1 nice -n 5 .venv/bin/python experiments/lidar/tuning_check.py outdoor \\
        experiments/lidar/outdoor-icp-pose-only.yaml --seeds 0 1 2 3 4 5
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402

from riga.pipeline import Registrator  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("presets", nargs="+")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--pairs", choices=("whole", "cropped", "both"), default="whole",
                    help="whole scans (common.kitti_velodyne_pairs), discs apart (common.cropped_pairs) or both")
    a = ap.parse_args()
    warnings.simplefilter("ignore")
    import torch

    torch.set_num_threads(1)
    pairs = ([] if a.pairs == "cropped" else common.kitti_velodyne_pairs(a.seeds)) + \
            ([] if a.pairs == "whole" else common.cropped_pairs(a.seeds))
    # every preset on each pair in turn, so a change of the machine's load falls on all of them alike
    regs = {preset: Registrator(preset, seed=0) for preset in a.presets}
    for reg in regs.values():
        reg.register(pairs[0].source, pairs[0].target)  # warm-up, untimed
    ok = {k: 0 for k in regs}
    secs: dict = {k: [] for k in regs}
    errs: dict = {k: [] for k in regs}
    for p in pairs:
        for preset, reg in regs.items():
            t0 = time.perf_counter()
            res = reg.register(p.source, p.target)
            secs[preset].append(time.perf_counter() - t0)
            e = common.errors(p.transform, res.transformation)
            errs[preset].append(e)
            ok[preset] += common.ok(p.transform, res.transformation)
            print(f"{Path(preset).stem:24s} {p.name:14s} RRE {e[0]:7.2f} RTE {e[1]:6.2f} {secs[preset][-1]:5.2f} s",
                  flush=True)
    for preset in regs:
        good = [e for e in errs[preset] if e[0] < 5 and e[1] < 2]
        print(f"== {Path(preset).stem}: {ok[preset]}/{len(pairs)}, median RRE {np.median([e[0] for e in good]):.2f} "
              f"RTE {np.median([e[1] for e in good]):.3f} (successes), mean {np.mean(secs[preset]):.2f} s", flush=True)

if __name__ == "__main__":
    main()
