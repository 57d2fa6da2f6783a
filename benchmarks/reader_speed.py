"""Speed of riga's validating PLY / PCD readers beside Open3D's (unchecked) reader, plyfile and
pypcd4, on real 3DMatch-size clouds (raw fragments, ~250k points), all in one run.

    python benchmarks/reader_speed.py [--repeats 3]

Each cell: median seconds of --repeats reads of the file into an (N, 3) array. The ascii
and binary_compressed PCDs are fragment 7 rewritten by Open3D into a temporary folder.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("RIGA_DATA", ROOT.parent / "shared" / "data"))
RAW = DATA / "3dmatch" / "raw" / "7-scenes-redkitchen"


def timed(fn, repeats: int) -> tuple[float, int]:
    times, n = [], 0
    for _ in range(repeats):
        t = time.perf_counter()
        n = len(fn())
        times.append(time.perf_counter() - t)
    return statistics.median(times), n


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    import open3d as o3d

    from riga.geometry.io import load_cloud

    if not RAW.is_dir():
        print(f"no data at {RAW} (set RIGA_DATA)", file=sys.stderr)
        return 2
    tmp = Path(tempfile.mkdtemp(prefix="riga-readers-"))
    pc7 = o3d.io.read_point_cloud(str(RAW / "cloud_bin_7.pcd"))
    files = {"PLY binary (cloud_bin_0)": RAW / "cloud_bin_0.ply", "PCD binary (cloud_bin_7)": RAW / "cloud_bin_7.pcd"}
    for kind, kw in (("binary_compressed", dict(write_ascii=False, compressed=True)), ("ascii", dict(write_ascii=True))):
        p = tmp / f"c7_{kind}.pcd"
        o3d.io.write_point_cloud(str(p), pc7, **kw)
        files[f"PCD {kind} (cloud_bin_7)"] = p
    p = tmp / "c0_ascii.ply"
    o3d.io.write_point_cloud(str(p), o3d.io.read_point_cloud(str(RAW / "cloud_bin_0.ply")), write_ascii=True)
    files["PLY ascii (cloud_bin_0)"] = p

    def riga_read(f):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return load_cloud(f).points

    def o3d_read(f):
        return np.asarray(o3d.io.read_point_cloud(str(f)).points)

    def plyfile_read(f):
        import plyfile

        v = plyfile.PlyData.read(str(f))["vertex"].data
        return np.stack([v["x"], v["y"], v["z"]], 1)

    def pypcd4_read(f):
        from pypcd4 import PointCloud

        return PointCloud.from_path(str(f)).numpy(("x", "y", "z"))

    print(f"machine: {platform.node()}, {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs "
          f"(shared), Python {platform.python_version()}, open3d {o3d.__version__}; median of {args.repeats}")
    print("\n| file | points | riga (validating) | Open3D | plyfile | pypcd4 |\n|---|---:|---:|---:|---:|---:|")
    for name, f in files.items():
        cells, n = [], 0
        for fn, applies in ((riga_read, True), (o3d_read, True), (plyfile_read, f.suffix == ".ply"),
                            (pypcd4_read, f.suffix == ".pcd")):
            if not applies:
                cells.append("–")
                continue
            s, n = timed(lambda: fn(f), args.repeats)
            cells.append(f"{s:.3f} s")
        print(f"| {name} | {n} | " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    from riga.errors import exit_on_error

    sys.exit(exit_on_error(main))
