"""``riga benchmark``: the paper's tables on the data at hand, RIGA beside the baselines.

Every method goes through ONE code path (:func:`run_pairs`): a :class:`Method` turns a
:class:`~riga.data.pair.RegistrationPair` into a :class:`MethodOutput` (estimate,
correspondences, seconds), and :func:`score_pair` turns that into a :class:`PairResult`
with the same metrics for every method. Methods: RIGA with each estimator
(``riga-ransac``, ``riga-lgr``, ``riga-svd``, ``riga-sc2``), Open3D FPFH + RANSAC (``fpfh-ransac``),
FPFH + SC² consensus (``fpfh-sc2``) and
point-to-plane ICP from the identity (``icp``, whose correspondences are its final
correspondence set).

Suites (``--suite``):

* ``real-scans`` (default): the 16 real pairs of ``3dmatch/pairs.json`` (voxelised ones
  only unless ``--include-raw``), original and moved by ``--motions K`` seeded random
  motions per pair ("rotated"). Per method, benchmark (3DMatch / 3DLoMatch) and variant:
  IR (0.1 m), FMR (IR > 5 %), RR (RMSE₁ over the source points < 0.2 m, the rotated
  benchmark's criterion, used for both variants), RR (gt.info: the official residual
  ≤ 0.2², for pairs of the benchmark's gt.log with j − i > 1; moved estimates are mapped
  back to the original frames first), RRE/RTE (median over the successful pairs of a
  scene, mean over scenes). Plus the #samples sweep of Tables 3–4 / Fig. 6 for RIGA.
* ``objects``: Table 1's four settings on real meshes (and ModelNet40 HDF5).
* ``runtime``: Table A1 (description / registration / total seconds per pair).
* ``ablations``: the real-scans metrics of several checkpoints.
* ``threedmatch`` / ``kitti``: the full data sets in their public layouts.

Outputs: ``<out>/<suite>.md``, ``<out>/<suite>.json`` and, for real-scans,
``<out>/ir_vs_samples.png``.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import time
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Sequence

import numpy as np

from riga.data.pair import RegistrationPair
from riga.errors import InputError
from riga.evaluation.evaluate import aggregate_feature_matching
from riga.evaluation.metrics import (
    inlier_ratio,
    kitti_success,
    registration_success,
    relative_rotation_error,
    relative_translation_error,
    rmse_rms,
    transformation_residual,
)
from riga.geometry.se3 import inverse_transform

__all__ = [
    "SUITES",
    "METHODS",
    "MethodOutput",
    "PairResult",
    "Method",
    "RigaMethod",
    "FpfhRansacMethod",
    "FpfhSc2Method",
    "IcpMethod",
    "sample_by_confidence",
    "score_pair",
    "run_pairs",
    "summarize",
    "add_benchmark_arguments",
    "run_benchmark",
]

SUITES = ("real-scans", "objects", "runtime", "ablations", "threedmatch", "kitti")
METHODS = ("riga-ransac", "riga-lgr", "riga-svd", "riga-sc2", "fpfh-ransac", "fpfh-ransac-icp", "fpfh-sc2", "icp")
METHOD_LABELS = {
    "riga-ransac": "RIGA + RANSAC",
    "riga-lgr": "RIGA + LGR",
    "riga-svd": "RIGA + SVD",
    "riga-sc2": "RIGA + SC²",
    "fpfh-ransac": "FPFH + RANSAC",
    "fpfh-ransac-icp": "FPFH + RANSAC + ICP",
    "fpfh-sc2": "FPFH + SC²",
    "icp": "ICP (point-to-plane, identity)",
}
DEFAULT_SAMPLES = (5000, 2500, 1000, 500, 250)
OBJECT_SETTINGS = (("unseen", 45.0), ("unseen", 180.0), ("noise", 45.0), ("noise", 180.0))
OBJECT_DIRS = ("scanned-and-cad-models", "modelnet40-meshes")
MESH_SUFFIXES = (".obj", ".off", ".ply", ".stl")


# --------------------------------------------------------------------------- methods


@dataclass
class MethodOutput:
    """What every method produces for one pair.

    transformation: (4, 4) estimate mapping source into target.
    source_points / target_points: (C, 3) its correspondences; confidence: (C,) or None.
    """

    transformation: np.ndarray
    source_points: np.ndarray
    target_points: np.ndarray
    description_s: float
    registration_s: float
    confidence: np.ndarray | None = None
    extra: dict = field(default_factory=dict)

    @property
    def total_s(self) -> float:
        return self.description_s + self.registration_s


class Method:
    """A registration method: ``name`` and ``run(pair) -> MethodOutput``."""

    name: str = "method"
    label: str = "method"

    def run(self, pair: RegistrationPair) -> MethodOutput:  # pragma: no cover - interface
        raise NotImplementedError


def _once_per_pair(cache: dict | None, pair: RegistrationPair, compute):
    """``compute()`` once per pair for the methods sharing ``cache`` -> (result, from the cache?).

    The cache keeps the pair itself (compared with ``is``), so a later pair cannot be mistaken
    for a freed one whose id it reuses.
    """
    if cache is not None and cache.get("pair") is pair:
        return cache["result"], True
    result = compute()
    if cache is not None:
        cache.update(pair=pair, result=result)
    return result, False


class RigaMethod(Method):
    """RIGA through :meth:`Registrator.register` with one estimator.

    Methods sharing a ``cache`` (a dict) describe and match each pair once; the other
    estimators re-estimate from the same correspondences (``Registrator.reestimate``), so
    their timings share the description and matching and differ in the estimation.
    """

    def __init__(self, registrator, estimator: str = "ransac", name: str | None = None, label: str | None = None,
                 cache: dict | None = None):
        self.registrator = registrator
        self.estimator = estimator
        self.name = name or f"riga-{estimator}"
        self.label = label or METHOD_LABELS.get(self.name, self.name)
        if label is None and registrator.config.estimator.icp:
            self.label += " + ICP"  # the preset refines every estimate with ICP
        self.cache = cache

    def run(self, pair: RegistrationPair) -> MethodOutput:
        res, cached = _once_per_pair(self.cache, pair, lambda: self.registrator.register(
            pair.source, pair.target, estimator=self.estimator))
        if cached:
            res = self.registrator.reestimate(res, self.estimator)
        return MethodOutput(
            np.asarray(res.transformation, dtype=np.float64), res.source_points, res.target_points,
            res.timings.description_s, res.timings.registration_s, np.asarray(res.confidence, dtype=np.float64),
            {"num_inliers": res.num_inliers, "fitness": res.fitness, "success_indicator": res.success},
        )


class FpfhRansacMethod(Method):
    """Open3D FPFH + RANSAC; with ``icp_thresholds`` refined by the same coarse-to-fine
    point-to-plane ICP as a RIGA preset (so "+ ICP" rows compare like with like).

    Methods sharing a ``cache`` (a dict) run FPFH + RANSAC once per pair.
    """

    def __init__(self, voxel_size: float, seed: int = 0, icp_thresholds=None, icp_iterations: int = 30,
                 cache: dict | None = None):
        self.voxel_size = float(voxel_size)
        self.seed = int(seed)
        self.icp_thresholds = None if icp_thresholds is None else [float(x) for x in icp_thresholds]
        self.icp_iterations = int(icp_iterations)
        self.cache = cache
        self.name = "fpfh-ransac" if self.icp_thresholds is None else "fpfh-ransac-icp"
        self.label = METHOD_LABELS[self.name]

    def run(self, pair: RegistrationPair) -> MethodOutput:
        from riga.evaluation.baselines import fpfh_ransac
        from riga.registration.estimators import refine_icp

        b, _ = _once_per_pair(self.cache, pair,
                              lambda: fpfh_ransac(pair.source, pair.target, self.voxel_size, self.seed))
        T, reg_s, extra = b.transformation, b.registration_s, dict(b.extra)
        if self.icp_thresholds is not None:
            t = time.perf_counter()
            (sp, _), (tp, tn) = b.prepared  # the clouds FPFH + RANSAC ran on
            T = refine_icp(sp, tp, tn, T, self.icp_thresholds, self.icp_iterations)
            reg_s += time.perf_counter() - t
            extra["icp_thresholds"] = self.icp_thresholds
        return MethodOutput(T, b.source_points, b.target_points, b.description_s, reg_s, None, extra)


class FpfhSc2Method(Method):
    """Open3D FPFH, mutual feature matches, SC² consensus (:func:`riga.evaluation.baselines.fpfh_sc2`)."""

    name = "fpfh-sc2"
    label = METHOD_LABELS["fpfh-sc2"]

    def __init__(self, voxel_size: float, seed: int = 0):
        self.voxel_size = float(voxel_size)
        self.seed = int(seed)

    def run(self, pair: RegistrationPair) -> MethodOutput:
        from riga.evaluation.baselines import fpfh_sc2

        b = fpfh_sc2(pair.source, pair.target, self.voxel_size, self.seed)
        return MethodOutput(b.transformation, b.source_points, b.target_points, b.description_s,
                            b.registration_s, None, dict(b.extra))


class IcpMethod(Method):
    name = "icp"
    label = METHOD_LABELS["icp"]

    def __init__(self, voxel_size: float):
        self.voxel_size = float(voxel_size)

    def run(self, pair: RegistrationPair) -> MethodOutput:
        from riga.evaluation.baselines import icp_point_to_plane

        b = icp_point_to_plane(pair.source, pair.target, self.voxel_size)
        return MethodOutput(b.transformation, b.source_points, b.target_points, b.description_s,
                            b.registration_s, None, dict(b.extra))


# --------------------------------------------------------------------------- sampling


def sample_by_confidence(confidence: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of ``min(n, C)`` correspondences drawn without replacement, each draw with
    probability ∝ confidence among those left (all C, in order, when ``n ≥ C``).

    Efraimidis–Spirakis keys ``log(u) / w``: the top-n keys are exactly such a draw.
    Non-positive or non-finite confidences get weight 0 and are drawn only after every
    positive one (in random order).
    """
    w = np.asarray(confidence, dtype=np.float64).reshape(-1)
    C = len(w)
    n = int(n)
    if n < 0:
        raise InputError(f"number of samples must be >= 0, got {n}")
    if n >= C:
        return np.arange(C, dtype=np.int64)
    w = np.where(np.isfinite(w) & (w > 0), w, 0.0)
    u = rng.random(C)
    with np.errstate(divide="ignore"):
        keys = np.where(w > 0, np.log(u) / np.where(w > 0, w, 1.0), -np.inf)
    tie = rng.random(C)  # orders the zero-weight ones randomly
    order = np.lexsort((-tie, -keys))
    return np.sort(order[:n]).astype(np.int64)


