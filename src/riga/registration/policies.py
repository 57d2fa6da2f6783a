"""The pose stage of a registration, composed Open3D-style from small parts.

    stage = build_pose_stage(config, estimator, seed)   # the preset's composition
    result = stage(pair)                                 # a PosePair in, a RegistrationResult out

A :class:`PosePair` is one pair after description and matching: the prepared clouds, the
descriptors and one or two sets of RIGA's correspondences. The stage turns it into the result:

1. :class:`CorrespondenceSets` — RIGA's correspondences of each node-pair set as pose problems,
   with FPFH matches beside them when ``policies.fpfh_matches`` asks (:mod:`riga.registration.fusion`);
2. a chain of policies, each wrapping the one inside it (same interface: sets in, an
   :class:`Outcome` out):

   * :class:`Estimate` — the estimator (``estimator.method`` + ICP) on the first set (the paper);
   * :class:`Arbitrated` — the consensus's and the ranking's node pairs each estimated, the pose
     with more cross support kept (``policies.arbiter``; :mod:`riga.registration.arbiter`);
   * :class:`SecondPose` — a second pose from FPFH's own matches when RIGA's has little support,
     kept when it has more inliers over both sets (and, by ``choice``, agreeing normals;
     ``policies.second_pose``);
   * :class:`Verified` — several candidate poses (the pose, SC²'s and the node pairs' hypotheses,
     its 180° flips) scored on the whole clouds, the best kept (``policies.verify``);
3. the :class:`~riga.registration.result.RegistrationResult` of the chosen pose.

Restarts (``policies.restarts``) repeat the whole registration with another sampling and keep
:func:`best_restart`; they wrap the pipeline, not the pose stage.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple, Protocol

import numpy as np

from riga.errors import DegenerateGeometryError, InputError
from riga.geometry.cloud import PointCloud
from riga.geometry.fpfh import fpfh_correspondences
from riga.geometry.overlap import correspondence_inliers, overlap_ratio
from riga.geometry.se3 import moments_rms_apart, point_moments
from riga.model.frame import PreparedFrame
from riga.model.matching import Correspondences
from riga.registration.arbiter import arbitrate, fpfh_choice, fpfh_support, normal_fitness
from riga.registration.estimators import Estimator, Icp, PoseEstimate, PoseProblem, Refined
from riga.registration.result import RegistrationResult, Timings, descriptors_of, support_fields


@dataclass
class PosePair:
    """A pair after description and matching: what every pose stage starts from.

    source, target: the validated clouds; source_frame, target_frame: the prepared frames
    (CPU, float64); frames: the same on the model's device and dtype; source_descriptors,
    target_descriptors: the network's description; sets: RIGA's correspondences of each
    node-pair set ((consensus, ranking) when both were matched for the arbiter, else one);
    timings: load, preprocessing, network and matching; matching_s: the seconds of the
    matching; arbiter: the config asked for the arbiter; refined: matched for an estimator with
    ICP; seed: the sampling's; memo: work that several estimators on this pair share (the second
    pose's FPFH matches, the FPFH matches beside RIGA's) with the seconds it took.
    """

    source: PointCloud
    target: PointCloud
    source_frame: PreparedFrame
    target_frame: PreparedFrame
    frames: tuple
    source_descriptors: Any
    target_descriptors: Any
    sets: tuple[Correspondences, ...]
    timings: Timings
    matching_s: float
    arbiter: bool
    refined: bool
    seed: int
    memo: dict = field(default_factory=dict)

    def shared(self, key, compute):
        """``compute()`` once per pair and key -> (value, seconds it took, whether it was reused)."""
        reused = key in self.memo
        if not reused:
            t = time.perf_counter()
            value = compute()
            self.memo[key] = (value, time.perf_counter() - t)
        value, seconds = self.memo[key]
        return value, seconds, reused


class CorrespondenceSet(NamedTuple):
    """One set of correspondences as the estimators read it: the pose problem, the (C, 2) rows
    of the input clouds that each correspondence joins, and how many of them are FPFH matches."""

    problem: PoseProblem
    rows: np.ndarray
    num_fpfh: int


class Outcome(NamedTuple):
    """A policy's answer: the pose, the set it was estimated from, what to record in the
    result's info, and seconds of shared work reused from another estimator on the pair."""

    pose: PoseEstimate
    chosen: CorrespondenceSet
    info: dict
    shared_s: float = 0.0


