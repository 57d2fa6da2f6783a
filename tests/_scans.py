"""Small virtual-scanner scan folders shared by the batch, map and Ray tests (built once per session)."""

from __future__ import annotations

import functools
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


@functools.lru_cache(maxsize=None)
def sequence(n: int = 5, move: bool = False, seed: int = 3):
    from riga.data.sequence import make_scan_sequence

    return make_scan_sequence(seed, n_fragments=n, views=3, max_points=2500, step_deg=30.0, move=move)


def scan_folder(base: Path, n: int = 5, move: bool = False) -> Path:
    folder = base / f"scans-{n}-{'moved' if move else 'still'}"
    if not folder.is_dir():
        seq = sequence(n, move)
        seq.save(folder)
        np.savetxt(folder / "sensors.txt", seq.sensors)
    return folder


def riga_cli(*args: str, **kw) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), RIGA_THREADS="1")
    return subprocess.run([sys.executable, "-m", "riga.cli", *args], capture_output=True, text=True, env=env,
                          timeout=kw.pop("timeout", 300), **kw)


def popen_cli(*args: str) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), RIGA_THREADS="1")
    return subprocess.Popen([sys.executable, "-m", "riga.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
