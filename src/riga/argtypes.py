"""Types and choices of the command line's options (standard library only).

Every number a user types is parsed by one of these: finite, in a stated range, or
refused by the parser in one line before anything is imported or read. The ranges are
printed in each option's ``--help`` (:func:`bounds`).
"""

from __future__ import annotations

import argparse
import math

SEED_MAX = 2**32  # NumPy's legacy seeding and torch.manual_seed both accept [0, 2**32)
MAX_COORDINATE = 1e12  # as riga.validate.MAX_COORDINATE: float64 keeps sub-millimetre steps below it
MAX_RESTARTS = 64  # each restart is a whole registration: 64 is an hour on a large pair
RESAMPLE_RULES = ("always", "auto")  # sampling.resample (riga.geometry.sampling.grid_rows)


def _fmt(v: float) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def bounds(lo, hi, lo_open: bool = False, hi_open: bool = False) -> str:
    return f"{'(' if lo_open else '['}{_fmt(lo)}, {_fmt(hi)}{')' if hi_open else ']'}"


def count(lo: int, hi: int):
    """An integer in [lo, hi] (decimal digits only: no 1e3, no 0x10)."""
    def parse(text: str) -> int:
        s = text.strip()
        try:
            if not s.lstrip("+-").isdigit() or len(s) > 40:
                raise ValueError
            v = int(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer in {bounds(lo, hi)}, got {text!r}") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"must be an integer in {bounds(lo, hi)}, got {v}")
        return v
    parse.__name__ = "integer"
    return parse


def seed(text: str) -> int:
    s = text.strip()
    if not s.lstrip("+-").isdigit() or len(s) > 40:
        raise argparse.ArgumentTypeError(f"must be an integer in [0, 2**32), got {text!r}")
    v = int(s)
    if not 0 <= v < SEED_MAX:
        raise argparse.ArgumentTypeError(f"must be in [0, 2**32) = [0, {SEED_MAX - 1}], got {v}")
    return v


seed.__name__ = "seed"


def real(lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False):
    """A finite number in [lo, hi], an end open where asked."""
    where = bounds(lo, hi, lo_open, hi_open)

    def parse(text: str) -> float:
        try:
            if len(text) > 100:
                raise ValueError
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number in {where}, got {text!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"must be a finite number in {where}, got {text}")
        if v < lo or v > hi or (lo_open and v == lo) or (hi_open and v == hi):
            raise argparse.ArgumentTypeError(f"must be in {where}, got {v:g}")
        return v
    parse.__name__ = "number"
    return parse


def coordinate(text: str) -> float:
    return real(-MAX_COORDINATE, MAX_COORDINATE)(text)


coordinate.__name__ = "coordinate"


# names the parsers offer, without importing the modules that define them (tests/test_cli_fast.py
# holds them equal to riga.registration.estimators.ESTIMATORS and riga.config.available_presets)
ESTIMATOR_NAMES = ("lgr", "ransac", "sc2", "svd")


def preset_names() -> list[str]:
    """The shipped presets: the YAML files in ``riga/configs``."""
    from pathlib import Path

    return sorted(p.stem for p in (Path(__file__).parent / "configs").glob("*.yaml"))