class Policy(Protocol):
    name: str

    def __call__(self, pair: PosePair, sets: list[CorrespondenceSet], say) -> Outcome: ...


def correspondence_set(sp: PreparedFrame, tp: PreparedFrame, corr: Correspondences, fpfh=None) -> CorrespondenceSet:
    """The :class:`CorrespondenceSet` of RIGA's correspondences ``corr``, grouped by node pair,
    then the ``fpfh`` matches ((src rows, tgt rows, Lowe ratios) of the prepared clouds, or
    None), each in a group of its own after RIGA's node pairs, with its ratio as confidence."""
    src_rows = corr.src_rows.cpu().numpy()
    tgt_rows = corr.tgt_rows.cpu().numpy()
    confidence = corr.confidence.double().cpu().numpy()
    groups = corr.pair.cpu().numpy()
    num_fpfh = 0
    if fpfh is not None:
        fs, ft, ratio = fpfh
        first = int(groups.max()) + 1 if len(groups) else 0
        src_rows, tgt_rows = np.concatenate([src_rows, fs]), np.concatenate([tgt_rows, ft])
        confidence = np.concatenate([confidence, ratio])
        groups = np.concatenate([groups, first + np.arange(len(fs))])
        num_fpfh = len(fs)
    problem = PoseProblem(sp.points[src_rows], tp.points[tgt_rows], confidence, groups, sp.points, tp.points,
                          tp.normals)
    return CorrespondenceSet(problem, np.stack([sp.rows[src_rows], tp.rows[tgt_rows]], 1).astype(np.int64), num_fpfh)


def _summed_stages(poses) -> dict:
    out: dict = {}
    for p in poses:
        for k, v in (p.stages or {}).items():
            out[k] = out.get(k, 0.0) + v
    return out


# ---------------------------------------------------------------------------- policies


@dataclass(frozen=True)
class Estimate:
    """The estimator on the first set: the paper's pose stage."""

    estimator: Estimator

    @property
    def name(self) -> str:
        return self.estimator.name

    def __call__(self, pair: PosePair, sets: list[CorrespondenceSet], say) -> Outcome:
        return Outcome(self.estimator(sets[0].problem), sets[0], {})


@dataclass(frozen=True)
class Arbitrated:
    """Of the consensus's and the ranking's node pairs (sets 0 and 1), the pose with more cross
    support (``policies.arbiter``; not in the paper; :func:`~riga.registration.arbiter.arbitrate`).

    Both global poses first. When they agree (RMS distance over the prepared source points below
    ``agree_below``, the finest ICP threshold), ICP would refine both into one basin: the
    ranking's is refined alone. Otherwise each is refined and the arbiter picks. Without ICP the
    pair is matched with the ranking's node pairs alone (one set), whose pose stands: cross
    support on unrefined poses chose the right one on 2 of the 8 tuning pairs where the sets
    disagree, against 7 after ICP (docs/presets.md).
    """

    estimator: Estimator
    inlier_threshold: float
    agree_below: float

    @property
    def name(self) -> str:
        return self.estimator.name

    def __call__(self, pair: PosePair, sets: list[CorrespondenceSet], say) -> Outcome:
        est = self.estimator
        if len(sets) < 2 or not isinstance(est, Refined):
            return Outcome(est(sets[0].problem), sets[0],
                           {"node_pairs": "ranking", "arbiter": "no ICP", "arbiter_support": None})
        consensus, ranked = sets[0].problem, sets[1].problem
        poses = [est.first(p) for p in (consensus, ranked)]
        stages = _summed_stages(poses)
        spread = point_moments(ranked.source_points)
        apart = moments_rms_apart(poses[0].transformation, poses[1].transformation, spread)
        if apart < self.agree_below:
            pose = est.then(ranked, poses[1].transformation)
            info = {"node_pairs": "ranking", "arbiter": "poses agree", "arbiter_support": None}
            return Outcome(PoseEstimate(pose.transformation, pose.inliers, {**stages, **(pose.stages or {})}),
                           sets[1], info)
        poses = [est.then(p, q.transformation) for p, q in zip((consensus, ranked), poses)]
        stages.update(_summed_stages(poses))
        choice = arbitrate(poses[1].transformation, poses[0].transformation, (ranked.src, ranked.tgt),
                           (consensus.src, consensus.tgt), self.inlier_threshold)
        k = 0 if choice.use_consensus else 1
        info = {"node_pairs": ("consensus", "ranking")[k], "arbiter": "cross support",
                "arbiter_support": {"ranking": choice.ranked_support, "consensus": choice.consensus_support}}
        return Outcome(PoseEstimate(poses[k].transformation, poses[k].inliers, stages), sets[k], info)


