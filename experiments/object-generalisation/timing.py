"""CPU seconds a pair of the `object` preset: verification off, on, and on with SC²'s seed
hypotheses computed again (the cost before `riga.registration.sc2.seed_stage` kept them).

    OMP_NUM_THREADS=1 nice -n 5 .venv/bin/python experiments/object-generalisation/timing.py 16 [WEIGHTS]

The first N pairs of seed 0 of the shared meshes (`riga.evaluation.shape_sets`, 1 pair a mesh),
each setting the best of 3 runs of `Registrator.register`, CPU time of this process
(time.process_time, one torch and one OpenMP thread: the machine is shared, so wall time
mostly measures the other processes). Prints the medians and the ratios to "off".
"""

from __future__ import annotations

import sys
import time

import numpy as np
import torch

from riga.config import RigaConfig
from riga.evaluation.shape_sets import shape_pairs, shape_set_paths
from riga.pipeline import Registrator
import riga.registration.sc2 as sc2


def cpu_best(f, n: int = 3) -> float:
    out = []
    for _ in range(n):
        c = time.process_time()
        f()
        out.append(time.process_time() - c)
    return min(out)


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 16
    torch.set_num_threads(1)
    pairs = shape_pairs(shape_set_paths("shared"), 0, 1)[:n]
    on = Registrator("object", weights=sys.argv[2], seed=0) if len(sys.argv) > 2 else Registrator("object", seed=0)
    cfg = RigaConfig.preset("object").replace(policies={"verify": {"enabled": False}}).validate()
    off = Registrator(cfg, weights=on.weights_path, seed=0)
    stage = sc2.seed_stage

    def uncached(*a, **k):  # the verifier's call finds nothing kept: SC²'s steps 1-4 again
        sc2._MEMO.clear()
        return stage(*a, **k)

    rows = []
    for p in pairs:
        t_off = cpu_best(lambda: off.register(p.source, p.target))
        t_on = cpu_best(lambda: on.register(p.source, p.target))
        import riga.registration.verify as verify

        verify._sc2.seed_stage = uncached
        try:
            t_re = cpu_best(lambda: on.register(p.source, p.target))
        finally:
            verify._sc2.seed_stage = stage
        rows.append((t_off, t_on, t_re))
        print(f"{p.name:40s} off {t_off:.3f}  on {t_on:.3f}  on, SC² again {t_re:.3f}", flush=True)
    a = np.median(np.array(rows), axis=0)
    print(f"median CPU s/pair: off {a[0]:.3f}, on {a[1]:.3f} ({a[1] / a[0]:.2f}x), "
          f"on with SC² computed again {a[2]:.3f} ({a[2] / a[0]:.2f}x)")


if __name__ == "__main__":
    main()
