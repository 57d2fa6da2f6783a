"""Peak memory of reading a large LAZ: the whole cloud, the whole cloud then voxelised (what a
caller without ``voxel_size`` pays), and voxelised while reading in chunks.

    python benchmarks/survey_memory.py --points 30000000 --voxel 0.3 0.05

Writes a synthetic terrestrial-scan-like LAZ (points on the surfaces of a 60 x 40 x 10 m hall
with 150 boxes, 5 mm noise, UTM offsets; written in chunks, so the writer never holds it
whole), then runs each read in a fresh process and prints its peak resident memory (VmHWM)
and time beside that of a process that only imports the readers. Needs ``riga[survey]``.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

_CHILD = r"""
import sys, time
mode, path, voxel = sys.argv[1], sys.argv[2], float(sys.argv[3])
from riga.geometry.io import load_cloud
from riga.geometry.sampling import voxel_downsample
t = time.perf_counter()
n = 0
if mode == "whole":
    n = len(load_cloud(path))
elif mode == "whole, then voxelised":
    c = load_cloud(path)
    n = len(voxel_downsample(c.points, voxel))
elif mode == "voxelised while reading":
    n = len(load_cloud(path, voxel_size=voxel))
dt = time.perf_counter() - t
hwm = next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmHWM"))
print(n, round(dt, 1), hwm // 1024)
"""


def write_hall(path: Path, n: int, seed: int = 0) -> float:
    import laspy
    import numpy as np

    rng = np.random.default_rng(seed)
    rects = [((0, 0, 0), (60, 0, 0), (0, 40, 0)), ((0, 0, 10), (60, 0, 0), (0, 40, 0)),
             ((0, 0, 0), (60, 0, 0), (0, 0, 10)), ((0, 40, 0), (60, 0, 0), (0, 0, 10)),
             ((0, 0, 0), (0, 40, 0), (0, 0, 10)), ((60, 0, 0), (0, 40, 0), (0, 0, 10))]
    for _ in range(150):
        o, s = rng.uniform([2, 2, 0], [55, 35, 0]), rng.uniform(0.5, 4, 3)
        x, y, z = (s[0], 0, 0), (0, s[1], 0), (0, 0, s[2])
        rects += [(o, x, y), (o + (0, 0, s[2]), x, y), (o, x, z), (o + (0, s[1], 0), x, z), (o, y, z),
                  (o + (s[0], 0, 0), y, z)]
    O, U, V = (np.array([r[k] for r in rects], dtype=float) for k in range(3))
    area = np.linalg.norm(np.cross(U, V), axis=1)
    h = laspy.LasHeader(point_format=3, version="1.2")
    h.offsets, h.scales = [512000.0, 5403000.0, 200.0], [0.001] * 3
    with laspy.open(str(path), mode="w", header=h) as w:
        for start in range(0, n, 2_000_000):
            k = min(2_000_000, n - start)
            f = rng.choice(len(rects), k, p=area / area.sum())
            a, b = rng.random(k), rng.random(k)
            pts = O[f] + a[:, None] * U[f] + b[:, None] * V[f] + rng.normal(scale=0.005, size=(k, 3))
            rec = laspy.ScaleAwarePointRecord.zeros(k, header=h)
            rec.x, rec.y, rec.z = pts[:, 0] + 512000.0, pts[:, 1] + 5403000.0, pts[:, 2] + 200.0
            rec.intensity = rng.integers(0, 4000, k)
            w.write_points(rec)
    return float(area.sum())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=30_000_000)
    ap.add_argument("--voxel", type=float, nargs="+", default=[0.3])
    ap.add_argument("--file", help="an existing .las/.laz to read instead of the synthetic hall")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(args.file) if args.file else Path(tmp) / "hall.laz"
        if not args.file:
            t = time.perf_counter()
            area = write_hall(path, args.points)
            print(f"wrote {args.points} points ({area:.0f} m2 of surface) to {path.stat().st_size / 1e6:.0f} MB "
                  f"of LAZ in {time.perf_counter() - t:.0f} s")
        runs = [("imports only", 0.0), ("whole", 0.0)]
        runs += [(m, v) for v in args.voxel for m in ("whole, then voxelised", "voxelised while reading")]
        print("\n| read | voxel (m) | points | seconds | peak RSS (MB) |\n|---|---:|---:|---:|---:|")
        for mode, voxel in runs:
            out = subprocess.run([sys.executable, "-c", _CHILD, mode, str(path), str(voxel)],
                                 capture_output=True, text=True, check=True).stdout.split()
            print(f"| {mode} | {voxel if voxel else '-'} | {out[0]} | {out[1]} | {out[2]} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