@dataclass(frozen=True)
class SecondPose:
    """A second pose from FPFH's own mutual matches of the prepared clouds (``policies.second_pose``;
    not in the paper; docs/presets.md, "A second pose from FPFH").

    After ``inner``: when RIGA's pose has fewer than ``below`` inlier correspondences (0: always),
    the matches of :func:`~riga.geometry.fpfh.fpfh_correspondences` (all mutual ones, or the
    ``max_matches`` with the best Lowe ratio; Lowe's ratio as confidence, each its own group;
    FPFH's voxel ``voxel``) are estimated by ``estimator`` and
    :func:`~riga.registration.arbiter.fpfh_choice` keeps one of the two poses by its ``choice``
    rule (``policies.second_pose.choice``). The matches are computed once per pair and shared by
    every estimator run on it (:meth:`PosePair.shared`).
    """

    inner: Any
    estimator: Estimator
    below: int
    points: int
    voxel: float
    inlier_threshold: float
    agree_below: float
    seed: int = 0
    choice: str = "inliers"
    max_matches: int = 0

    @property
    def name(self) -> str:
        return self.inner.name

    def __call__(self, pair: PosePair, sets: list[CorrespondenceSet], say) -> Outcome:
        out = self.inner(pair, sets, say)
        t = time.perf_counter()
        second, record, shared_s = self._second(pair, out, say)
        info = {**out.info, "fpfh_pose": record}
        stages = {**(out.pose.stages or {}), "fpfh_pose_s": time.perf_counter() - t + shared_s}
        if second is None:
            return Outcome(out.pose._replace(stages=stages), out.chosen, info, out.shared_s + shared_s)
        pose, chosen = second
        return Outcome(pose._replace(stages={**(pose.stages or {}), **stages}), chosen, info, out.shared_s + shared_s)

    def _second(self, pair: PosePair, out: Outcome, say):
        thr, problem, pose = self.inlier_threshold, out.chosen.problem, out.pose
        sp, tp = pair.source_frame, pair.target_frame
        own = int(correspondence_inliers(pose.transformation, problem.src, problem.tgt, thr).sum())
        if self.below and own >= self.below:
            return None, {"estimated": False, "riga_inliers": own}, 0.0
        say("a second pose from FPFH matches")
        key = ("fpfh_pose", float(self.voxel), int(self.points), int(self.seed), int(self.max_matches))
        fpfh, seconds, reused = pair.shared(key, lambda: fpfh_correspondences(
            sp.points, sp.normals, tp.points, tp.normals, self.voxel, max_matches=self.max_matches or None,
            points=self.points, seed=self.seed))
        shared_s = seconds if reused else 0.0
        if len(fpfh[0]) < 3:
            return None, {"estimated": False, "riga_inliers": own, "fpfh_matches": len(fpfh[0])}, shared_s
        fset = correspondence_set(sp, tp, Correspondences.empty("cpu"), fpfh)
        try:
            fpose = self.estimator(fset.problem)
        except (InputError, DegenerateGeometryError) as e:  # degenerate FPFH matches: RIGA's pose stands
            return None, {"estimated": False, "riga_inliers": own, "fpfh_matches": len(fpfh[0]),
                          "error": str(e)}, shared_s
        fproblem = fset.problem
        support = fpfh_support(pose.transformation, fpose.transformation, (problem.src, problem.tgt),
                               (fproblem.src, fproblem.tgt), thr)
        apart = moments_rms_apart(pose.transformation, fpose.transformation, point_moments(sp.points))
        agree = apart < self.agree_below
        normals = None
        if self.choice == "inliers+normals" and not agree:
            from scipy.spatial import cKDTree

            tree = cKDTree(tp.points)
            normals = tuple(normal_fitness(T, sp.points, sp.normals, tp.points, tp.normals, self.agree_below, tree=tree)
                            for T in (pose.transformation, fpose.transformation))  # reach: the finest ICP threshold
        use = fpfh_choice(support, agree, self.choice, normals)
        record = {"estimated": True, "riga_inliers": own, "chosen": bool(use), "apart_m": apart, "choice": self.choice,
                  "support": support._asdict(), "transformation": fpose.transformation.tolist(),
                  "riga_transformation": pose.transformation.tolist(),
                  "fitness": {"riga": overlap_ratio(sp.points, tp.points, pose.transformation, thr),
                              "fpfh": overlap_ratio(sp.points, tp.points, fpose.transformation, thr)}}
        if normals is not None:
            record["normal_fitness"] = {"riga": normals[0], "fpfh": normals[1]}
        return ((fpose, fset) if use else None), record, shared_s


