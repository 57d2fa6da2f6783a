"""Pose from correspondences: estimator objects with one interface, built from the config.

    estimator = build_estimator(config)          # config.estimator.method (+ ICP when config says)
    pose = estimator(PoseProblem(src, tgt, confidence, groups, source_points, target_points, target_normals))
    pose.transformation                          # (4, 4), x_target ≈ R x_source + t

The interface (:class:`Estimator`): an object with a ``name`` and
``__call__(problem: PoseProblem, init: (4, 4) | None = None) -> PoseEstimate``.

* Global estimators (:class:`GlobalEstimator`: subclasses write ``estimate(problem)``) read
  the correspondences and ignore ``init``: :class:`Ransac` (Open3D), :class:`Sc2` (second-order
  spatial compatibility, :mod:`riga.registration.sc2`), :class:`Svd` (weighted Procrustes),
  :class:`Lgr` (local-to-global, RANSAC-free).
* Refiners start from ``init`` and read the clouds: :class:`Icp` (point-to-plane, coarse to
  fine, optionally choosing among local hypotheses).
* :class:`Refined` chains one global estimator and one refiner; its name is ``"ransac+icp"``.

Each class has ``from_config(config: RigaConfig, seed: int)``; :data:`ESTIMATORS` maps the
names a user may give (``estimator.method``, ``--estimator``) to the global classes. To add
one: a frozen dataclass subclassing :class:`GlobalEstimator` with ``name``,
``from_config`` and ``estimate``, added to :data:`ESTIMATORS`; the pipeline, the trainer's
validation, the CLI's choices and the benchmarks then offer it. A global estimator given fewer than 3 correspondences warns and
returns the identity, so one bad pair never stops a batch.

The pure functions below (``estimate_ransac``, ``estimate_svd``, ``estimate_local_to_global``,
``local_hypotheses``, ``refine_icp``, ``select_refined``) do the work and refuse bad input
with :class:`~riga.errors.InputError`.
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple, Protocol

import numpy as np
import torch

from riga.errors import InputError
from riga.geometry.overlap import correspondence_inliers
from riga.geometry.se3 import make_transform, weighted_procrustes
from riga.registration.sc2 import MAX_CORRESPONDENCES, sc2_consensus

if TYPE_CHECKING:
    from riga.config import RigaConfig


class PoseEstimate(NamedTuple):
    """transformation: (4, 4) float64; inliers: (C,) bool under the estimator's threshold;
    stages: seconds per stage (``estimation_s``, ``icp_s``) for estimator objects."""

    transformation: np.ndarray
    inliers: np.ndarray
    stages: dict | None = None

    @property
    def num_inliers(self) -> int:
        return int(self.inliers.sum())


def _check(src: np.ndarray, tgt: np.ndarray, need: int) -> tuple[np.ndarray, np.ndarray]:
    src = np.asarray(src, dtype=np.float64)
    tgt = np.asarray(tgt, dtype=np.float64)
    if src.shape != tgt.shape or src.ndim != 2 or src.shape[1] != 3:
        raise InputError(f"correspondences must be two (C, 3) arrays, got {src.shape} and {tgt.shape}")
    if len(src) < need:
        raise InputError(f"pose estimation needs at least {need} correspondences, got {len(src)}")
    return src, tgt


def estimate_svd(src: np.ndarray, tgt: np.ndarray, weights: np.ndarray | None = None,
                 inlier_threshold: float = 0.05) -> PoseEstimate:
    """Weighted Procrustes on all correspondences (for clean correspondences only)."""
    src, tgt = _check(src, tgt, 3)
    w = None if weights is None else torch.as_tensor(np.asarray(weights, dtype=np.float64))
    R, t = weighted_procrustes(torch.as_tensor(src), torch.as_tensor(tgt), w)
    T = make_transform(R.numpy(), t.numpy())
    return PoseEstimate(T, correspondence_inliers(T, src, tgt, inlier_threshold))


def estimate_ransac(
    src: np.ndarray,
    tgt: np.ndarray,
    distance_threshold: float = 0.05,
    max_iterations: int = 50000,
    confidence: float = 0.999,
    ransac_n: int = 3,
    edge_length: float = 0.9,
    seed: int = 0,
) -> PoseEstimate:
    """Open3D ``registration_ransac_based_on_correspondence``.

    Since Open3D 0.12 the convergence criteria are ``(max_iteration, confidence)``; the
    RIGA lineage's legacy ``(50000, 1000)`` now means confidence 1.0, which disables early
    stopping. Here the confidence is a probability (default 0.999), so RANSAC stops once
    it is that sure, and ``max_iterations`` only bounds the worst case.

    ``seed`` seeds Open3D's generator. Open3D's RANSAC with correspondence checkers is not
    run-to-run deterministic on several threads (Open3D issue #7475: the threads draw from one
    generator in the order the scheduler gives them; here 3.6° apart on a synthetic pair, 1 run
    in 3), so it runs on one Open3D thread, and Open3D's thread limit is restored afterwards.
    A few hundred correspondences cost little on one thread.
    """
    import open3d as o3d

    src, tgt = _check(src, tgt, ransac_n)
    reg = o3d.pipelines.registration
    o3d.utility.random.seed(int(seed))
    ps = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(src))
    pt = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(tgt))
    idx = np.arange(len(src), dtype=np.int32)
    corr = o3d.utility.Vector2iVector(np.stack([idx, idx], 1))
    threads = o3d.utility.get_max_threads()
    o3d.utility.set_max_threads(1)
    try:
        result = reg.registration_ransac_based_on_correspondence(
            ps, pt, corr, float(distance_threshold),
            reg.TransformationEstimationPointToPoint(False), int(ransac_n),
            [reg.CorrespondenceCheckerBasedOnEdgeLength(float(edge_length)),
             reg.CorrespondenceCheckerBasedOnDistance(float(distance_threshold))],
            reg.RANSACConvergenceCriteria(int(max_iterations), float(confidence)),
        )
    finally:
        o3d.utility.set_max_threads(threads)
    T = np.asarray(result.transformation, dtype=np.float64).copy()
    return PoseEstimate(T, correspondence_inliers(T, src, tgt, distance_threshold))


def _local_hypotheses(src: np.ndarray, tgt: np.ndarray, groups: np.ndarray, w: np.ndarray,
                      inlier_threshold: float, min_correspondences: int):
    """One weighted Procrustes per node pair -> R (G, 3, 3), t (G, 3), score (G,) (inliers over
    all correspondences, ties broken by confidence), or None when no group is large enough."""
    C = len(src)
    ids, inverse, counts = np.unique(groups, return_inverse=True, return_counts=True)
    usable = counts >= min_correspondences
    if not usable.any():
        return None
    S, Tt, W = torch.as_tensor(src), torch.as_tensor(tgt), torch.as_tensor(w)
    G, L = int(usable.sum()), int(counts[usable].max())
    slot = np.full(len(ids), -1)
    slot[usable] = np.arange(G)
    order = np.argsort(inverse, kind="stable")
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    pos = np.empty(C, dtype=np.int64)
    pos[order] = np.arange(C) - np.repeat(start, counts)
    keep = slot[inverse] >= 0
    bs = torch.zeros(G, L, 3, dtype=torch.float64)
    bt = torch.zeros(G, L, 3, dtype=torch.float64)
    bw = torch.zeros(G, L, dtype=torch.float64)
    gi, pi = torch.as_tensor(slot[inverse][keep]), torch.as_tensor(pos[keep])
    bs[gi, pi], bt[gi, pi], bw[gi, pi] = S[keep], Tt[keep], W[keep]
    R, t = weighted_procrustes(bs, bt, bw)  # (G, 3, 3), (G, 3)
    moved = torch.einsum("gij,cj->gci", R, S) + t.unsqueeze(1)
    inl = (moved - Tt.unsqueeze(0)).norm(dim=-1) < inlier_threshold  # (G, C)
    score = inl.sum(1).double() + 1e-6 * (inl.double() * W).sum(1)
    return R, t, score


def _groups_and_weights(C: int, groups, weights) -> tuple[np.ndarray, np.ndarray]:
    w = np.ones(C) if weights is None else np.asarray(weights, dtype=np.float64)
    groups = np.asarray(groups)
    if groups.shape != (C,):
        raise InputError(f"groups must have shape ({C},), got {groups.shape}")
    return groups, w


def local_hypotheses(src: np.ndarray, tgt: np.ndarray, groups: np.ndarray, weights: np.ndarray | None = None,
                     inlier_threshold: float = 0.1, top: int = 5, min_correspondences: int = 3) -> list[np.ndarray]:
    """The ``top`` node-pair poses (GeoTransformer's local hypotheses) with most inliers.

    src, tgt: (C, 3) correspondences; groups: (C,) node-pair id of each; weights: (C,).
    Returns up to ``top`` (4, 4) poses, best first (fewer when fewer node pairs have
    ``min_correspondences``).
    """
    src, tgt = _check(src, tgt, 3)
    groups, w = _groups_and_weights(len(src), groups, weights)
    hyp = _local_hypotheses(src, tgt, groups, w, inlier_threshold, min_correspondences)
    if hyp is None:
        return []
    R, t, score = hyp
    best = torch.argsort(score, descending=True)[: int(top)]
    return [make_transform(R[i].numpy(), t[i].numpy()) for i in best.tolist()]


def estimate_local_to_global(
    src: np.ndarray,
    tgt: np.ndarray,
    groups: np.ndarray,
    weights: np.ndarray | None = None,
    inlier_threshold: float = 0.1,
    min_correspondences: int = 3,
    refine_iterations: int = 5,
) -> PoseEstimate:
    """RANSAC-free local-to-global registration (GeoTransformer's LGR).

    One weighted Procrustes per node pair (the correspondences of one ``groups`` id, at
    least ``min_correspondences``), keep the hypothesis with most inliers over all
    correspondences, then ``refine_iterations`` rounds of weighted SVD on its inliers.

    Args:
        src, tgt: (C, 3) correspondences; groups: (C,) node-pair id of each;
        weights: (C,) confidences (uniform if None).
    """
    src, tgt = _check(src, tgt, 3)
    groups, w = _groups_and_weights(len(src), groups, weights)
    S, Tt, W = torch.as_tensor(src), torch.as_tensor(tgt), torch.as_tensor(w)
    hyp = _local_hypotheses(src, tgt, groups, w, inlier_threshold, min_correspondences)
    if hyp is not None:
        R, t, score = hyp
        best = int(score.argmax())
        Rb, tb = R[best], t[best]
    else:
        Rb, tb = weighted_procrustes(S, Tt, W)
    for _ in range(refine_iterations):
        inl = ((S @ Rb.T + tb) - Tt).norm(dim=-1) < inlier_threshold
        if inl.sum() < 3:
            break
        Rb, tb = weighted_procrustes(S[inl], Tt[inl], W[inl])
    T = make_transform(Rb.numpy(), tb.numpy())
    return PoseEstimate(T, correspondence_inliers(T, src, tgt, inlier_threshold))


def estimate_sc2(src: np.ndarray, tgt: np.ndarray, confidence: np.ndarray | None = None,
                 inlier_threshold: float = 0.1, num_seeds: int = 100, k1: int = 30, k2: int = 20,
                 max_correspondences: int = MAX_CORRESPONDENCES, refine_iterations: int = 5,
                 seed: int = 0, groups: np.ndarray | None = None) -> PoseEstimate:
    """:func:`riga.registration.sc2.sc2_consensus` as a :class:`PoseEstimate`
    (transformation (4, 4), inliers (C,) bool), like the other estimators."""
    r = sc2_consensus(src, tgt, confidence, inlier_threshold=inlier_threshold, num_seeds=num_seeds, k1=k1, k2=k2,
                      max_correspondences=max_correspondences, refine_iterations=refine_iterations, seed=seed,
                      groups=groups)
    return PoseEstimate(r.transformation, r.inliers)


def refine_icp(source: np.ndarray, target: np.ndarray, target_normals: np.ndarray, init: np.ndarray,
               thresholds, max_iterations: int = 30, coarse_points: int = 0) -> np.ndarray:
    """Open3D point-to-plane ICP from ``init``, once per distance threshold, in the order given.

    source: (N, 3); target, target_normals: (M, 3); init: (4, 4). Decreasing thresholds
    (e.g. 0.2, 0.1, 0.05 m) run coarse to fine: the first, wide pass pulls in a rough
    estimate that one narrow pass would leave where it is. ``coarse_points`` > 0: every pass
    but the last uses that many source points (evenly spaced rows, so a moved copy gets the
    same ones); the last uses all. Returns the (4, 4) float64 pose.
    """
    import open3d as o3d

    thresholds = [float(x) for x in thresholds]
    if not thresholds or min(thresholds) <= 0:
        raise InputError(f"ICP thresholds must be positive, got {thresholds}")
    reg = o3d.pipelines.registration
    source = np.asarray(source, dtype=np.float64)
    s = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(source))
    s_coarse = s
    if 0 < coarse_points < len(source) and len(thresholds) > 1:
        rows = np.unique(np.linspace(0, len(source) - 1, int(coarse_points)).round().astype(np.int64))
        s_coarse = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(source[rows]))
    t = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(target, dtype=np.float64)))
    t.normals = o3d.utility.Vector3dVector(np.asarray(target_normals, dtype=np.float64))
    T = np.asarray(init, dtype=np.float64)
    for i, thr in enumerate(thresholds):
        res = reg.registration_icp(s if i == len(thresholds) - 1 else s_coarse, t, thr, T,
                                   reg.TransformationEstimationPointToPlane(),
                                   reg.ICPConvergenceCriteria(max_iteration=int(max_iterations)))
        T = np.asarray(res.transformation, dtype=np.float64).copy()
    return T


def select_refined(candidates, refine, src: np.ndarray, tgt: np.ndarray, inlier_threshold: float):
    """Refine every candidate pose and keep the one with most correspondence inliers.

    candidates: (4, 4) poses, preferred first (ties keep the earlier); refine: pose -> pose
    (e.g. coarse-to-fine ICP); src, tgt: (C, 3) correspondences. Counting inliers *after*
    refinement lets a local hypothesis that ICP pulls into the right basin beat a RANSAC pose
    with a few more, but spurious, inliers. Returns (pose, index of the winning candidate).
    """
    best, best_n, best_i = None, -1, -1
    for i, T in enumerate(candidates):
        Ti = refine(T)
        n = int(correspondence_inliers(Ti, src, tgt, inlier_threshold).sum())
        if n > best_n:
            best, best_n, best_i = Ti, n, i
    if best is None:
        raise InputError("select_refined needs at least one candidate pose")
    return best, best_i


# ------------------------------------------------------------------ estimator objects


@dataclass(frozen=True)
class PoseProblem:
    """What an estimator may read. C correspondences; N source and M target cloud points.

    src, tgt: (C, 3) float64 corresponding points; confidence: (C,) weights (None: uniform);
    groups: (C,) node-pair id of each correspondence (None: one group);
    source_points: (N, 3), target_points, target_normals: (M, 3): the prepared clouds, for
    refiners (None where only correspondences are known).
    """

    src: np.ndarray
    tgt: np.ndarray
    confidence: np.ndarray | None = None
    groups: np.ndarray | None = None
    source_points: np.ndarray | None = None
    target_points: np.ndarray | None = None
    target_normals: np.ndarray | None = None

    @property
    def num_correspondences(self) -> int:
        return int(len(self.src))

    def weights(self) -> np.ndarray:
        return np.ones(len(self.src)) if self.confidence is None else np.asarray(self.confidence, np.float64)

    def group_ids(self) -> np.ndarray:
        return np.zeros(len(self.src), dtype=np.int64) if self.groups is None else np.asarray(self.groups)


class Estimator(Protocol):
    """One interface for every pose estimator (see the module docstring)."""

    name: str

    def __call__(self, problem: PoseProblem, init: np.ndarray | None = None) -> PoseEstimate: ...


class GlobalEstimator:
    """Base of the estimators that read correspondences only: fewer than 3 give the identity
    (with a warning), the rest go to ``estimate``; the seconds are reported as ``estimation_s``."""

    name = "global"

    def estimate(self, problem: PoseProblem) -> PoseEstimate:  # pragma: no cover - interface
        raise NotImplementedError

    def __call__(self, problem: PoseProblem, init: np.ndarray | None = None) -> PoseEstimate:
        t = time.perf_counter()
        if problem.num_correspondences < 3:
            warnings.warn(f"{self.name}: only {problem.num_correspondences} correspondences: returning the identity")
            T, inl = np.eye(4), np.zeros(problem.num_correspondences, dtype=bool)
        else:
            T, inl, _ = self.estimate(problem)
        return PoseEstimate(T, inl, {"estimation_s": time.perf_counter() - t})


@dataclass(frozen=True)
class Ransac(GlobalEstimator):
    """Open3D RANSAC on the correspondences (:func:`estimate_ransac`)."""

    distance_threshold: float = 0.05
    max_iterations: int = 50000
    confidence: float = 0.999
    ransac_n: int = 3
    edge_length: float = 0.9
    seed: int = 0
    name: str = "ransac"

    @classmethod
    def from_config(cls, config: "RigaConfig", seed: int = 0) -> "Ransac":
        e, o = config.estimator, config.estimator.ransac
        return cls(e.inlier_threshold, o.iterations, o.confidence, o.sample_size, o.edge_length, int(seed))

    def estimate(self, problem: PoseProblem) -> PoseEstimate:
        return estimate_ransac(problem.src, problem.tgt, self.distance_threshold, self.max_iterations,
                               self.confidence, self.ransac_n, self.edge_length, self.seed)


@dataclass(frozen=True)
class Svd(GlobalEstimator):
    """Weighted Procrustes on all correspondences (:func:`estimate_svd`)."""

    inlier_threshold: float = 0.05
    name: str = "svd"

    @classmethod
    def from_config(cls, config: "RigaConfig", seed: int = 0) -> "Svd":
        return cls(config.estimator.inlier_threshold)

    def estimate(self, problem: PoseProblem) -> PoseEstimate:
        return estimate_svd(problem.src, problem.tgt, problem.weights(), self.inlier_threshold)


@dataclass(frozen=True)
class Lgr(GlobalEstimator):
    """Local-to-global registration over node pairs (:func:`estimate_local_to_global`)."""

    inlier_threshold: float = 0.1
    min_correspondences: int = 3
    refine_iterations: int = 5
    name: str = "lgr"

    @classmethod
    def from_config(cls, config: "RigaConfig", seed: int = 0) -> "Lgr":
        o = config.estimator.lgr
        return cls(o.inlier_threshold, o.min_correspondences, o.refine_iterations)

    def estimate(self, problem: PoseProblem) -> PoseEstimate:
        return estimate_local_to_global(problem.src, problem.tgt, problem.group_ids(), problem.weights(),
                                        self.inlier_threshold, self.min_correspondences, self.refine_iterations)


@dataclass(frozen=True)
class Sc2(GlobalEstimator):
    """Second-order spatial compatibility consensus (:func:`estimate_sc2`)."""

    inlier_threshold: float = 0.1
    num_seeds: int = 100
    k1: int = 30
    k2: int = 20
    max_correspondences: int = 2500
    refine_iterations: int = 5
    seed: int = 0
    distinct_groups: bool = False
    name: str = "sc2"

    @classmethod
    def from_config(cls, config: "RigaConfig", seed: int = 0) -> "Sc2":
        e, o = config.estimator, config.estimator.sc2
        return cls(o.threshold or e.inlier_threshold, o.seeds, o.k1, o.k2, o.max_correspondences,
                   o.refine_iterations, int(seed), o.distinct_groups)

    def estimate(self, problem: PoseProblem) -> PoseEstimate:
        groups = problem.groups if self.distinct_groups else None
        return estimate_sc2(problem.src, problem.tgt, problem.confidence, self.inlier_threshold, self.num_seeds,
                            self.k1, self.k2, self.max_correspondences, self.refine_iterations, self.seed,
                            groups=None if groups is None else np.asarray(groups))


@dataclass(frozen=True)
class Icp:
    """Point-to-plane ICP from ``init`` over ``thresholds``, coarse to fine (:func:`refine_icp`).

    With ``hypotheses > 0`` the best node-pair poses (:func:`local_hypotheses`) join ``init``
    as candidates; each is refined on ``hypothesis_points`` random source points (ICP's cost
    is per source point), the one with most correspondence inliers (:func:`select_refined`)
    is then refined on the whole cloud. ``keep_support``: the result falls back to ``init``
    when it has fewer correspondence inliers than ``init`` (``estimator.icp.keep_support``).
    """

    thresholds: tuple[float, ...] = (0.05,)
    max_iterations: int = 30
    hypotheses: int = 0
    hypothesis_points: int = 2000
    inlier_threshold: float = 0.05
    min_correspondences: int = 3
    seed: int = 0
    coarse_points: int = 0
    keep_support: bool = False
    name: str = "icp"

    @classmethod
    def from_config(cls, config: "RigaConfig", seed: int = 0, scales=None) -> "Icp":
        """From ``estimator.icp``; ``scales`` replaces its scales (the second pose's own ICP)."""
        e, o = config.estimator, config.estimator.icp
        if scales is not None:
            o = dataclasses.replace(o, scales=tuple(float(x) for x in scales))
        return cls(tuple(o.thresholds(config.sampling.voxel_size, e.inlier_threshold)), o.iterations, o.hypotheses,
                   o.hypothesis_points, e.inlier_threshold, o.min_correspondences, int(seed),
                   o.coarse_points, o.keep_support)

    def __call__(self, problem: PoseProblem, init: np.ndarray | None = None) -> PoseEstimate:
        if problem.source_points is None or problem.target_points is None or problem.target_normals is None:
            raise InputError("ICP needs the prepared clouds (a result of Registrator.register)")
        t = time.perf_counter()
        T = np.eye(4) if init is None else np.asarray(init, dtype=np.float64)
        start = T
        src, tgt = problem.source_points, problem.target_points

        def icp(P: np.ndarray, rows=None) -> np.ndarray:
            return refine_icp(src if rows is None else src[rows], tgt, problem.target_normals, P,
                              self.thresholds, self.max_iterations, self.coarse_points)

        cands = [T]
        if self.hypotheses > 0 and problem.num_correspondences >= 3:
            cands += local_hypotheses(problem.src, problem.tgt, problem.group_ids(), problem.confidence,
                                      self.inlier_threshold, self.hypotheses, self.min_correspondences)
        if len(cands) > 1:
            n = len(src)
            sub = np.random.default_rng(self.seed).choice(n, min(n, self.hypothesis_points), replace=False)
            T, _ = select_refined(cands, lambda P: icp(P, sub), problem.src, problem.tgt, self.inlier_threshold)
        T = icp(T)
        inl = correspondence_inliers(T, problem.src, problem.tgt, self.inlier_threshold)
        if self.keep_support:  # ICP must not lose correspondence support (estimator.icp.keep_support)
            before = correspondence_inliers(start, problem.src, problem.tgt, self.inlier_threshold)
            if before.sum() > inl.sum():
                T, inl = start, before
        return PoseEstimate(T, inl, {"icp_s": time.perf_counter() - t})


@dataclass(frozen=True)
class Refined:
    """A global estimator, then a refiner from its pose; stages of both are reported."""

    first: Estimator
    then: Estimator
    name: str = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "name", f"{self.first.name}+{self.then.name}")

    def __call__(self, problem: PoseProblem, init: np.ndarray | None = None) -> PoseEstimate:
        a = self.first(problem, init)
        b = self.then(problem, a.transformation)
        return PoseEstimate(b.transformation, b.inliers, {**(a.stages or {}), **(b.stages or {})})


ESTIMATORS: dict[str, type] = {"ransac": Ransac, "lgr": Lgr, "svd": Svd, "sc2": Sc2}


def build_estimator(config: "RigaConfig", method: str | None = None, icp: bool | None = None,
                    seed: int = 0) -> Estimator:
    """The estimator ``config`` asks for: ``method`` (default ``config.estimator.method``), then
    ICP when ``icp`` (default ``config.estimator.icp.enabled``)."""
    name = config.estimator.method if method is None else str(method)
    if name not in ESTIMATORS:
        raise InputError(f"unknown estimator {name!r}; choose {', '.join(sorted(ESTIMATORS))}")
    est = ESTIMATORS[name].from_config(config, seed)
    use_icp = config.estimator.icp.enabled if icp is None else bool(icp)
    return Refined(est, Icp.from_config(config, seed)) if use_icp else est
