"""KISS-ICP odometry (pip ``kiss-icp``) on the BALM scans: the sequential baseline of ``riga map``.

    nice -n 5 .venv/bin/python experiments/lidar/kiss_icp_odometry.py --voxel 1.0 0.5 --out runs/lidar/kiss-icp

Each scan in order through ``KissICP.register_frame`` with KISS-ICP's own defaults (max range
100 m, so its voxel is 1 m, adaptive threshold, constant-velocity prediction) and, as a
user of an indoor hall would set it, smaller voxels; no deskewing (the scans carry no point
times). Writes ``poses-<voxel>.npy`` and prints ATE / RPE (experiments/lidar/trajectory.py)
and the seconds.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402
import trajectory  # noqa: E402


def run(voxel: float | None, scans: list[np.ndarray], threads: int = 0) -> tuple[np.ndarray, float, float]:
    from kiss_icp.config import load_config
    from kiss_icp.kiss_icp import KissICP

    cfg = load_config(None)
    cfg.data.deskew = False
    cfg.registration.max_num_threads = int(threads)  # 0: KISS-ICP's default, every core
    if voxel is not None:
        cfg.mapping.voxel_size = float(voxel)
    odom = KissICP(cfg)
    poses = []
    t0, c0 = time.perf_counter(), time.process_time()
    for pts in scans:
        odom.register_frame(pts, np.zeros(0))
        poses.append(odom.last_pose.copy())
    return np.stack(poses), time.perf_counter() - t0, time.process_time() - c0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--voxel", type=float, nargs="+", default=[1.0, 0.5])
    ap.add_argument("--out", default="runs/lidar/kiss-icp")
    ap.add_argument("--threads", type=int, default=0, help="KISS-ICP's max_num_threads (0: all cores, its default)")
    a = ap.parse_args()
    seq = common.balm()
    scans = [seq.points(k) for k in range(len(seq))]
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = {}
    for v in a.voxel:
        P, wall, cpu = run(v, scans, a.threads)
        np.save(out / f"poses-{v:g}.npy", P)
        rows[f"{v:g}"] = {"voxel_m": v, "threads": a.threads, "wall_s": wall, "cpu_s": cpu, **trajectory.errors(P, seq.poses)}
        print(json.dumps(rows[f"{v:g}"]), flush=True)
    (out / "errors.json").write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