@dataclass(frozen=True)
class Verified:
    """Hypothesis verification after ``inner`` (``policies.verify``; not in the paper;
    :mod:`riga.registration.verify`): the inner pose, SC²'s best distinct hypotheses and the best
    node-pair poses of the chosen correspondences, and the 180° flips of the first, each scored
    on the whole prepared clouds after a short ICP (fitness minus free space seen through by the
    other cloud's sensor, by default); the best replaces the inner pose. On near-symmetric shapes
    and long halls the flipped or slid pose gathers as many correspondence inliers as the true
    one, while the clouds still tell them apart (experiments/flip-analysis/README.md)."""

    inner: Any
    options: Any  # riga.config.VerifyOptions, threshold resolved
    sc2: Any  # riga.config.Sc2Options of the preset (its hypotheses' settings)
    lgr: Any  # riga.config.LgrOptions (the node-pair hypotheses' settings)
    inlier_threshold: float
    unknown_sensor: bool  # a cloud without a sensor has none (the preset orients normals otherwise)
    seed: int = 0

    @property
    def name(self) -> str:
        return self.inner.name

    def candidates(self, pose: np.ndarray, problem: PoseProblem) -> list[np.ndarray]:
        """The inner pose first, then SC²'s and the node pairs' hypotheses (the flips are the verifier's)."""
        from riga.registration.estimators import local_hypotheses
        from riga.registration.verify import sc2_hypotheses

        o, hyps = self.options, [pose]
        if problem.num_correspondences < 3:
            return hyps
        if o.sc2_hypotheses > 0:
            s = self.sc2
            hyps += list(sc2_hypotheses(
                problem.src, problem.tgt, problem.confidence, inlier_threshold=s.threshold or self.inlier_threshold,
                num_seeds=s.seeds, k1=s.k1, k2=s.k2, max_correspondences=s.max_correspondences,
                refine_iterations=s.refine_iterations, seed=self.seed,
                groups=problem.groups if s.distinct_groups else None, top=o.sc2_hypotheses).transformations)
        if o.node_pair_hypotheses > 0:
            hyps += local_hypotheses(problem.src, problem.tgt, problem.group_ids(), problem.confidence,
                                     self.lgr.inlier_threshold, o.node_pair_hypotheses, self.lgr.min_correspondences)
        return hyps

    def __call__(self, pair: PosePair, sets: list[CorrespondenceSet], say) -> Outcome:
        from riga.registration.verify import HypothesisVerifier

        out = self.inner(pair, sets, say)
        problem = out.chosen.problem
        if self.options.below:
            own = int(correspondence_inliers(out.pose.transformation, problem.src, problem.tgt,
                                             self.inlier_threshold).sum())
            if own >= self.options.below:  # support enough: the pose stands unverified
                return Outcome(out.pose, out.chosen, {**out.info, "verification": {
                    "index": 0, "candidates": 0, "replaced": False, "skipped_inliers": own}}, out.shared_s)
        say("verifying the pose against the whole clouds")
        t = time.perf_counter()
        hyps = self.candidates(out.pose.transformation, problem)
        hyp_s = time.perf_counter() - t  # SC²'s and the node pairs' hypotheses count as verification
        sp, tp = pair.source_frame, pair.target_frame
        # a cloud's own sensor; else its origin where the preset orients normals toward a sensor, else
        # unknown (no free-space term; the verifier orients the normals toward a known sensor itself)
        sensor = lambda f: f.sensor if f.sensor is not None else (None if self.unknown_sensor else np.zeros(3))  # noqa: E731
        v = HypothesisVerifier(self.options)(hyps, sp.points, sp.normals, sensor(sp), tp.points, tp.normals, sensor(tp),
                                             (sp.spacing, tp.spacing))
        info = {**out.info, "verification": {
            "index": int(v.index), "candidates": len(v.scores), "replaced": bool(v.index != 0),
            "scores": [{"fitness": s.fitness, "free_space": s.free_space, "score": s.score} for s in v.scores]}}
        stages = {**(out.pose.stages or {}), "verify_s": hyp_s + v.seconds}
        if v.index == 0:
            return Outcome(out.pose._replace(stages=stages), out.chosen, info, out.shared_s)
        inl = correspondence_inliers(v.transformation, problem.src, problem.tgt, self.inlier_threshold)
        return Outcome(PoseEstimate(v.transformation, inl, stages), out.chosen, info, out.shared_s)


