"""Register the pairs with the preset as it is and cache what the analysis reads.

    nice -n 5 .venv/bin/python experiments/flip-analysis/collect.py objects --seeds 0 1 2
    nice -n 5 .venv/bin/python experiments/flip-analysis/collect.py lidar --seeds 0 1 2

One .npz per pair under cache/<kind>/ (git-ignored): the prepared clouds (points, normals as
the preset made them, the sensor), the estimator's problem (correspondences, confidence,
node-pair groups), the node pairs (node points of both ends), the ground truth, the preset's
pose and its timings. A pair already cached is skipped.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402

from riga.model.matching import select_node_pairs  # noqa: E402
from riga.registration.pipeline import Registrator  # noqa: E402


def node_pairs(reg: Registrator, mp) -> tuple[np.ndarray, np.ndarray]:
    """(P, 3), (P, 3): source and target node points of the node pairs the matching used, in
    the order of the problem's groups (no arbiter in the presets analysed here)."""
    sf = mp.source_frame.frame.to(reg.device, reg.dtype)
    tf = mp.target_frame.frame.to(reg.device, reg.dtype)
    ds, dt = mp.source_descriptors, mp.target_descriptors
    with torch.no_grad():
        np_ = select_node_pairs(ds.node_proj, dt.node_proj, reg.config.matching, sf.node_points, tf.node_points,
                                reg.model.node_prior(ds, dt))
    s = sf.node_points[np_.src].double().cpu().numpy()
    t = tf.node_points[np_.tgt].double().cpu().numpy()
    return s, t


def collect(kind: str, pairs, out: Path, preset: str) -> None:
    out.mkdir(parents=True, exist_ok=True)
    reg = Registrator(preset, seed=0)
    assert not reg.config.matching.consensus_arbiter or reg.config.matching.consensus_candidates == 0
    for p in pairs:
        f = out / f"{p.name}.npz"
        if f.exists():
            continue
        t0 = time.perf_counter()
        mp = reg.match_pair(p.source, p.target)
        t1 = time.perf_counter()
        res = reg.estimate_matched(mp)
        t2 = time.perf_counter()
        problem = mp.problems[0][0]
        ns, nt = node_pairs(reg, mp)
        sp, tp = mp.source_frame, mp.target_frame
        rre, rte = common.errors(p.transform, res.transformation)
        np.savez_compressed(
            f, kind=kind, name=p.name, preset=preset, T_gt=p.transform, T_est=res.transformation,
            src_points=sp.points, src_normals=sp.normals, tgt_points=tp.points, tgt_normals=tp.normals,
            src_sensor=np.zeros(3) if p.source.sensor is None else p.source.sensor,
            tgt_sensor=np.zeros(3) if p.target.sensor is None else p.target.sensor,
            corr_src=problem.src, corr_tgt=problem.tgt, confidence=problem.confidence, groups=problem.groups,
            node_src=ns, node_tgt=nt, match_s=t1 - t0, estimate_s=t2 - t1,
            meta=np.array(repr(p.meta)))
        print(f"{p.name:32s} RRE {rre:7.2f}  RTE {rte:7.3f}  C {problem.num_correspondences:5d}  "
              f"{t1 - t0:5.2f}+{t2 - t1:5.2f} s", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("kind", choices=["objects", "lidar"])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--pairs-per-mesh", type=int, default=4)
    a = ap.parse_args()
    torch.set_num_threads(2)
    for s in a.seeds:
        if a.kind == "objects":
            collect("object", common.object_pairs(s, a.pairs_per_mesh), common.CACHE / "objects", "object")
        else:
            collect("lidar", common.lidar_far_pairs(s), common.CACHE / "lidar", "outdoor")


if __name__ == "__main__":
    main()