# --------------------------------------------------------------------------- per-pair scoring


@dataclass
class PairResult:
    """Raw numbers of one (method, pair). Angles in degrees, distances in the data's units."""

    method: str
    pair: str
    scene: str
    benchmark: str
    variant: str
    num_correspondences: int
    ir: float
    rre: float
    rte: float
    rmse: float  # RMSE₁ (rms over the source points)
    success: bool  # the suite's rule (RMSE₁ < 0.2 m, KITTI: RRE < 5° and RTE < 2 m, ...)
    description_s: float
    registration_s: float
    residual_info: float | None = None  # 3DMatch RMSE₂² via gt.info (None: pair not in gt.log)
    success_info: bool | None = None
    samples: dict = field(default_factory=dict)  # #samples -> {"n", "ir", "rmse", "success", ...}

    @property
    def total_s(self) -> float:
        return self.description_s + self.registration_s

    def to_dict(self) -> dict:
        d = asdict(self)
        d["total_s"] = self.total_s
        d["samples"] = {str(k): v for k, v in self.samples.items()}
        return d


@dataclass
class GtInfo:
    """A gt.log record with its gt.info matrix: ``T`` maps fragment j into i."""

    T: np.ndarray
    info: np.ndarray


def frame_motions(pair: RegistrationPair) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) with ``pair.transform = B · T_original · A⁻¹`` (both identity for unmoved pairs)."""
    m = pair.meta or {}
    A = m.get("A")
    B = m.get("B")
    if A is not None and B is not None:
        return np.asarray(A, dtype=np.float64), np.asarray(B, dtype=np.float64)
    if m.get("rotated") in ("source", "target") and m.get("rotation") is not None:
        Q = np.eye(4)
        Q[:3, :3] = np.asarray(m["rotation"], dtype=np.float64)
        return (Q, np.eye(4)) if m["rotated"] == "source" else (np.eye(4), Q)
    return np.eye(4), np.eye(4)


def score_pair(pair: RegistrationPair, out: MethodOutput, *, method: str, benchmark: str, variant: str,
               ir_threshold: float = 0.1, rr_rule: str = "rmse", rmse_threshold: float = 0.2,
               gt: GtInfo | None = None) -> PairResult:
    """Metrics of one method's output on one pair.

    rr_rule: ``"rmse"`` (RMSE₁ over the source points < rmse_threshold) or ``"kitti"``
    (RRE < 5° and RTE < 2 m). With ``gt`` (the pair's gt.log/gt.info record), the official
    3DMatch residual is computed on the estimate mapped back to the original frames.
    """
    T_gt = np.asarray(pair.transform, dtype=np.float64)
    T = np.asarray(out.transformation, dtype=np.float64)
    src_c = np.asarray(out.source_points, dtype=np.float64).reshape(-1, 3)
    tgt_c = np.asarray(out.target_points, dtype=np.float64).reshape(-1, 3)
    ir = inlier_ratio(src_c, tgt_c, T_gt, ir_threshold)
    rre = float(relative_rotation_error(T_gt[:3, :3], T[:3, :3]))
    rte = float(relative_translation_error(T_gt[:3, 3], T[:3, 3]))
    rmse = rmse_rms(pair.source.points, T_gt, T)
    if rr_rule == "kitti":
        ok = kitti_success(rre, rte)
    elif rr_rule == "rmse":
        ok = bool(rmse < rmse_threshold)
    else:
        raise InputError(f"unknown rr_rule {rr_rule!r}")
    res = PairResult(
        method=method, pair=pair.name, scene=str((pair.meta or {}).get("scene") or ""), benchmark=benchmark,
        variant=variant, num_correspondences=int(len(src_c)), ir=ir, rre=rre, rte=rte, rmse=rmse, success=ok,
        description_s=float(out.description_s), registration_s=float(out.registration_s),
    )
    if gt is not None:
        A, B = frame_motions(pair)
        T_orig = inverse_transform(B) @ T @ A
        err = transformation_residual(gt.T, T_orig, gt.info)
        res.residual_info = None if not math.isfinite(err) else float(err)
        res.success_info = registration_success(err, 0.2, inclusive=True)
    return res


def _sweep(pair: RegistrationPair, out: MethodOutput, registrator, samples: Sequence[int], seed: int,
           ir_threshold: float, rmse_threshold: float, gt: GtInfo | None, index: int) -> dict:
    """#samples sweep: confidence-proportional sample, RANSAC on it, IR/RMSE/RR."""
    conf = out.confidence if out.confidence is not None else np.ones(len(out.source_points))
    T_gt = np.asarray(pair.transform, dtype=np.float64)
    res = {}
    for n in samples:
        rng = np.random.default_rng([int(seed), int(index), int(n)])
        idx = sample_by_confidence(conf, n, rng)
        s, t = out.source_points[idx], out.target_points[idx]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            pose = registrator.estimate(s, t, conf[idx], np.zeros(len(idx), dtype=np.int64), "ransac")
        T = pose.transformation
        rmse = rmse_rms(pair.source.points, T_gt, T)
        entry = {"n": int(len(idx)), "ir": inlier_ratio(s, t, T_gt, ir_threshold), "rmse": rmse,
                 "success": bool(rmse < rmse_threshold),
                 "rre": float(relative_rotation_error(T_gt[:3, :3], T[:3, :3])),
                 "rte": float(relative_translation_error(T_gt[:3, 3], T[:3, 3]))}
        if gt is not None:
            A, B = frame_motions(pair)
            entry["success_info"] = registration_success(
                transformation_residual(gt.T, inverse_transform(B) @ T @ A, gt.info), 0.2, inclusive=True)
        res[int(n)] = entry
    return res


@dataclass
class Job:
    """One pair to run: the pair, its benchmark/variant labels, and its gt.info record."""

    pair: RegistrationPair
    benchmark: str
    variant: str
    gt: GtInfo | None = None


def run_pairs(jobs: Sequence[Job], methods: Sequence[Method], *, ir_threshold: float = 0.1, rr_rule: str = "rmse",
              rmse_threshold: float = 0.2, samples: Sequence[int] = (), sweep_method: str = "riga-ransac",
              seed: int = 0, progress: bool = True, desc: str = "benchmark",
              on_result: Callable[[PairResult], None] | None = None) -> list[PairResult]:
    """Run every method on every job and score it: the single code path of all suites."""
    from tqdm import tqdm

    results: list[PairResult] = []
    bar = tqdm(total=len(jobs) * len(methods), desc=desc, disable=not progress, file=sys.stderr,
               unit="run", dynamic_ncols=True)
    try:
        for k, job in enumerate(jobs):
            for m in methods:
                bar.set_postfix_str(f"{m.name} {job.pair.name}"[-60:], refresh=False)
                out = m.run(job.pair)
                r = score_pair(job.pair, out, method=m.name, benchmark=job.benchmark, variant=job.variant,
                               ir_threshold=ir_threshold, rr_rule=rr_rule, rmse_threshold=rmse_threshold,
                               gt=job.gt)
                if samples and m.name == sweep_method and isinstance(m, RigaMethod):
                    r.samples = _sweep(job.pair, out, m.registrator, samples, seed, ir_threshold,
                                       rmse_threshold, job.gt, k)
                results.append(r)
                if on_result is not None:
                    on_result(r)
                bar.update(1)
    finally:
        bar.close()
    return results


# --------------------------------------------------------------------------- aggregation


def _nanmean(v: Iterable[float]) -> float:
    a = np.asarray([x for x in v if x is not None and math.isfinite(x)], dtype=np.float64)
    return float(a.mean()) if a.size else float("nan")


def summarize(results: Sequence[PairResult], fmr_threshold: float = 0.05) -> dict:
    """Aggregate a list of PairResults of one (method, benchmark, variant).

    IR, FMR, RR and RR (gt.info): per scene, then the unweighted mean over scenes
    (Predator's rule); RRE/RTE ``*_median``: median over a scene's successful pairs, then
    the mean over scenes; ``*_mean`` and ``rmse_mean``: means over all pairs (Table 1);
    seconds: means per pair. NaN where nothing is defined.
    """
    nan = float("nan")
    out: dict = {"n": len(results)}
    if not results:
        out.update(ir=nan, fmr=nan, rr=nan, rr_info=nan, n_info=0, rre_median=nan, rte_median=nan, rre_mean=nan,
                   rte_mean=nan, rmse_mean=nan, description_s=nan, registration_s=nan, total_s=nan,
                   num_correspondences=nan)
        return out
    scenes: dict[str, list[PairResult]] = {}
    for r in results:
        scenes.setdefault(r.scene, []).append(r)
    fm = aggregate_feature_matching({s: [r.ir for r in rs] for s, rs in scenes.items()}, threshold=fmr_threshold)
    out["ir"], out["fmr"] = fm.mean_ir, fm.mean_fmr
    out["rr"] = float(np.mean([np.mean([r.success for r in rs]) for rs in scenes.values()]))
    info = {s: [r.success_info for r in rs if r.success_info is not None] for s, rs in scenes.items()}
    info = {s: v for s, v in info.items() if v}
    out["rr_info"] = float(np.mean([np.mean(v) for v in info.values()])) if info else nan
    out["n_info"] = int(sum(len(v) for v in info.values()))
    for key in ("rre", "rte"):
        med = [float(np.median([getattr(r, key) for r in rs if r.success])) for rs in scenes.values()
               if any(r.success for r in rs)]
        out[f"{key}_median"] = float(np.mean(med)) if med else nan
        out[f"{key}_mean"] = float(np.mean([getattr(r, key) for r in results]))
    out["rmse_mean"] = float(np.mean([r.rmse for r in results]))
    for key in ("description_s", "registration_s", "total_s"):
        out[key] = float(np.mean([getattr(r, key) for r in results]))
    out["num_correspondences"] = float(np.mean([r.num_correspondences for r in results]))
    return out


def summarize_samples(results: Sequence[PairResult], samples: Sequence[int], fmr_threshold: float = 0.05) -> dict:
    """Per #samples: IR / FMR / RR (and RR via gt.info) with the same per-scene rule."""
    out = {}
    for n in samples:
        rows = [(r.scene, r.samples[int(n)]) for r in results if int(n) in r.samples]
        if not rows:
            continue
        scenes: dict[str, list[dict]] = {}
        for s, e in rows:
            scenes.setdefault(s, []).append(e)
        fm = aggregate_feature_matching({s: [e["ir"] for e in es] for s, es in scenes.items()},
                                        threshold=fmr_threshold)
        info = {s: [e["success_info"] for e in es if e.get("success_info") is not None] for s, es in scenes.items()}
        info = {s: v for s, v in info.items() if v}
        out[int(n)] = {
            "n_pairs": len(rows),
            "mean_samples": float(np.mean([e["n"] for _, e in rows])),
            "ir": fm.mean_ir, "fmr": fm.mean_fmr,
            "rr": float(np.mean([np.mean([e["success"] for e in es]) for es in scenes.values()])),
            "rr_info": float(np.mean([np.mean(v) for v in info.values()])) if info else float("nan"),
        }
    return out


def group_results(results: Sequence[PairResult]) -> dict[tuple[str, str, str], list[PairResult]]:
    """(benchmark, variant, method) -> results, in first-seen order."""
    g: dict[tuple[str, str, str], list[PairResult]] = {}
    for r in results:
        g.setdefault((r.benchmark, r.variant, r.method), []).append(r)
    return g


# --------------------------------------------------------------------------- formatting


def _f(x, digits: int = 3, scale: float = 1.0) -> str:
    if x is None:
        return "–"
    try:
        v = float(x)
    except (TypeError, ValueError):
        return str(x)
    return "–" if not math.isfinite(v) else f"{v * scale:.{digits}f}"


def markdown_table(header: Sequence[str], rows: Sequence[Sequence], align: Sequence[str] | None = None) -> str:
    align = align or ["---"] + ["---:"] * (len(header) - 1)
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(align) + "|"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def _methods_block(methods: Sequence[Method]) -> dict:
    """The JSON entries naming the methods of a run: ids, and the labels its tables use."""
    return {"methods": [m.name for m in methods], "method_labels": {m.name: m.label for m in methods}}


def _label(methods: Sequence[Method], name: str) -> str:
    for m in methods:
        if m.name == name:
            return m.label
    return METHOD_LABELS.get(name, name)


def registration_table(results: Sequence[PairResult], methods: Sequence[Method], fmr_threshold: float = 0.05,
                       ir_threshold: float = 0.1, kitti: bool = False) -> tuple[str, list[dict]]:
    rows, raw = [], []
    for (bench, variant, method), rs in group_results(results).items():
        s = summarize(rs, fmr_threshold)
        raw.append({"benchmark": bench, "variant": variant, "method": method, **s})
        rows.append([bench, variant, _label(methods, method), s["n"], _f(s["ir"], 1, 100), _f(s["fmr"], 1, 100),
                     _f(s["rr"], 1, 100)] + ([] if kitti else [_f(s["rr_info"], 1, 100) + f" ({s['n_info']})"])
                    + [_f(s["rre_median"], 2), _f(s["rte_median"], 3), _f(s["num_correspondences"], 0),
                       _f(s["total_s"], 2)])
    header = ["Benchmark", "Variant", "Method", "Pairs", f"IR@{ir_threshold:g} (%)", f"FMR@{fmr_threshold:g} (%)",
              "RR (%)"] + ([] if kitti else ["RR gt.info (%) (pairs)"]) + \
             ["RRE (°)", "RTE (m)", "#corr", "s/pair"]
    return markdown_table(header, rows, ["---", "---", "---"] + ["---:"] * (len(header) - 3)), raw


def samples_table(results: Sequence[PairResult], samples: Sequence[int], sweep_method: str,
                  fmr_threshold: float = 0.05) -> tuple[str, dict]:
    rows, raw = [], {}
    by: dict[tuple[str, str], list[PairResult]] = {}
    for r in results:
        if r.method == sweep_method and r.samples:
            by.setdefault((r.benchmark, r.variant), []).append(r)
    for (bench, variant), rs in by.items():
        s = summarize_samples(rs, samples, fmr_threshold)
        raw[f"{bench}/{variant}"] = {str(k): v for k, v in s.items()}
        for metric, key in (("IR (%)", "ir"), ("FMR (%)", "fmr"), ("RR (%)", "rr"), ("RR gt.info (%)", "rr_info"),
                            ("mean #corr used", "mean_samples")):
            digits, scale = (0, 1.0) if key == "mean_samples" else (1, 100.0)
            rows.append([bench, variant, metric] + [_f(s.get(int(n), {}).get(key), digits, scale) for n in samples])
    header = ["Benchmark", "Variant", "Metric"] + [str(n) for n in samples]
    return markdown_table(header, rows, ["---", "---", "---"] + ["---:"] * len(samples)), raw


def plot_ir_vs_samples(raw: dict, samples: Sequence[int], path: Path, title: str = "RIGA") -> Path:
    """Fig. 6: IR (%) against #samples, one line per benchmark/variant."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 3.8), dpi=120)
    x = np.arange(len(samples))
    for name, per in raw.items():
        y = [100 * per.get(str(n), {}).get("ir", float("nan")) for n in samples]
        ax.plot(x, y, marker="o", label=name)
    ax.set_xticks(x)
    ax.set_xticklabels([str(n) for n in samples])
    ax.set_xlabel("# samples")
    ax.set_ylabel("Inlier ratio (%)")
    ax.set_title(f"Inlier ratio vs. #samples ({title})")
    ax.grid(True, alpha=0.3)
    if raw:
        ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


# --------------------------------------------------------------------------- environment


def _versions() -> dict:
    import numpy
    import torch

    import riga

    v = {"riga": riga.__version__, "torch": torch.__version__, "numpy": numpy.__version__,
         "python": platform.python_version()}
    try:
        import open3d

        v["open3d"] = open3d.__version__
    except ImportError:
        v["open3d"] = None
    return v


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(float(x)) else None
    if isinstance(x, Path):
        return str(x)
    return x


def _model_block(registrator) -> dict:
    if registrator is None:
        return {}
    return {"config_name": registrator.config.name, "config": registrator.config.to_dict(),
            "weights": None if registrator.weights_path is None else str(registrator.weights_path),
            "weights_sha256": registrator.weights_sha256}


# --------------------------------------------------------------------------- suites


def _weights_arg(value: str | None):
    if value is None or value == "default":
        return "default"
    return None if str(value).lower() == "none" else value


def _preset_for(args, default: str) -> str:
    if args.preset:
        return args.preset
    from riga.model.config import available_presets

    if default not in available_presets():
        warnings.warn(f"preset {default!r} is not available here; using 'indoor'")
        return "indoor"
    return default


def _make_registrator(preset: str, weights, seed: int):
    from riga.registration.pipeline import Registrator

    return Registrator(preset, weights=_weights_arg(weights), seed=seed)


def _methods(names: Sequence[str], registrator, voxel: float, seed: int) -> list[Method]:
    out: list[Method] = []
    shared: dict = {}  # one description per pair for all RIGA estimators
    fpfh: dict = {}  # one FPFH + RANSAC per pair, with and without ICP
    for n in names:
        if n.startswith("riga-"):
            if registrator is not None:
                out.append(RigaMethod(registrator, n.split("-", 1)[1], cache=shared))
        elif n == "fpfh-ransac":
            out.append(FpfhRansacMethod(voxel, seed, cache=fpfh))
        elif n == "fpfh-ransac-icp":
            # the RIGA preset's ICP schedule, scaled to the baseline's voxel
            icp = _icp_schedule(registrator, voxel)
            out.append(FpfhRansacMethod(voxel, seed, icp_thresholds=icp[0], icp_iterations=icp[1], cache=fpfh))
        elif n == "fpfh-sc2":
            out.append(FpfhSc2Method(voxel, seed))
        elif n == "icp":
            out.append(IcpMethod(voxel))
        else:
            raise InputError(f"unknown method {n!r}; choose from {', '.join(METHODS)}")
    return out


def _icp_schedule(registrator, voxel: float) -> tuple[list[float], int]:
    """(thresholds, iterations) of the registrator's ICP for a baseline at ``voxel``
    (indoor: 0.2, 0.1, 0.05 m at 2.5 cm)."""
    from riga.model.config import EstimatorConfig

    e = registrator.config.estimator if registrator is not None else EstimatorConfig()
    return e.icp_thresholds(voxel), int(e.icp_iterations)


def _baseline_voxel(args, registrator, fallback: float) -> float:
    if args.baseline_voxel is not None:
        return float(args.baseline_voxel)
    v = registrator.config.sampling.voxel_size if registrator is not None else 0.0
    return float(v) if v and v > 0 else float(fallback)


def _gt_table(bench_dir: Path | None) -> dict[tuple[str, int, int], GtInfo]:
    """(scene, i, j) -> GtInfo for every scene folder of a benchmark folder (empty when absent)."""
    from riga.evaluation.logio import read_info, read_log

    table: dict[tuple[str, int, int], GtInfo] = {}
    if bench_dir is None or not Path(bench_dir).is_dir():
        return table
    for scene in sorted(p for p in Path(bench_dir).iterdir() if p.is_dir()):
        log, info = scene / "gt.log", scene / "gt.info"
        if not (log.is_file() and info.is_file()):
            continue
        for g, inf in zip(read_log(log), read_info(info)):
            if (g.i, g.j) == (inf.i, inf.j):
                table[(scene.name, g.i, g.j)] = GtInfo(g.matrix, inf.info)
    return table


def _gt_for(table, scene, i, j, min_gap: int = 1) -> GtInfo | None:
    if i is None or j is None or int(j) - int(i) <= min_gap:  # the protocol counts j - i > 1 only
        return None
    return table.get((str(scene), int(i), int(j)))


def _round_robin_limit(groups: dict[str, list], limit: int | None) -> set:
    """Keep ``limit`` keys alternating over the groups (so a small run sees every benchmark)."""
    keys = {g: list(dict.fromkeys(v)) for g, v in groups.items()}
    if limit is None:
        return {k for v in keys.values() for k in v}
    chosen: list = []
    depth = 0
    while len(chosen) < limit and any(depth < len(v) for v in keys.values()):
        for v in keys.values():
            if depth < len(v) and len(chosen) < limit:
                chosen.append(v[depth])
        depth += 1
    return set(chosen)


def real_scan_jobs(data_root: Path, *, motions: int = 1, seed: int = 0, include_raw: bool = False,
                   limit: int | None = None, original: bool = True) -> list[Job]:
    """The pairs.json pairs as jobs: original (if ``original``) and ``motions`` moved copies each."""
    from riga.data.threedmatch import pairs_from_json

    pairs = pairs_from_json(data_root, motions=motions, seed=seed, include_original=original)
    pairs = [p for p in pairs if include_raw or not str(p.meta.get("kind", "")).startswith("raw")]
    groups: dict[str, list] = {}
    for p in pairs:
        groups.setdefault(str(p.meta.get("benchmark")), []).append(p.meta["pair"])
    keep = _round_robin_limit(groups, limit)
    bench_root = Path(data_root) / "3dmatch" / "benchmarks"
    tables = {b: _gt_table(bench_root / b) for b in groups}
    jobs = []
    for p in pairs:
        if p.meta["pair"] not in keep:
            continue
        b = str(p.meta.get("benchmark"))
        gt = _gt_for(tables.get(b, {}), p.meta.get("scene"), p.meta.get("i"), p.meta.get("j"))
        jobs.append(Job(p, b, "original" if p.meta.get("copy") is None else "rotated", gt))
    if not jobs:
        raise InputError(f"no real-scan pairs selected from {data_root}")
    return jobs


@dataclass
class SuiteOutput:
    markdown: str
    payload: dict
    files: list[Path] = field(default_factory=list)


def _header(title: str, lines: Sequence[str]) -> str:
    return f"## {title}\n\n" + "".join(f"{ln}\n" for ln in lines) + "\n"


def _common_lines(args, registrator, machine: str) -> list[str]:
    lines = [f"Machine: {machine}."]
    if registrator is not None:
        w = registrator.weights_path
        lines.append(f"RIGA config: `{registrator.config.name}`; weights: "
                     + (f"`{w}` (sha256 {registrator.weights_sha256[:12]}…)" if w else "untrained (seeded)")
                     + f"; seed {args.seed}.")
    return lines


def suite_real_scans(args, machine: str) -> SuiteOutput:
    from riga.paths import data_root

    root = Path(args.data_root) if args.data_root else data_root()
    reg = _make_registrator(_preset_for(args, "indoor"), args.weights, args.seed)
    voxel = _baseline_voxel(args, reg, 0.025)
    methods = _methods(args.methods, reg, voxel, args.seed)
    jobs = real_scan_jobs(root, motions=args.motions, seed=args.seed, include_raw=args.include_raw,
                          limit=args.limit)
    samples = [int(n) for n in args.samples]
    results = run_pairs(jobs, methods, ir_threshold=args.ir_threshold, samples=samples, seed=args.seed,
                        progress=not args.quiet, desc="real-scans")
    table, raw = registration_table(results, methods, args.fmr_threshold, args.ir_threshold)
    files = []
    md = _header("Real scans: 3DMatch / 3DLoMatch pairs of pairs.json (paper Tables 2–4 metrics)",
                 _common_lines(args, reg, machine) + [
                     f"{len({j.pair.meta['pair'] for j in jobs})} ground-truth pairs"
                     f"{' (voxelised only)' if not args.include_raw else ''}; 'rotated' = each cloud moved by an "
                     f"independent random rotation (uniform on SO(3)) and translation, {args.motions} motion(s) "
                     f"per pair (seed {args.seed}).",
                     f"IR: fraction of correspondences within {args.ir_threshold:g} m under the ground truth; FMR: "
                     f"pairs with IR > {args.fmr_threshold:g}; RR: RMSE (rms over all source points) < 0.2 m "
                     "(rotated-benchmark criterion, both variants); RR gt.info: official 3DMatch residual ≤ 0.2² "
                     "on the pairs of the benchmark's gt.log with j − i > 1 (count in brackets); RRE/RTE: median "
                     "over successful (RR) pairs per scene, mean over scenes; per-scene means, then mean over "
                     "scenes; s/pair: description + registration seconds.",
                 ]) + table
    payload = {**_methods_block(methods), "baseline_voxel": voxel, "summary": raw}
    if samples and any(r.samples for r in results):
        st, sraw = samples_table(results, samples, "riga-ransac", args.fmr_threshold)
        png = plot_ir_vs_samples(sraw, samples, Path(args.out) / "ir_vs_samples.png", reg.config.name)
        files.append(png)
        md += "\n" + _header("RIGA with different numbers of samples (paper Tables 3–4, Fig. 6)", [
            "Correspondences of RIGA + RANSAC drawn without replacement with probability ∝ confidence "
            "(all when fewer), pose re-estimated by RANSAC on the sample; IR on the sample, RR by RMSE < 0.2 m.",
            f"Plot: `{png}`.",
        ]) + st
        payload["samples"] = {"numbers": samples, "summary": sraw}
    payload["pairs"] = [r.to_dict() for r in results]
    return SuiteOutput(md, {**_model_block(reg), **payload}, files)


def object_pairs(args, setting: str, angle: float):
    """(pairs, source description) for one Table 1 setting."""
    from riga.data.modelnet import ModelNet40Pairs, ModelNetMeshPairs, ModelNetProtocol, make_modelnet_pair, pair_rng

    noise = setting == "noise"
    if args.modelnet_root:
        proto = ModelNetProtocol(categories="all" if noise else "unseen", max_angle_deg=angle, noise=noise)
        ds = ModelNet40Pairs(args.modelnet_root, "test", proto)
        n = len(ds) if args.limit is None else min(args.limit, len(ds))
        return [ds[i] for i in range(n)], f"ModelNet40 HDF5 test split at {args.modelnet_root}"
    proto = ModelNetProtocol(max_angle_deg=angle, noise=noise)
    paths = _mesh_paths(args)
    ds = ModelNetMeshPairs(paths, proto, points_per_mesh=max(proto.num_points, 2048), seed=args.seed)
    n = len(ds) if args.limit is None else min(args.limit, len(ds))
    pairs = []
    for m in range(n):
        for k in range(args.pairs_per_mesh):
            if k == 0:
                pairs.append(ds[m])
            else:
                idx = k * len(ds) + m
                pairs.append(make_modelnet_pair(ds.points(m), pair_rng(proto, idx, train=False), proto,
                                                name=f"mesh/{m:03d}/{ds.paths[m].stem}/{k}",
                                                meta=dict(dataset="meshes", index=m, path=str(ds.paths[m]))))
    return pairs, f"{n} real meshes × {args.pairs_per_mesh} pair(s)"


def _mesh_paths(args) -> list[Path]:
    if args.meshes:
        return [Path(p) for p in args.meshes]
    from riga.paths import data_root

    base = (Path(args.data_root) if args.data_root else data_root()) / "objects"
    paths = [p for d in OBJECT_DIRS for p in sorted((base / d).glob("*")) if p.suffix.lower() in MESH_SUFFIXES]
    if not paths:
        raise InputError(f"no meshes under {base}/{{{','.join(OBJECT_DIRS)}}}; pass --meshes FILE ...")
    return paths


def suite_objects(args, machine: str) -> SuiteOutput:
    reg = _make_registrator(_preset_for(args, "object"), args.weights, args.seed)
    voxel = _baseline_voxel(args, reg, 0.05)
    methods = _methods(args.methods, reg, voxel, args.seed)
    jobs, source = [], ""
    for setting, angle in OBJECT_SETTINGS:
        pairs, source = object_pairs(args, setting, angle)
        for p in pairs:
            p.meta.setdefault("scene", "objects")
            jobs.append(Job(p, setting if args.modelnet_root or setting == "noise" else "unseen (no noise)",
                            f"[0, {angle:g}°]"))
    results = run_pairs(jobs, methods, ir_threshold=args.ir_threshold_objects, rr_rule="rmse",
                        rmse_threshold=args.rmse_threshold_objects, progress=not args.quiet, desc="objects")
    rows, raw = [], []
    for (bench, variant, method), rs in group_results(results).items():
        s = summarize(rs)
        raw.append({"setting": bench, "rotation": variant, "method": method, **s})
        rows.append([bench, variant, _label(methods, method), s["n"], _f(s["rre_mean"], 3), _f(s["rte_mean"], 4),
                     _f(s["rmse_mean"], 4), _f(s["rr"], 1, 100), _f(s["ir"], 1, 100), _f(s["total_s"], 2)])
    table = markdown_table(["Setting", "Rotation", "Method", "Pairs", "RRE (°)", "RTE", "RMSE (rms)",
                            f"RR@{args.rmse_threshold_objects:g} (%)", f"IR@{args.ir_threshold_objects:g} (%)",
                            "s/pair"], rows, ["---", "---", "---"] + ["---:"] * 7)
    md = _header("Objects: the ModelNet partial protocol of Table 1", _common_lines(args, reg, machine) + [
        f"Data: {source}; PRNet/RIGA partial pairs (1,024 points, 768 kept nearest to a far viewpoint, "
        "Euler angles per axis in [0, θ], translation U(−0.5, 0.5)³, Open3D normals); 'noise' adds "
        "clip(N(0, 0.01), ±0.05) to both clouds"
        + ("" if args.modelnet_root else "; on meshes 'unseen' only means no noise (no category split)") + ".",
        "RRE, RTE, RMSE: means over all pairs (units of the unit sphere); RMSE = rms of ‖T̂x − Tx‖ over the "
        f"source points (RMSE₁, `rmse_rms`); RR: RMSE < {args.rmse_threshold_objects:g}; baselines at voxel "
        f"{voxel:g}.",
    ]) + table
    payload = {**_model_block(reg), **_methods_block(methods), "baseline_voxel": voxel,
               "data": source, "settings": [list(s) for s in OBJECT_SETTINGS], "summary": raw,
               "rmse_kind": "rms", "pairs": [r.to_dict() for r in results]}
    return SuiteOutput(md, payload)


def suite_runtime(args, machine: str) -> SuiteOutput:
    from riga.paths import data_root

    root = Path(args.data_root) if args.data_root else data_root()
    reg = _make_registrator(_preset_for(args, "indoor"), args.weights, args.seed)
    voxel = _baseline_voxel(args, reg, 0.025)
    methods = _methods(args.methods, reg, voxel, args.seed)
    jobs = real_scan_jobs(root, motions=0, seed=args.seed, include_raw=args.include_raw, limit=args.limit)
    if not args.no_warmup and jobs:  # one untimed run per method: imports, allocator, thread pools
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for m in methods:
                m.run(jobs[0].pair)
    results = run_pairs(jobs, methods, ir_threshold=args.ir_threshold, progress=not args.quiet, desc="runtime")
    by: dict[str, list[PairResult]] = {}
    for r in results:
        by.setdefault(r.method, []).append(r)
    ref = by.get("fpfh-ransac")
    ref_total = float(np.mean([r.total_s for r in ref])) if ref else float("nan")
    ref_desc = float(np.mean([r.description_s for r in ref])) if ref else float("nan")
    ref_reg = float(np.mean([r.registration_s for r in ref])) if ref else float("nan")
    rows, raw = [], []
    for name, rs in by.items():
        d = float(np.mean([r.description_s for r in rs]))
        g = float(np.mean([r.registration_s for r in rs]))
        t = d + g
        ratio = t / ref_total if ref_total > 0 else float("nan")
        raw.append({"method": name, "pairs": len(rs), "description_s": d, "registration_s": g, "total_s": t,
                    "total_ratio_to_fpfh_ransac": ratio,
                    "description_ratio_to_fpfh_ransac": d / ref_desc if ref_desc > 0 else None,
                    "registration_ratio_to_fpfh_ransac": g / ref_reg if ref_reg > 0 else None,
                    "total_s_median": float(np.median([r.total_s for r in rs]))})
        rows.append([_label(methods, name), len(rs), _f(d, 3), _f(g, 3), _f(t, 3), _f(ratio, 2) + "×"])
    table = markdown_table(["Method", "Pairs", "Desc (s)", "Reg (s)", "Total (s)", "Total / FPFH+RANSAC"], rows)
    import torch

    md = _header("Runtime (paper Table A1)", _common_lines(args, reg, machine) + [
        f"All methods in the same run on the same machine (above); torch threads {torch.get_num_threads()}; "
        f"device cpu; {len(jobs)} original pairs of pairs.json; mean seconds per pair"
        + ("" if args.no_warmup else " after one untimed warm-up run per method") + ".",
        "Desc: loading checks, downsampling, normals and descriptors (FPFH features for the baseline, "
        "downsampling + normals for ICP); Reg: matching and pose estimation (RANSAC / LGR / SVD / ICP).",
    ]) + table
    payload = {**_model_block(reg), **_methods_block(methods), "baseline_voxel": voxel,
               "device": "cpu", "torch_threads": torch.get_num_threads(), "summary": raw,
               "pairs": [r.to_dict() for r in results]}
    return SuiteOutput(md, payload)


def suite_ablations(args, machine: str) -> SuiteOutput:
    from riga.paths import data_root
    from riga.registration.pipeline import Registrator

    if not args.checkpoints:
        raise InputError("--suite ablations needs --checkpoints A.safetensors [B.safetensors ...]")
    root = Path(args.data_root) if args.data_root else data_root()
    jobs = real_scan_jobs(root, motions=args.motions, seed=args.seed, include_raw=args.include_raw,
                          limit=args.limit)
    names = [n for n in args.methods if n.startswith("riga-")] or ["riga-ransac"]
    rows, raw, per_pair = [], [], []
    for ck in args.checkpoints:
        reg = Registrator.from_weights(ck, seed=args.seed)
        methods = _methods(names, reg, 0.025, args.seed)
        results = run_pairs(jobs, methods, ir_threshold=args.ir_threshold, progress=not args.quiet,
                            desc=f"ablations {Path(ck).name}")
        for (bench, variant, method), rs in group_results(results).items():
            s = summarize(rs, args.fmr_threshold)
            raw.append({"checkpoint": str(ck), "sha256": reg.weights_sha256, "config_name": reg.config.name,
                        "benchmark": bench, "variant": variant, "method": method, **s})
            rows.append([Path(ck).name, reg.config.name, bench, variant, _label(methods, method), s["n"],
                         _f(s["ir"], 1, 100), _f(s["fmr"], 1, 100), _f(s["rr"], 1, 100),
                         _f(s["rr_info"], 1, 100), _f(s["rre_median"], 2), _f(s["rte_median"], 3)])
        per_pair += [dict(r.to_dict(), checkpoint=str(ck)) for r in results]
    table = markdown_table(["Checkpoint", "Config", "Benchmark", "Variant", "Method", "Pairs", "IR (%)", "FMR (%)",
                            "RR (%)", "RR gt.info (%)", "RRE (°)", "RTE (m)"], rows,
                           ["---"] * 5 + ["---:"] * 7)
    md = _header("Ablations (paper Tables 6, A2): real-scan metrics per checkpoint", [
        f"Machine: {machine}; seed {args.seed}; configuration of each checkpoint read from its metadata.",
        "Metrics as in the real-scans suite.",
    ]) + table
    from riga.model.weights import file_sha256, weights_config

    payload = {"checkpoints": [{"path": str(c), "sha256": file_sha256(c), "config": weights_config(c).to_dict()}
                               for c in args.checkpoints], "summary": raw, "pairs": per_pair}
    return SuiteOutput(md, payload)


def _find_gt_dir(root: Path, benchmark: str) -> Path | None:
    for cand in (root / "benchmarks" / benchmark, root / "configs" / "benchmarks" / benchmark,
                 root / benchmark, root / "indoor" / "benchmarks" / benchmark):
        if cand.is_dir():
            return cand
    return None


def suite_threedmatch(args, machine: str) -> SuiteOutput:
    from riga.data.threedmatch import ThreeDMatchPairs

    if not args.root:
        raise InputError("--suite threedmatch needs --root DIR (Predator layout)")
    root = Path(args.root)
    ds = ThreeDMatchPairs(root, args.benchmark, metadata=args.metadata, rotated=args.rotated, seed=args.seed)
    gt_dir = Path(args.gt) if args.gt else _find_gt_dir(root, args.benchmark)
    table = _gt_table(gt_dir)
    reg = _make_registrator(_preset_for(args, "indoor"), args.weights, args.seed)
    voxel = _baseline_voxel(args, reg, 0.025)
    methods = _methods(args.methods, reg, voxel, args.seed)
    n = len(ds) if args.limit is None else min(args.limit, len(ds))
    variant = "rotated" if args.rotated else "original"
    jobs = []
    for k in range(n):
        p = ds[k]
        gt = _gt_for(table, p.meta.get("scene"), p.meta.get("target_id"), p.meta.get("source_id"))
        jobs.append(Job(p, args.benchmark, variant, gt))
    samples = [int(s) for s in args.samples]
    results = run_pairs(jobs, methods, ir_threshold=args.ir_threshold, samples=samples, seed=args.seed,
                        progress=not args.quiet, desc=f"{args.benchmark}")
    t, raw = registration_table(results, methods, args.fmr_threshold, args.ir_threshold)
    md = _header(f"{args.benchmark}{' (rotated)' if args.rotated else ''}: {n} pairs from {root}",
                 _common_lines(args, reg, machine) + [
                     f"Ground truth for RR gt.info: {gt_dir if table else 'not found (pass --gt DIR)'}; "
                     "metrics as in the real-scans suite; rotated = the RIGA-lineage rotated benchmark "
                     "(one cloud of each pair rotated, seeded by the pair index)."]) + t
    payload = {**_model_block(reg), "root": str(root), "benchmark": args.benchmark, "rotated": args.rotated,
               "gt_dir": None if not table else str(gt_dir), **_methods_block(methods),
               "baseline_voxel": voxel, "summary": raw}
    files = []
    if samples and any(r.samples for r in results):
        st, sraw = samples_table(results, samples, "riga-ransac", args.fmr_threshold)
        png = plot_ir_vs_samples(sraw, samples, Path(args.out) / "ir_vs_samples.png", reg.config.name)
        files.append(png)
        md += "\n" + _header("RIGA with different numbers of samples", [f"Plot: `{png}`."]) + st
        payload["samples"] = {"numbers": samples, "summary": sraw}
    payload["pairs"] = [r.to_dict() for r in results]
    return SuiteOutput(md, payload, files)


def suite_kitti(args, machine: str) -> SuiteOutput:
    from riga.data.kitti import KittiPairs

    if not args.root:
        raise InputError("--suite kitti needs --root DIR (KITTI odometry layout)")
    ds = KittiPairs(args.root, split="test", sequences=args.sequences)
    reg = _make_registrator(_preset_for(args, "outdoor"), args.weights, args.seed)
    voxel = float(args.baseline_voxel) if args.baseline_voxel is not None else 0.3
    methods = _methods(args.methods, reg, voxel, args.seed)
    n = len(ds) if args.limit is None else min(args.limit, len(ds))
    jobs = []
    for k in range(n):
        p = ds[k]
        p.meta.setdefault("scene", f"{p.meta.get('sequence', 0):02d}")
        jobs.append(Job(p, "KITTI", "original"))
    ir_thr = args.ir_threshold_kitti
    results = run_pairs(jobs, methods, ir_threshold=ir_thr, rr_rule="kitti", progress=not args.quiet,
                        desc="kitti")
    t, raw = registration_table(results, methods, args.fmr_threshold, ir_thr, kitti=True)
    md = _header(f"KITTI odometry (test sequences): {n} pairs from {args.root}", _common_lines(args, reg, machine) + [
        "RR: RRE < 5° and RTE < 2 m; RRE/RTE: median over successful pairs per sequence, mean over sequences; "
        f"IR threshold {ir_thr:g} m; baselines at voxel {voxel:g} m."]) + t
    payload = {**_model_block(reg), "root": str(args.root), **_methods_block(methods),
               "baseline_voxel": voxel, "summary": raw, "pairs": [r.to_dict() for r in results]}
    return SuiteOutput(md, payload)


_SUITES = {"real-scans": suite_real_scans, "objects": suite_objects, "runtime": suite_runtime,
           "ablations": suite_ablations, "threedmatch": suite_threedmatch, "kitti": suite_kitti}


# --------------------------------------------------------------------------- CLI glue


def _samples_arg(text: str) -> int | None:
    """One ``--samples`` value: a positive count, or ``none`` (no sweep)."""
    if text.strip().lower() == "none":
        return None
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of samples or 'none', got {text!r}") from None


def add_benchmark_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The ``riga benchmark`` options."""
    p = parser
    p.add_argument("--suite", choices=SUITES, default="real-scans", help="which table(s) (default: real-scans)")
    p.add_argument("--preset", default=None,
                   help="RIGA preset or YAML (default: indoor; object for --suite objects; outdoor for kitti)")
    p.add_argument("--weights", default="default",
                   help="a .safetensors file; 'default' = shipped for the preset; 'none' = untrained")
    p.add_argument("--methods", nargs="+", default=list(METHODS), choices=METHODS, metavar="METHOD",
                   help=f"methods to run (default: all of {', '.join(METHODS)})")
    p.add_argument("--limit", type=int, default=None, metavar="N",
                   help="at most N pairs (real scans: N ground-truth pairs, alternating 3DMatch/3DLoMatch; "
                        "objects: N meshes/shapes per setting)")
    p.add_argument("--out", default="runs/benchmark", metavar="DIR", help="output folder (default runs/benchmark)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--quiet", action="store_true", help="no progress bar, no warnings")
    p.add_argument("--json", action="store_true", help="also print the JSON to stdout")
    p.add_argument("--data-root", default=None, metavar="DIR",
                   help="real-data folder (default $RIGA_DATA or ../shared/data)")
    p.add_argument("--motions", type=int, default=1, metavar="K", help="random motions per real pair (default 1)")
    p.add_argument("--include-raw", action="store_true", help="also the raw-dense pairs of pairs.json")
    p.add_argument("--samples", nargs="*", type=_samples_arg, default=list(DEFAULT_SAMPLES), metavar="N",
                   help="#samples sweep for RIGA (default 5000 2500 1000 500 250; '--samples none' or "
                        "'--samples' alone skips it)")
    p.add_argument("--ir-threshold", type=float, default=0.1, metavar="M", help="IR threshold, metres (0.1)")
    p.add_argument("--fmr-threshold", type=float, default=0.05, help="FMR inlier-ratio threshold (0.05)")
    p.add_argument("--baseline-voxel", type=float, default=None, metavar="M",
                   help="voxel of FPFH/ICP (default: the preset's, 0.05 for objects, 0.3 for KITTI)")
    p.add_argument("--pairs-per-mesh", type=int, default=1, metavar="N", help="objects: pairs per mesh (1)")
    p.add_argument("--meshes", nargs="+", default=None, metavar="FILE", help="objects: mesh files to use")
    p.add_argument("--modelnet-root", default=None, metavar="DIR", help="objects: ModelNet40 HDF5 folder")
    p.add_argument("--ir-threshold-objects", type=float, default=0.02, help=argparse.SUPPRESS)
    p.add_argument("--rmse-threshold-objects", type=float, default=0.02, help=argparse.SUPPRESS)
    p.add_argument("--no-warmup", action="store_true", help="runtime: no untimed warm-up run")
    p.add_argument("--checkpoints", nargs="+", default=None, metavar="FILE", help="ablations: weights files")
    p.add_argument("--root", default=None, metavar="DIR", help="threedmatch/kitti: data-set folder")
    p.add_argument("--benchmark", choices=("3DMatch", "3DLoMatch"), default="3DMatch")
    p.add_argument("--rotated", action="store_true", help="threedmatch: the rotated benchmark")
    p.add_argument("--metadata", default=None, metavar="PKL", help="threedmatch: metadata pickle")
    p.add_argument("--gt", default=None, metavar="DIR", help="threedmatch: benchmark folder with gt.log/gt.info")
    p.add_argument("--sequences", nargs="+", type=int, default=None, help="kitti: sequences (default 8 9 10)")
    p.add_argument("--ir-threshold-kitti", type=float, default=0.6, help=argparse.SUPPRESS)
    return p


def run_benchmark(args: argparse.Namespace) -> int:
    """Run one suite; print its Markdown; write ``<out>/<suite>.md`` and ``.json``."""
    from riga.machine import machine_description, machine_line

    if args.limit is not None and args.limit < 1:
        raise InputError(f"--limit must be >= 1, got {args.limit}")
    if args.motions < 0:
        raise InputError(f"--motions must be >= 0, got {args.motions}")
    if args.pairs_per_mesh < 1:
        raise InputError(f"--pairs-per-mesh must be >= 1, got {args.pairs_per_mesh}")
    args.samples = [n for n in args.samples if n is not None]  # '--samples none': no sweep
    if any(n <= 0 for n in args.samples):
        raise InputError("--samples must be positive numbers")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    machine = machine_line()
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        if args.quiet:
            warnings.simplefilter("ignore")
        res = _SUITES[args.suite](args, machine)
    wall = time.perf_counter() - t0
    payload = {
        "suite": args.suite,
        "seed": args.seed,
        "argv": {k: v for k, v in vars(args).items() if not k.startswith("_") and k != "func"},
        "versions": _versions(),
        "machine": machine_description(),
        "machine_line": machine,
        "wall_s": wall,
        **res.payload,
    }
    payload.setdefault("config_name", None)
    payload.setdefault("config", None)
    payload.setdefault("weights", None)
    payload.setdefault("weights_sha256", None)
    md_path, js_path = out / f"{args.suite}.md", out / f"{args.suite}.json"
    text = res.markdown + f"\n_Wall time {wall:.1f} s; JSON: `{js_path}`._\n"
    md_path.write_text(text)
    doc = json.dumps(_jsonable(payload), indent=2, allow_nan=False)
    js_path.write_text(doc + "\n")
    sys.stdout.write(text)
    if args.json:
        sys.stdout.write(doc + "\n")
    sys.stdout.flush()
    return 0