# ---------------------------------------------------------------------------- the stage


@dataclass(frozen=True)
class PoseStage:
    """Sets -> policy chain -> result (module docstring). ``fpfh_matches``: the options of the
    FPFH matches beside RIGA's (count 0: none); ``voxel``: the FPFH voxel (the sampling's)."""

    policy: Any
    config_name: str
    inlier_threshold: float
    min_inliers: int
    fpfh_matches: Any
    voxel: float

    @property
    def name(self) -> str:
        return self.policy.name

    def sets(self, pair: PosePair, say) -> list[CorrespondenceSet]:
        """RIGA's correspondences of each node-pair set as :class:`CorrespondenceSet`, with the FPFH
        matches beside them when asked; their seconds go to ``pair.timings.stages['fpfh_s']``."""
        sp, tp = pair.source_frame, pair.target_frame
        fpfh = None
        if self.fpfh_matches.count > 0:
            o = self.fpfh_matches
            say("FPFH matches" + (f" fused with RIGA's (λ = {o.fusion:g})" if o.fusion > 0 else ""))
            from riga.registration.fusion import extra_fpfh_matches

            fpfh, seconds, _ = pair.shared(("fpfh_matches", o.count, o.fusion, o.points), lambda: extra_fpfh_matches(
                pair, o, self.voxel))
            pair.timings.stages["fpfh_s"] = seconds
        return [correspondence_set(sp, tp, c, fpfh) for c in pair.sets]

    def __call__(self, pair: PosePair, keep_descriptors: bool = False, say=None) -> RegistrationResult:
        say = say or (lambda msg: None)
        t1 = time.perf_counter()
        sets = self.sets(pair, say)
        timings = Timings(pair.timings.description_s, 0.0, dict(pair.timings.stages))
        say(f"estimating the pose ({self.name}, {sets[0].problem.num_correspondences} correspondences)")
        out = self.policy(pair, sets, say)
        timings.stages.update(out.pose.stages or {})
        timings.registration_s = pair.matching_s + time.perf_counter() - t1 + out.shared_s
        sp, tp = pair.source_frame, pair.target_frame
        problem = out.chosen.problem
        result = RegistrationResult(
            transformation=out.pose.transformation, correspondences=out.chosen.rows, confidence=problem.confidence,
            timings=timings, estimator=self.name, source=pair.source, target=pair.target,
            info={"config": self.config_name, "num_source_points": len(sp.points),
                  "num_target_points": len(tp.points), "seed": pair.seed, "inlier_threshold": self.inlier_threshold,
                  "fpfh_matches": out.chosen.num_fpfh, **out.info},
            node_pair=problem.groups, prepared=(sp, tp),
            **support_fields(out.pose.transformation, problem, self.inlier_threshold, self.min_inliers))
        if keep_descriptors:
            result.source_descriptors = descriptors_of(sp, pair.source_descriptors)
            result.target_descriptors = descriptors_of(tp, pair.target_descriptors)
        return result


