"""3DMatch / 3DLoMatch registration-recall evaluator over folders of ``est.log`` files.

Layout: ``<gt_dir>/<scene>/gt.log`` + ``gt.info`` for every scene (the benchmark folder,
e.g. ``benchmarks/3DMatch``) and ``<est_dir>/<scene>/est.log`` with one record ``i j n``
+ 4×4 per estimated pair, the matrix mapping fragment j into fragment i (same direction
as gt.log).

Protocols (:data:`PROTOCOLS`, pick with ``protocol=``; the individual options override):

``"predator"`` (default) -- Predator's ``benchmark()`` as CoFiNet and others ran it. It
reproduces every per-scene recall, mean recall, mean RRE and mean RTE of CoFiNet's
published ``result`` files for 3DMatch and 3DLoMatch (see tests/test_evaluate.py):

* success if the information-matrix residual ``≤ 0.2²`` (``inclusive=True``);
* ``drop_first=True``: the gt.log pair at index 0 of every scene is dropped (it is not
  scored and not counted: Predator marks evaluated pairs with ``gt_mask[i, j] = idx``
  and tests ``> 0``), so 3DLoMatch counts 1,719 instead of 1,726 pairs;
* only non-consecutive pairs (``j − i > 1``) count; recall = successes / counted gt pairs
  (missing estimates count as failures), then the unweighted mean over scenes;
* RRE (degrees) and RTE (metres): *median* over the scene's successful pairs, then the
  mean of those medians over scenes; rotations used as given (no re-orthonormalisation).

``"official"`` -- the 3DMatch toolbox: as predator but keeps index 0 (1,279 / 1,726 pairs).
``"geotransformer"`` -- strict ``< 0.2²``, keeps index 0.

The 3DLoMatch home_md pair (23, 25) has an all-zero information matrix; its residual is
NaN and it always fails, in every protocol (as in all reference code).

Rigid motions only: an est.log matrix that is not a proper rigid motion to
:data:`RIGID_TOLERANCE` (``max |RᵀR − I| ≤ 0.01``, ``det R > 0``, last row ``0 0 0 1``) is
**counted as a failure** (a scaled or mirrored "pose" is a wrong answer; the run goes on
and reports how many, ``SceneResult.n_not_rigid``). A gt.log matrix that is not is
**refused** (InputError): the ground truth is corrupt. The published gt.log rotations
deviate by at most 5e-4.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from riga.errors import InputError
from riga.data.logio import LogRecord, read_info, read_log
from riga.evaluation.options import add_evaluate_arguments  # noqa: F401 (re-exported)
from riga.evaluation.metrics import (
    feature_match_recall,
    registration_success,
    relative_rotation_error,
    relative_translation_error,
    transformation_residual,
)

__all__ = [
    "RecallProtocol",
    "PROTOCOLS",
    "SceneResult",
    "BenchmarkResult",
    "SceneFeatureMatching",
    "FeatureMatchingResult",
    "evaluate_scene",
    "evaluate_registration_recall",
    "aggregate_feature_matching",
    "add_evaluate_arguments",
    "run_evaluate",
]


@dataclass(frozen=True)
class RecallProtocol:
    """Options of a registration-recall protocol (see the module docstring)."""

    name: str
    inclusive: bool = True  # residual <= thr² (True) or < thr² (False)
    drop_first: bool = False  # Predator's index-0 quirk
    rmse_threshold: float = 0.2  # metres
    min_gap: int = 1  # count pairs with j - i > min_gap


PROTOCOLS: dict[str, RecallProtocol] = {
    "predator": RecallProtocol("predator", inclusive=True, drop_first=True),
    "official": RecallProtocol("official", inclusive=True, drop_first=False),
    "geotransformer": RecallProtocol("geotransformer", inclusive=False, drop_first=False),
}


RIGID_TOLERANCE = 0.01  # max |R^T R - I|: the published gt.log rotations reach 5.1e-4
MAX_RMSE_THRESHOLD = 100.0  # metres (riga.evaluation.options)


def rigid_problem(T: np.ndarray, tol: float = RIGID_TOLERANCE) -> str | None:
    """Why (4, 4) ``T`` is not a proper rigid motion to ``tol``, or None when it is one."""
    R = T[:3, :3]
    with np.errstate(over="ignore", invalid="ignore"):  # entries near 1e308: the product is inf or nan
        dev = float(np.abs(R.T @ R - np.eye(3)).max())
    if not dev <= tol:  # a nan deviation is no rigid motion either
        return f"its rotation block is not orthonormal (RᵀR differs from I by up to {dev:.3g} > {tol:g}: scaled or sheared)"
    if not np.linalg.det(R) > 0:
        return "its rotation block is a reflection (det R < 0)"
    if not np.abs(T[3] - np.array([0.0, 0.0, 0.0, 1.0])).max() <= 1e-6:
        return f"its last row is {T[3].tolist()}, not 0 0 0 1"
    return None


def _fmt(x: float, digits: int = 3) -> str:
    return "nan" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def _num(x: float) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


@dataclass
class SceneResult:
    """Registration recall of one scene.

    Attributes:
        name: scene folder name.
        recall: successes / ``n``.
        rre: median RRE (degrees) over successful pairs (NaN if none succeeded).
        rte: median RTE (metres) over successful pairs (NaN if none).
        n: number of ground-truth pairs counted (non-consecutive, minus index 0 when
           ``drop_first``).
        n_success: number of successful pairs.
        n_estimated: counted pairs that had an estimate in est.log.
        flags: per est.log record, in file order, Predator's flag: 0 success, 1 failure,
           2 not counted (consecutive, index 0 under ``drop_first``, or not in gt.log).
        n_not_rigid: counted estimates that were not rigid motions (failures, see the module doc).
    """

    name: str
    recall: float
    rre: float
    rte: float
    n: int
    n_success: int = 0
    n_estimated: int = 0
    flags: list[int] = field(default_factory=list, repr=False)
    n_not_rigid: int = 0
    # median RRE (degrees) a perfect estimate (est = gt) gets over the counted pairs: the
    # published gt rotations are orthonormal only to ~1e-4, so RRE cannot go below this
    rre_floor: float = float("nan")

    @property
    def precision(self) -> float:
        """Successes / counted pairs that had an estimate (Predator's "prec.")."""
        return self.n_success / self.n_estimated if self.n_estimated else 0.0

    def to_dict(self) -> dict:
        return {"recall": _num(self.recall), "rre": _num(self.rre), "rte": _num(self.rte), "n": self.n,
                "not_rigid": self.n_not_rigid}


@dataclass
class BenchmarkResult:
    """Per-scene results and their unweighted means over scenes.

    ``mean_rre`` / ``mean_rte`` average the per-scene medians over the scenes that have at
    least one success (Predator would print NaN if a scene had none).
    """

    scenes: dict[str, SceneResult]
    mean_recall: float
    mean_rre: float
    mean_rte: float
    protocol: RecallProtocol = field(default_factory=lambda: PROTOCOLS["predator"])

    @property
    def n_pairs(self) -> int:
        return sum(s.n for s in self.scenes.values())

    def to_dict(self) -> dict:
        return {
            "scenes": {k: v.to_dict() for k, v in self.scenes.items()},
            "mean_recall": _num(self.mean_recall),
            "mean_rre": _num(self.mean_rre),
            "mean_rte": _num(self.mean_rte),
            "mean_rre_floor": _num(self.mean_rre_floor),
            "not_rigid": self.n_not_rigid,
        }

    @property
    def n_not_rigid(self) -> int:
        return sum(s.n_not_rigid for s in self.scenes.values())

    def to_json(self, **kw) -> str:
        """JSON ``{"scenes": {name: {"recall","rre","rte","n"}}, "mean_recall","mean_rre","mean_rte"}``
        (NaN written as null)."""
        return json.dumps(self.to_dict(), **kw)

    def to_markdown(self, digits: int = 3) -> str:
        """A Markdown table: one row per scene, then the mean row."""
        p = self.protocol
        rows = [
            f"Protocol: {p.name} (RMSE² {'≤' if p.inclusive else '<'} {p.rmse_threshold}², "
            f"drop index 0: {'yes' if p.drop_first else 'no'}); RRE/RTE: median over successful "
            "pairs per scene, mean over scenes.",
            "",
            "| Scene | Recall | RRE (°) | RTE (m) | Pairs |",
            "|---|---:|---:|---:|---:|",
        ]
        for s in self.scenes.values():
            rows.append(f"| {s.name} | {_fmt(s.recall, digits)} | {_fmt(s.rre, digits)} | "
                        f"{_fmt(s.rte, digits)} | {s.n} |")
        rows.append(f"| **Mean** | {_fmt(self.mean_recall, digits)} | {_fmt(self.mean_rre, digits)} | "
                    f"{_fmt(self.mean_rte, digits)} | {self.n_pairs} |")
        rows += ["", f"RRE floor: {_fmt(self.mean_rre_floor, digits)}° (mean over scenes of the median RRE of "
                 "est = gt): the ground-truth rotations are not exactly orthonormal and are used as "
                 "published, so no estimate scores below it."]
        if self.n_not_rigid:
            rows += ["", f"{self.n_not_rigid} est.log matrices are not rigid motions (RᵀR differs from I by more "
                     f"than {RIGID_TOLERANCE:g}, a reflection, or a last row other than 0 0 0 1): counted as failures."]
        return "\n".join(rows) + "\n"

    @property
    def mean_rre_floor(self) -> float:
        return _nanmean([s.rre_floor for s in self.scenes.values()])


def _resolve(protocol: str | RecallProtocol, **overrides) -> RecallProtocol:
    if isinstance(protocol, str):
        if protocol not in PROTOCOLS:
            raise InputError(f"unknown protocol {protocol!r}; use one of {sorted(PROTOCOLS)}")
        protocol = PROTOCOLS[protocol]
    over = {k: v for k, v in overrides.items() if v is not None}
    if not over:
        return protocol
    d = {**protocol.__dict__, **over}
    changed = [k for k in over if getattr(protocol, k) != over[k]]
    if changed:
        d["name"] = protocol.name + "+" + ",".join(f"{k}={over[k]}" for k in changed)
    return RecallProtocol(**d)


def evaluate_scene(
    name: str,
    gt: Sequence[LogRecord],
    gt_info: Sequence,
    est: Sequence[LogRecord],
    protocol: RecallProtocol = PROTOCOLS["predator"],
) -> SceneResult:
    """Score one scene's estimates against its ground truth (see the module docstring).

    Args:
        name: scene name (for messages and the result).
        gt: gt.log records; gt_info: gt.info records in the same order.
        est: est.log records (any order; pairs not in the counted gt set are ignored).
        protocol: a :class:`RecallProtocol`.
    Raises:
        InputError: gt.log and gt.info disagree, or est.log repeats a pair.
    """
    if len(gt) != len(gt_info):
        raise InputError(f"scene {name}: gt.log has {len(gt)} records but gt.info has {len(gt_info)}")
    counted: dict[tuple[int, int], int] = {}
    for idx, (g, inf) in enumerate(zip(gt, gt_info)):
        if (g.i, g.j) != (inf.i, inf.j):
            raise InputError(
                f"scene {name}: record {idx} is pair ({g.i}, {g.j}) in gt.log but ({inf.i}, {inf.j}) in gt.info"
            )
        problem = rigid_problem(g.matrix)
        if problem is not None:
            raise InputError(f"scene {name}: gt.log record {idx} (pair {g.i} {g.j}) is not a rigid motion: {problem}")
        if g.j - g.i > protocol.min_gap and not (protocol.drop_first and idx == 0):
            counted[(g.i, g.j)] = idx
    seen: set[tuple[int, int]] = set()
    rre, rte = [], []
    n_est = 0
    not_rigid = 0
    flags: list[int] = []
    for e in est:
        key = (e.i, e.j)
        if key in seen:
            raise InputError(f"scene {name}: est.log has pair ({e.i}, {e.j}) more than once")
        seen.add(key)
        idx = counted.get(key)
        if idx is None:
            flags.append(2)
            continue
        n_est += 1
        if rigid_problem(e.matrix) is not None:  # a scaled or mirrored "pose": a failed registration
            not_rigid += 1
            flags.append(1)
            continue
        Tg = gt[idx].matrix
        err = transformation_residual(Tg, e.matrix, gt_info[idx].info)
        if registration_success(err, protocol.rmse_threshold, protocol.inclusive):
            rre.append(relative_rotation_error(Tg[:3, :3], e.matrix[:3, :3]))
            rte.append(relative_translation_error(Tg[:3, 3], e.matrix[:3, 3]))
            flags.append(0)
        else:
            flags.append(1)
    n = len(counted)
    good = len(rre)
    return SceneResult(
        name=name,
        recall=good / n if n else float("nan"),
        rre=float(np.median(rre)) if rre else float("nan"),
        rte=float(np.median(rte)) if rte else float("nan"),
        n=n,
        n_success=good,
        n_estimated=n_est,
        flags=flags,
        n_not_rigid=not_rigid,
        rre_floor=float(np.median([relative_rotation_error(gt[i].matrix[:3, :3], gt[i].matrix[:3, :3])
                                   for i in counted.values()])) if counted else float("nan"),
    )


def _nanmean(v: Sequence[float]) -> float:
    a = np.asarray([x for x in v if math.isfinite(x)], dtype=np.float64)
    return float(a.mean()) if a.size else float("nan")


def evaluate_registration_recall(
    gt_dir: str | os.PathLike,
    est_dir: str | os.PathLike,
    *,
    protocol: str | RecallProtocol = "predator",
    inclusive: bool | None = None,
    drop_first: bool | None = None,
    rmse_threshold: float | None = None,
) -> BenchmarkResult:
    """Registration recall of a folder of per-scene ``est.log`` against a benchmark folder.

    Defaults are the ``"predator"`` protocol (``inclusive=True``: residual ≤ 0.2²;
    ``drop_first=True``: Predator's index-0 quirk; ``j − i > 1``; per-scene median
    RRE/RTE over successes, mean over scenes), which reproduces CoFiNet's published
    3DMatch/3DLoMatch results. Pass ``inclusive`` / ``drop_first`` / ``rmse_threshold`` to
    override single options, or ``protocol="official"`` / ``"geotransformer"``.

    Args:
        gt_dir: folder with ``<scene>/gt.log`` and ``<scene>/gt.info`` (scenes = its
            subfolders that contain a gt.log, sorted by name).
        est_dir: folder with ``<scene>/est.log`` for every scene of ``gt_dir``.
    Raises:
        InputError: missing folders/files, malformed records, a scene missing in est_dir.
    """
    from riga import validate

    rmse_threshold = validate.real(rmse_threshold, "rmse threshold", minimum=0.0, strict=True, allow_none=True,
                                   maximum=MAX_RMSE_THRESHOLD)
    proto = _resolve(protocol, inclusive=inclusive, drop_first=drop_first, rmse_threshold=rmse_threshold)
    gt_dir, est_dir = Path(gt_dir), Path(est_dir)
    if not gt_dir.is_dir():
        raise InputError(f"benchmark folder not found: {gt_dir}")
    if not est_dir.is_dir():
        raise InputError(f"estimate folder not found: {est_dir}")
    scenes = sorted(d.name for d in gt_dir.iterdir() if d.is_dir())
    if not scenes:
        raise InputError(f"{gt_dir} has no scene folders (expected <scene>/gt.log, gt.info)")
    results: dict[str, SceneResult] = {}
    for s in scenes:
        for f in ("gt.log", "gt.info"):
            if not (gt_dir / s / f).is_file():
                raise InputError(f"scene {s}: {gt_dir / s / f} is missing")
        est_path = est_dir / s / "est.log"
        if not est_path.is_file():
            raise InputError(f"scene {s} is missing in the estimate folder: {est_path} not found")
        results[s] = evaluate_scene(
            s, read_log(gt_dir / s / "gt.log"), read_info(gt_dir / s / "gt.info"), read_log(est_path), proto
        )
    return BenchmarkResult(
        scenes=results,
        mean_recall=float(np.mean([r.recall for r in results.values()])),
        mean_rre=_nanmean([r.rre for r in results.values()]),
        mean_rte=_nanmean([r.rte for r in results.values()]),
        protocol=proto,
    )


# --------------------------------------------------------------------------- IR / FMR


@dataclass
class SceneFeatureMatching:
    """Mean inlier ratio and feature-match recall of one scene over its ``n`` pairs."""

    name: str
    ir: float
    fmr: float
    n: int


@dataclass
class FeatureMatchingResult:
    """Per-scene IR/FMR and their unweighted means over scenes."""

    scenes: dict[str, SceneFeatureMatching]
    mean_ir: float
    mean_fmr: float
    std_ir: float = float("nan")
    std_fmr: float = float("nan")

    def to_dict(self) -> dict:
        return {
            "scenes": {k: {"ir": v.ir, "fmr": v.fmr, "n": v.n} for k, v in self.scenes.items()},
            "mean_ir": self.mean_ir,
            "mean_fmr": self.mean_fmr,
        }


def aggregate_feature_matching(
    inlier_ratios: Mapping[str, Sequence[float]], *, threshold: float = 0.05, inclusive: bool = False
) -> FeatureMatchingResult:
    """IR and FMR per scene, then the unweighted mean over scenes (Predator / paper rule).

    Args:
        inlier_ratios: scene name -> (P,) per-pair inlier ratios.
        threshold: FMR inlier-ratio threshold (0.05).
        inclusive: False -> IR > 0.05 (paper / Predator); True -> IR ≥ 0.05 (GeoTransformer).
    """
    scenes = {}
    for name, irs in inlier_ratios.items():
        a = np.asarray(irs, dtype=np.float64).reshape(-1)
        scenes[name] = SceneFeatureMatching(
            name, float(a.mean()) if a.size else float("nan"), feature_match_recall(a, threshold, inclusive), int(a.size)
        )
    ir = [s.ir for s in scenes.values()]
    fmr = [s.fmr for s in scenes.values()]
    return FeatureMatchingResult(
        scenes,
        _nanmean(ir),
        float(np.mean(fmr)) if fmr else float("nan"),
        float(np.nanstd(ir)) if ir else float("nan"),
        float(np.std(fmr)) if fmr else float("nan"),
    )


# --------------------------------------------------------------------------- CLI glue


def run_evaluate(args: argparse.Namespace) -> int:
    """Run the evaluation for parsed ``args``; print the table (or JSON); return 0.

    Raises:
        InputError: bad folders or files.
    """
    res = evaluate_registration_recall(
        args.gt,
        args.est,
        protocol=getattr(args, "protocol", "predator"),
        inclusive=False if getattr(args, "exclusive", False) else None,
        drop_first=getattr(args, "drop_first", None),
        rmse_threshold=getattr(args, "rmse_threshold", None),
    )
    if res.n_not_rigid:
        import warnings

        warnings.warn(f"{res.n_not_rigid} est.log matrices are not rigid motions: counted as failures")
    sys.stdout.write(res.to_json(indent=2) + "\n" if args.json else res.to_markdown())
    return 0
