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


def assert_same_est_log(a: str, b: str, atol: float = 1e-6) -> None:
    """Two est.log texts of the same batch run in different processes: the same pairs in the
    same order, poses equal to ``atol``. The last printed digit (1e-9) may differ: ICP stops
    within its own tolerance, and summation order follows each process's thread count (seen
    on 2026-12-17 in a pose that sits on a rounding boundary)."""
    la, lb = a.splitlines(), b.splitlines()
    assert len(la) == len(lb)
    for x, y in zip(la, lb):
        if len(x.split()) == 3:  # "i j n" header of a pose
            assert x.split() == y.split()
        else:
            assert np.allclose(np.array(x.split(), float), np.array(y.split(), float), rtol=0, atol=atol), (x, y)
