"""The verification's added time beside the preset's own, back to back in one process.

    OMP_NUM_THREADS=1 nice -n 5 .venv/bin/python experiments/flip-analysis/timing.py objects 12
    OMP_NUM_THREADS=1 nice -n 5 .venv/bin/python experiments/flip-analysis/timing.py lidar 6

For each of the first N cached pairs (every 16th object pair, every 6th LiDAR pair): the
preset's Registrator.register on the pair, then the verification stage as verify_eval.py runs
it with the README's settings (objects: SC² top 3 and the three 180° flips; LiDAR: SC² top 5
and node-pair poses top 10; score `visibility`),
each the best of 2 runs, as wall time and as CPU time of this process (time.process_time,
one torch and one OpenMP thread: on a shared, oversubscribed machine the wall time mostly
measures the other processes, the CPU time measures the work). Prints the medians.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402
from questions import load  # noqa: E402
from verify_eval import candidates  # noqa: E402

from riga.model.config import RigaConfig  # noqa: E402
from riga.registration.pipeline import Registrator  # noqa: E402
from riga.registration.verify import VerifyOptions, verify_hypotheses  # noqa: E402


def best_of(f, n: int = 2) -> tuple[float, float]:
    """(wall, cpu) seconds of ``f``, each the least of ``n`` runs."""
    wall, cpu = [], []
    for _ in range(n):
        t, c = time.perf_counter(), time.process_time()
        f()
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return min(wall), min(cpu)


def main() -> None:
    kind, n = sys.argv[1], int(sys.argv[2])
    torch.set_num_threads(1)
    recs = load(kind)[:: 16 if kind == "objects" else 6][:n]
    cfg = RigaConfig.preset(str(recs[0]["preset"]))
    reg = Registrator(str(recs[0]["preset"]), seed=0)
    by_name = {}
    if kind == "objects":
        for s in sorted({str(r["name"]).split("-")[1][1:] for r in recs}):
            by_name.update({p.name: p for p in common.object_pairs(int(s))})
    opts = VerifyOptions(threshold=cfg.estimator.inlier_threshold)
    rows = []
    for rec in recs:
        name = str(rec["name"])
        if kind == "objects":
            p = by_name[name]
        else:
            m = name.split("-")
            p = common.lidar_pair(int(m[2]), int(m[3]), int(m[1][1:]))
        t_reg = best_of(lambda: reg.register(p.source, p.target))

        def stage():
            c, _ = candidates(rec, cfg, 3, 0, (180.0,)) if kind == "objects" else candidates(rec, cfg, 5, 10, ())
            verify_hypotheses(c, rec["src_points"], rec["src_normals"], rec["src_sensor"], rec["tgt_points"],
                              rec["tgt_normals"], rec["tgt_sensor"], opts)

        t_ver = best_of(stage)
        rows.append((*t_reg, *t_ver))
        print(f"{name:34s} register {t_reg[0]:6.3f} s wall, {t_reg[1]:6.3f} s CPU   verification {t_ver[0]:6.3f} s "
              f"wall, {t_ver[1]:6.3f} s CPU   ({t_ver[1] / t_reg[1]:.2f}x CPU)", flush=True)
    r = np.array(rows)
    print(f"median register {np.median(r[:, 0]):.3f} s wall / {np.median(r[:, 1]):.3f} s CPU, verification "
          f"{np.median(r[:, 2]):.3f} s wall / {np.median(r[:, 3]):.3f} s CPU; median CPU ratio "
          f"{np.median(r[:, 3] / r[:, 1]):.2f}, wall ratio {np.median(r[:, 2] / r[:, 0]):.2f}")


if __name__ == "__main__":
    main()