def second_pose_estimator(est: Estimator, config, seed: int = 0) -> Estimator:
    """``est`` with its ICP at ``policies.second_pose.icp_scales`` for the FPFH pose (``est`` itself
    when those are null or ``est`` has no ICP; its global estimator alone for [])."""
    scales = config.policies.second_pose.icp_scales
    if scales is None or not isinstance(est, Refined) or not isinstance(est.then, Icp):
        return est
    if len(scales) == 0:
        return est.first
    return Refined(est.first, replace(est.then, thresholds=tuple(Icp.from_config(config, seed, scales).thresholds)))


def build_pose_stage(config, est: Estimator, seed: int = 0) -> PoseStage:
    """The pose stage ``config`` composes around ``est`` (module docstring)."""
    p, e = config.policies, config.estimator
    agree_below = min(e.icp_thresholds(config.sampling.voxel_size))
    policy = (Arbitrated(est, e.inlier_threshold, agree_below)
              if p.arbiter and config.matching.consensus_candidates > 0 and not p.fpfh_matches.only else Estimate(est))
    if p.second_pose.enabled:
        voxel = config.sampling.voxel_size or e.inlier_threshold / 4  # 2.5 cm at indoor's 10 cm, the baseline's ratio
        policy = SecondPose(policy, second_pose_estimator(est, config, seed), p.second_pose.below, p.second_pose.points,
                            voxel, e.inlier_threshold, agree_below, seed, p.second_pose.choice,
                            p.second_pose.max_matches)
    if p.verify.enabled:
        policy = Verified(policy, p.verify.resolved(e.inlier_threshold), e.sc2, e.lgr, e.inlier_threshold,
                          config.sampling.normal_orientation != "sensor", seed)
    return PoseStage(policy, config.name, e.inlier_threshold, e.min_inliers, p.fpfh_matches,
                     config.sampling.voxel_size)


def matches_both_sets(config, refined: bool) -> bool:
    """Whether a pair is matched with both node-pair sets, the consensus's and the ranking's
    (the arbiter with ICP), rather than one."""
    p = config.policies
    return bool(p.arbiter and config.matching.consensus_candidates > 0 and not p.fpfh_matches.only and refined)


def verified_score(result: RegistrationResult) -> float:
    """The verification's score of ``result``'s pose (``policies.verify``: higher is better), +inf
    when the pose stood unverified on its support (``verify.below``), -inf without a verification."""
    v = result.info.get("verification")
    if not v:
        return -np.inf
    if v.get("skipped_inliers") is not None:
        return np.inf
    return float(v["scores"][v["index"]]["score"])


def restarts_settled(runs: list[RegistrationResult], below: float, points: np.ndarray, tolerance: float) -> bool:
    """Whether ``policies.restart_below`` stops the restarts after ``runs``: one run's
    :func:`verified_score` reaches ``below``, or the last run's pose agrees with an earlier one's
    (RMS distance over (N, 3) source ``points`` under the two poses below ``tolerance``): two
    node samplings that land on one pose, a third would most likely land there too."""
    from riga.registration.verify import even_rows

    if max(verified_score(r) for r in runs) >= below:
        return True
    spread = point_moments(points[even_rows(len(points), 1000)])
    return any(moments_rms_apart(r.transformation, runs[-1].transformation, spread) < tolerance for r in runs[:-1])


def best_restart(runs: list[RegistrationResult], by_verified: bool = False) -> RegistrationResult:
    """Of the restarts' results (``policies.restarts``), the one with most inlier correspondences,
    on a tie the higher fitness (then the first), with the summed timings of all and, in
    ``info["restarts"]``, each one's seed, inliers and fitness. ``by_verified``: the highest
    :func:`verified_score` first (``policies.restart_below``), then as before.

    Inliers first, not the fitness: on the 90 real posed tuning pairs, with 3 restarts each, the
    inlier count kept a right pose on 62–65 pairs, the fitness alone on 59–60 (two draws of
    seeds; docs/presets.md, "Restarts")."""
    def key(i: int):
        fit = runs[i].fitness
        own = (runs[i].num_inliers, fit if np.isfinite(fit) else -1.0, -i)
        return (verified_score(runs[i]), *own) if by_verified else own

    k = max(range(len(runs)), key=key)
    best = runs[k]
    stages: dict[str, float] = {}
    for r in runs:
        for name, v in r.timings.stages.items():
            stages[name] = stages.get(name, 0.0) + v
    timings = Timings(sum(r.timings.description_s for r in runs), sum(r.timings.registration_s for r in runs), stages)
    info = {**best.info, "restarts": [{"seed": r.info["seed"], "num_inliers": r.num_inliers, "fitness": r.fitness,
                                       **({"verified_score": verified_score(r)} if by_verified else {})}
                                      for r in runs],
            "restart_chosen": k}
    return replace(best, timings=timings, info=info)


