"""What the benchmark suites share (:mod:`riga.evaluation.suites` and the suites in modules of
their own, :mod:`.lidar_suite` and :mod:`.shape_suite`): the preset and model of a run, its
output, its Markdown sections and the untimed warm-up. ``args`` is a
:class:`riga.evaluation.suites.BenchmarkOptions` (not imported: the suites import this module)."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

LIDAR_GAPS = (2, 4, 8, 12, 24, 32, 40, 48)  # scans apart
LIDAR_METHODS = ("riga", "fpfh-ransac", "fpfh-sc2", "kiss-matcher")


def preset_for(args, default: str) -> str:
    if args.preset:
        return args.preset
    from riga.config import available_presets

    if default not in available_presets():
        warnings.warn(f"preset {default!r} is not available here; using 'indoor'")
        return "indoor"
    return default


def make_registrator(preset: str, weights, seed: int):
    from riga.pipeline import Registrator

    return Registrator(preset, weights=weights, seed=seed)


def baseline_voxel(args, registrator, fallback: float) -> float:
    if args.baseline_voxel is not None:
        return float(args.baseline_voxel)
    v = registrator.config.sampling.voxel_size if registrator is not None else 0.0
    return float(v) if v and v > 0 else float(fallback)


@dataclass
class SuiteOutput:
    markdown: str
    payload: dict
    files: list[Path] = field(default_factory=list)


def section(title: str, lines: Sequence[str]) -> str:
    return f"## {title}\n\n" + "".join(f"{ln}\n" for ln in lines) + "\n"


def common_lines(args, registrator, machine: str) -> list[str]:
    lines = [f"Machine: {machine}."]
    if registrator is not None:
        w = registrator.weights_path
        lines.append(f"RIGA config: `{registrator.config.name}`; weights: "
                     + (f"`{w}` (sha256 {registrator.weights_sha256[:12]}…)" if w else "untrained (seeded)")
                     + f"; seed {args.seed}.")
    return lines


def warm_up(methods, pair) -> None:
    """One untimed run of every method (imports, allocator, thread pools) on a copy of ``pair``:
    methods that share work per pair (one description for the RIGA estimators, one FPFH for
    the FPFH baselines) recognise the pair itself, so on the pair the timed run would reuse
    the warm-up's work and report its seconds."""
    import copy

    twin = copy.copy(pair)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for m in methods:
            m.run(twin)
