"""`riga batch` throughput: --workers 1 against --workers 2 (and --ray on a local instance)
on the shared 3DMatch pairs, with the est.log files compared.

    PYTHONPATH=src .venv/bin/python benchmarks/batch_throughput.py [--ray] [--pairs PATH]

Each run is a fresh `python -m riga.cli batch PAIRS --out TMP` (model loading included,
as a user sees it), one torch thread per worker. Default pairs: $RIGA_DATA/3dmatch/pairs.json
(15 distinct pairs; evaluation only).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(pairs: str, out: Path, extra: list[str]) -> float:
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), RIGA_THREADS="1", OMP_NUM_THREADS="1")
    t = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "riga.cli", "batch", pairs, "--out", str(out), "--quiet", *extra],
                       env=env, capture_output=True, text=True)
    secs = time.perf_counter() - t
    if r.returncode not in (0, 3):
        raise SystemExit(r.stderr)
    print(f"  {' '.join(extra)}: {r.stdout.strip()}", file=sys.stderr)
    return secs


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    data = Path(os.environ.get("RIGA_DATA", ROOT.parent / "shared" / "data"))
    ap.add_argument("--pairs", default=str(data / "3dmatch" / "pairs.json"))
    ap.add_argument("--ray", action="store_true", help="also --ray (a local 2-CPU instance)")
    args = ap.parse_args()
    sys.path.insert(0, str(ROOT / "src"))
    from riga.batch.pairs import jobs_from_input
    from riga.machine import machine_line

    n = len(jobs_from_input(args.pairs))
    print(f"machine: {machine_line()}; {n} pairs from {args.pairs}")
    runs = [("--workers 1", ["--workers", "1"]), ("--workers 2", ["--workers", "2"])]
    if args.ray:
        runs.append(("--ray (local, 2 actors)", ["--ray", "--workers", "2"]))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, extra in runs:
            out = Path(tmp) / label.split()[0].strip("-") / label.split()[-1].strip("()")
            secs = run(args.pairs, out, extra)
            logs = {p.relative_to(out): p.read_text() for p in sorted(out.glob("*/est.log"))}
            rows.append((label, secs, logs))
    base = rows[0][2]
    print("| executor | wall s | pairs/s | speed-up | est.log equal to --workers 1 |")
    print("|---|---|---|---|---|")
    for label, secs, logs in rows:
        print(f"| {label} | {secs:.1f} | {n / secs:.3f} | {rows[0][1] / secs:.2f} | {'yes' if logs == base else 'NO'} |")
    return 0


if __name__ == "__main__":
    from riga.errors import exit_on_error

    sys.exit(exit_on_error(main))