@dataclass(frozen=True)
class Restarts:
    """How many node samplings a pair gets and which result is kept (``policies.restarts`` and
    ``policies.restart_below``): run 0 samples with ``seed``, run k with :func:`restart_seed`;
    another run starts while :meth:`settled` is false; :meth:`best` picks the result.

        restarts = Restarts.of(config, seed)
        runs = []
        for k, seed in enumerate(restarts.seeds()):
            if k and restarts.settled(runs, source_points):
                break
            runs.append(register_once(seed))
        result = restarts.best(runs)
    """

    runs: int
    below: float | None  # restart only while every verified score is below this (None: all runs)
    tolerance: float  # two poses this close (RMS over the source) are one pose
    seed: int = 0

    @classmethod
    def of(cls, config, seed: int = 0) -> "Restarts":
        p = config.policies
        return cls(int(p.restarts), p.restart_below, float(config.estimator.inlier_threshold), int(seed))

    def seeds(self) -> list[int]:
        return [restart_seed(self.seed, k) for k in range(self.runs)]

    def settled(self, runs: list[RegistrationResult], points: np.ndarray) -> bool:
        """Whether no more runs are needed after ``runs`` (:func:`restarts_settled`; never
        without ``below``: then every run is made)."""
        return self.below is not None and restarts_settled(runs, self.below, points, self.tolerance)

    def best(self, runs: list[RegistrationResult]) -> RegistrationResult:
        """The one run as it is, or :func:`best_restart` of several (by the verified score first
        with ``below``)."""
        return runs[0] if len(runs) == 1 else best_restart(runs, by_verified=self.below is not None)


def restart_seed(seed: int, k: int) -> int:
    """The sampling seed of restart ``k``; restart 0 is ``seed`` itself, so one restart is exactly
    the plain registration."""
    return int((seed + 1_000_003 * k) % 2**32)


def reestimate(result: RegistrationResult, est: Estimator, inlier_threshold: float, min_inliers: int) -> RegistrationResult:
    """``result``'s correspondences, another estimator (no new description, matching or policy).
    Timings keep the description and matching of ``result`` and replace the estimation."""
    if not isinstance(result, RegistrationResult):
        raise InputError(f"reestimate needs a RegistrationResult, got {type(result).__name__}")
    sp, tp = result.prepared if result.prepared is not None else (None, None)
    problem = PoseProblem(result.source_points, result.target_points, result.confidence, result.node_pair,
                          None if sp is None else sp.points, None if tp is None else tp.points,
                          None if tp is None else tp.normals)
    pose = est(problem)
    stages = {k: v for k, v in result.timings.stages.items() if k not in ("estimation_s", "icp_s")}
    stages.update(pose.stages or {})
    timings = Timings(result.timings.description_s,
                      stages.get("matching_s", 0.0) + sum((pose.stages or {}).values()), stages)
    return replace(result, transformation=pose.transformation, timings=timings, estimator=est.name,
                   **support_fields(pose.transformation, problem, inlier_threshold, min_inliers))


def second_pose_candidates(info: dict) -> tuple[dict[str, np.ndarray], dict]:
    """Split a result's ``info["fpfh_pose"]`` record (:class:`SecondPose`) into its two candidate
    poses, {"riga": (4, 4), "fpfh": (4, 4)} (empty when the second pose was not estimated), and
    the rest of the record (a copy)."""
    rest = dict(info.get("fpfh_pose") or {})
    if "transformation" not in rest:
        return {}, rest
    return {"riga": np.asarray(rest.pop("riga_transformation"), dtype=np.float64),
            "fpfh": np.asarray(rest.pop("transformation"), dtype=np.float64)}, rest

