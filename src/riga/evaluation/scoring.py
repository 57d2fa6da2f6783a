"""Scoring: every method's output through one code path (:func:`run_pairs` -> :func:`score_pair`),
the #samples sweep, and the aggregation per scene (Predator's rule) in :func:`summarize`.
"""

from __future__ import annotations

import math
import sys
import warnings
from dataclasses import asdict, dataclass, field
from typing import Callable, Iterable, Sequence

import numpy as np

from riga.data.pair import RegistrationPair
from riga.errors import InputError
from riga.evaluation.evaluate import aggregate_feature_matching
from riga.evaluation.methods import Method, MethodOutput, RigaMethod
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
from riga.registration.estimators import PoseProblem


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
    # the RMSE₁ of each candidate pose a method chose among (policies.second_pose: "riga", "fpfh"),
    # and what it recorded about the choice
    candidates: dict = field(default_factory=dict)
    choice: dict = field(default_factory=dict)
    # RIGA rows: the metrics of the pose by RIGA's own correspondences (before the second pose may
    # replace it; the final pose when none was estimated): rre, rte, rmse, success, success_info
    own: dict = field(default_factory=dict)
    # RIGA rows: whether the better of the candidate poses by the ground truth registers (the oracle
    # of the choice; the final pose's success when there was no choice), and whether FPFH's was kept
    oracle_success: bool | None = None
    fpfh_kept: bool | None = None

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
    src_c = np.asarray(out.source_points, dtype=np.float64).reshape(-1, 3)
    tgt_c = np.asarray(out.target_points, dtype=np.float64).reshape(-1, 3)
    ir = inlier_ratio(src_c, tgt_c, np.asarray(pair.transform, dtype=np.float64), ir_threshold)
    judge = lambda T: pose_metrics(pair, T, rr_rule, rmse_threshold, gt)  # noqa: E731
    m = judge(out.transformation)
    res = PairResult(
        method=method, pair=pair.name, scene=str((pair.meta or {}).get("scene") or ""), benchmark=benchmark,
        variant=variant, num_correspondences=int(len(src_c)), ir=ir, rre=m["rre"], rte=m["rte"], rmse=m["rmse"],
        success=m["success"], description_s=float(out.description_s), registration_s=float(out.registration_s),
        residual_info=m["residual_info"], success_info=m["success_info"],
    )
    poses = out.extra.get("poses") or {}
    judged = {name: judge(pose) for name, pose in poses.items()}
    res.candidates = {name: j["rmse"] for name, j in judged.items()}
    res.choice = dict(out.extra.get("choice") or {})
    if out.extra.get("own_pose") is not None:  # a RIGA row: its own pose, the oracle and the choice
        own = judged.get("riga") or judge(out.extra["own_pose"])
        res.own = {k: own[k] for k in ("rre", "rte", "rmse", "success", "success_info")}
        res.oracle_success = any(j["success"] for j in judged.values()) if judged else res.success
        res.fpfh_kept = bool(res.choice.get("chosen", False))
    return res


def pose_metrics(pair: RegistrationPair, T, rr_rule: str = "rmse", rmse_threshold: float = 0.2,
                 gt: GtInfo | None = None) -> dict:
    """RRE (°), RTE, RMSE₁, success by ``rr_rule`` and, with ``gt``, the official 3DMatch
    residual (``residual_info``) and its success (``success_info``; both None without ``gt``)
    of the (4, 4) estimate ``T`` of ``pair`` (:func:`score_pair`)."""
    T_gt = np.asarray(pair.transform, dtype=np.float64)
    T = np.asarray(T, dtype=np.float64)
    rre = float(relative_rotation_error(T_gt[:3, :3], T[:3, :3]))
    rte = float(relative_translation_error(T_gt[:3, 3], T[:3, 3]))
    rmse = rmse_rms(pair.source.points, T_gt, T)
    if rr_rule == "kitti":
        ok = kitti_success(rre, rte)
    elif rr_rule == "rmse":
        ok = bool(rmse < rmse_threshold)
    else:
        raise InputError(f"unknown rr_rule {rr_rule!r}")
    out = {"rre": rre, "rte": rte, "rmse": rmse, "success": bool(ok), "residual_info": None, "success_info": None}
    if gt is not None:
        A, B = frame_motions(pair)
        err = transformation_residual(gt.T, inverse_transform(B) @ T @ A, gt.info)
        out["residual_info"] = None if not math.isfinite(err) else float(err)
        out["success_info"] = registration_success(err, 0.2, inclusive=True)
    return out


def samples_sweep(pair: RegistrationPair, out: MethodOutput, registrator, samples: Sequence[int], seed: int,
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
            pose = registrator.estimate(PoseProblem(s, t, conf[idx]), "ransac", icp=False)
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
                    r.samples = samples_sweep(job.pair, out, m.registrator, samples, seed, ir_threshold,
                                       rmse_threshold, job.gt, k)
                results.append(r)
                if on_result is not None:
                    on_result(r)
                bar.update(1)
    finally:
        bar.close()
    return results


# --------------------------------------------------------------------------- aggregation


def nanmean(v: Iterable[float]) -> float:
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
