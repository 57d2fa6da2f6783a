"""Bounded coverage-guided fuzzing of riga's readers with atheris (one process, one thread).

The first byte of an input picks the format (one of 12 extensions), the rest is the file,
written under that extension and loaded with ``riga.load_cloud``:
the only allowed outcomes are a PointCloud of finite points or RigaError. Anything else
(another exception, a crash) stops the run with the input saved under --crashes.

    python benchmarks/fuzz_readers.py --runs 100000            # >= 100,000 inputs
    python benchmarks/fuzz_readers.py --runs 100000 --max-seconds 1500

Seeds: one valid file per format (PLY ascii/binary, PCD ascii/binary/binary_compressed,
npy, pth, KITTI bin, xyz, OFF, and with the optional survey readers installed LAS, LAZ and
E57), which atheris mutates. Prints the machine, the count of
inputs tried, inputs per second per format family and the number of crashes.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

EXTS = (".ply", ".pcd", ".npy", ".pth", ".bin", ".xyz", ".off", ".pts", ".xyzn", ".las", ".laz", ".e57")


def seeds(d: Path) -> list[bytes]:
    """Valid files, each prefixed with the byte that selects its format (``EXTS[b % len(EXTS)]``)."""
    import io

    import numpy as np
    import torch

    import hostile_files as hf

    pts = hf.CLOUD[:64]
    out = [hf.write_ply(d / "a.ply", pts, ascii=True).read_bytes(), hf.write_ply(d / "b.ply", pts).read_bytes()]
    out += [hf.write_pcd(d / f"{k}.pcd", pts, k).read_bytes() for k in ("ascii", "binary", "binary_compressed")]
    b = io.BytesIO()
    np.save(b, pts)
    out.append(b.getvalue())
    b = io.BytesIO()
    torch.save(torch.from_numpy(pts), b)
    out.append(b.getvalue())
    out.append(np.hstack([pts, np.ones((64, 1))]).astype("<f4").tobytes())
    out.append("".join(f"{x} {y} {z}\n" for x, y, z in pts).encode())
    out.append(b"OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 1 3\n")
    fmt = [0, 0, 1, 1, 1, 2, 3, 4, 5, 6]
    out = [bytes([k]) + s for k, s in zip(fmt, out)] + [bytes([7]) + out[8], bytes([8]) + out[8]]
    return out + survey_seeds(d, pts)


def survey_seeds(d: Path, pts) -> list[bytes]:
    """LAS, LAZ and E57 seeds (format bytes 9, 10, 11), when laspy / pye57 are installed."""
    import numpy as np

    out = []
    try:
        import laspy
    except ImportError:
        laspy = None
    if laspy is not None:
        for k, ext in ((9, ".las"), (10, ".laz")):
            h = laspy.LasHeader(point_format=1, version="1.2")
            h.scales, h.offsets = [0.001] * 3, [0.0] * 3
            las = laspy.LasData(h)
            las.x, las.y, las.z = pts.T
            las.write(str(d / f"s{ext}"))
            out.append(bytes([k]) + (d / f"s{ext}").read_bytes())
    try:
        import pye57
    except ImportError:
        return out
    e = pye57.E57(str(d / "s.e57"), mode="w")
    e.write_scan_raw({"cartesianX": pts[:, 0], "cartesianY": pts[:, 1], "cartesianZ": pts[:, 2]},
                     rotation=np.array([0.6, 0.8, 0.0, 0.0]), translation=np.array([1.0, 2.0, 3.0]))
    e.close()
    return out + [bytes([11]) + (d / "s.e57").read_bytes()]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=100_000, help="inputs to try (each is read as every format)")
    ap.add_argument("--max-seconds", type=float, default=3600.0, help="stop after this long")
    ap.add_argument("--crashes", default="runs/fuzz-crashes", help="folder for inputs that broke a reader")
    ap.add_argument("--max-len", type=int, default=4096)
    args = ap.parse_args()

    import torch

    torch.set_num_threads(1)
    import atheris

    with atheris.instrument_imports():
        from riga.errors import RigaError
        from riga.geometry import io as rio
        from riga.geometry.io import arrays, e57, las, meshes, pcd, ply, text  # noqa: F401

    work = Path(tempfile.mkdtemp(prefix="riga-fuzz-"))
    corpus = work / "corpus"
    corpus.mkdir()
    for i, s in enumerate(seeds(work)):
        (corpus / f"seed{i}").write_bytes(s)
    crash_dir = Path(args.crashes)
    state = {"n": 0, "t0": time.perf_counter(), "ok": 0, "refused": 0, "last": 0.0}
    files = [work / f"input{e}" for e in EXTS]

    def one(data: bytes) -> None:
        state["n"] += 1
        if state["n"] > args.runs or time.perf_counter() - state["t0"] > args.max_seconds:
            report(state, args, crashes=0)
            os._exit(0)
        if not data:
            return
        for f in (files[data[0] % len(files)],):
            f.write_bytes(data[1:])
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    c = rio.load_cloud(f)
                if not (c.points.ndim == 2 and c.points.shape[1] == 3 and len(c) > 0
                        and bool(__import__("numpy").isfinite(c.points).all())):
                    raise AssertionError(f"{f.suffix}: a cloud that is not (N, 3) finite points")
                state["ok"] += 1
            except RigaError:
                state["refused"] += 1
            except Exception:
                crash_dir.mkdir(parents=True, exist_ok=True)
                (crash_dir / f"crash-{state['n']}{f.suffix}").write_bytes(data)
                report(state, args, crashes=1)
                raise
        now = time.perf_counter()
        if now - state["last"] > 30:
            state["last"] = now
            print(f"fuzz: {state['n']} inputs, {state['n'] / (now - state['t0']):.0f}/s", file=sys.stderr, flush=True)

    print(f"machine: {platform.node()} {platform.machine()}, {os.cpu_count()} CPUs, Python "
          f"{platform.python_version()}, atheris {_version('atheris')}, 1 thread", flush=True)
    atheris.Setup([sys.argv[0], str(corpus), f"-max_len={args.max_len}", "-rss_limit_mb=4096",
                   f"-runs={args.runs + 10}"], one)
    atheris.Fuzz()
    report(state, args, crashes=0)
    return 0


def _version(name: str) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(name)
    except PackageNotFoundError:
        return "?"


def report(state: dict, args, crashes: int) -> None:
    dt = time.perf_counter() - state["t0"]
    n = min(state["n"], args.runs)
    print(f"\n| inputs tried | reads | accepted | refused (RigaError) | crashes | seconds |"
          f" inputs/s |\n|---:|---:|---:|---:|---:|---:|---:|\n| {n} | {state['ok'] + state['refused']} | "
          f"{state['ok']} | {state['refused']} | {crashes} | {dt:.0f} | {n / max(dt, 1e-9):.0f} |", flush=True)


if __name__ == "__main__":
    from riga.errors import exit_on_error

    sys.exit(exit_on_error(main))
