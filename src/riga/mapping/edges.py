"""Which pairs become pose-graph edges: sequence neighbours (odometry) plus loop-closure
candidates, chosen ``all`` (every other pair), ``window:K`` (pairs up to K apart in the
sequence) or ``spatial:R`` (pairs whose centroids lie within R metres under the
odometry-only poses: for long sequences, where all pairs would be quadratic)."""

from __future__ import annotations

import math

import numpy as np

from riga.errors import InputError

MAX_LOOP_RADIUS = 1e6


def parse_loops(spec: str, n: int) -> tuple[str, float]:
    """``auto`` (``all`` up to 15 scans, else ``spatial:3``), ``all``, ``none``, ``window:K``
    (K an integer >= 1), ``spatial:R`` (R a finite distance in (0, 1e6])."""
    if spec == "auto":
        return ("all", 0.0) if n <= 15 else ("spatial", 3.0)
    name, _, arg = spec.partition(":")
    if name in ("all", "none") and not arg:
        return name, 0.0
    if name == "window":
        if not arg.strip().isdigit() or not 1 <= int(arg) <= 10**9:
            raise InputError(f"--loops {spec!r}: window needs a whole number of scans >= 1, e.g. window:3")
        return name, float(int(arg))
    if name == "spatial":
        try:
            v = float(arg)
        except ValueError:
            raise InputError(f"--loops {spec!r}: spatial needs a distance, e.g. spatial:3") from None
        if not (math.isfinite(v) and 0 < v <= MAX_LOOP_RADIUS):
            raise InputError(f"--loops {spec!r}: the distance must be a finite number in (0, {MAX_LOOP_RADIUS:g}]")
        return name, v
    raise InputError(f"--loops {spec!r}: use auto, all, none, window:K or spatial:R")


def odometry_pairs(n: int) -> list[tuple[int, int]]:
    """(target, source) = (k, k+1): fragment k+1 registered into fragment k."""
    return [(k, k + 1) for k in range(n - 1)]


def loop_pairs(n: int, mode: str, value: float, centroids: np.ndarray | None = None) -> list[tuple[int, int]]:
    """(target i, source j) loop-closure candidates, i < j, non-neighbours.

    centroids: (n, 3) fragment centroids in the odometry-chained frame (for ``spatial``).
    """
    cand = [(i, j) for i in range(n) for j in range(i + 2, n)]
    if mode == "all":
        return cand
    if mode == "none":
        return []
    if mode == "window":
        return [(i, j) for i, j in cand if j - i <= value]
    if mode == "spatial":
        if centroids is None:
            raise InputError("spatial loop candidates need the odometry poses")
        return [(i, j) for i, j in cand if np.linalg.norm(centroids[i] - centroids[j]) <= value]
    raise InputError(f"unknown loop mode {mode!r}")
