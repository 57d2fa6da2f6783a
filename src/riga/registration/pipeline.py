"""Registrator: the whole path of one pair of clouds, top to bottom.

    load -> prepare_frame (preprocessing + grouping) -> RIGA.describe -> RIGA.match
         -> PoseProblem -> estimator (from the config) -> RegistrationResult

Each step is one call into the module that owns it; nothing here re-implements them.
"""

from __future__ import annotations

import time
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import NamedTuple

import numpy as np
import torch

from riga import validate
from riga.errors import DegenerateGeometryError, InputError, WeightsError
from riga.geometry.cloud import PointCloud
from riga.geometry.fpfh import fpfh_correspondences, fpfh_features, most_distinctive
from riga.geometry.neighbors import single_threaded_queries
from riga.geometry.overlap import correspondence_inliers, overlap_ratio
from riga.geometry.se3 import point_distances
from riga.model.config import RigaConfig, yaml_base_presets
from riga.model.frame import PreparedFrame, prepare_frame
from riga.model.matching import NodePairs, ranked_node_pairs, select_node_pairs
from riga.model.riga import RIGA
from riga.model.weights import file_sha256, load_weights, shipped_weights, weights_config, yaml_weights
from riga.registration.arbiter import arbitrate, fpfh_choice, fpfh_support
from riga.registration.estimators import Estimator, Icp, PoseEstimate, PoseProblem, Refined, build_estimator
from riga.registration.fusion import fused_features, mutual_nearest, point_node_descriptors
from riga.registration.result import Descriptors, RegistrationResult, Timings


def _as_cloud(x, name: str) -> PointCloud:
    if isinstance(x, PointCloud):
        return x
    from riga.geometry.io import load_cloud

    return load_cloud(x, name=name)


def _load_pair(source, target, source_sensor=None, target_sensor=None) -> tuple[PointCloud, PointCloud, Timings]:
    """Both clouds read and checked (finite coordinates), with the given (validated) sensors,
    and Timings holding the seconds this took as ``load_s``."""
    t0 = time.perf_counter()
    src_cloud, tgt_cloud = _as_cloud(source, "source"), _as_cloud(target, "target")
    validate.coordinates(src_cloud.points, "source")
    validate.coordinates(tgt_cloud.points, "target")
    if source_sensor is not None:
        src_cloud = src_cloud.with_sensor(source_sensor)
    if target_sensor is not None:
        tgt_cloud = tgt_cloud.with_sensor(target_sensor)
    return src_cloud, tgt_cloud, Timings(stages={"load_s": time.perf_counter() - t0})


def resolve_config(config: str | Path | RigaConfig, voxel_size: float | None = None) -> tuple[RigaConfig, str | None]:
    """A preset name, a YAML path or a :class:`RigaConfig` -> (validated config, preset name or None);
    ``voxel_size`` overrides the sampling voxel."""
    preset = None
    if isinstance(config, RigaConfig):
        cfg = config
    elif isinstance(config, Path) or str(config).endswith((".yaml", ".yml")):
        cfg = RigaConfig.from_yaml(config)
    else:
        preset = str(config)
        cfg = RigaConfig.preset(preset)
    if voxel_size is not None:
        cfg = cfg.replace(sampling={"voxel_size": float(voxel_size)})
    return cfg.validate(), preset


class Registrator:
    """Holds a loaded model and registers many pairs with it.

    Args:
        config: a preset name (``indoor``, ``object``, ``outdoor``, ``paper-3dmatch``,
            ``paper-modelnet``), a YAML path, or a :class:`RigaConfig`.
        weights: ``"default"`` (the weights shipped for the preset, else untrained with a
            warning), a ``.safetensors`` path, or None (untrained, seeded).
        device: torch device; the model and all tensors live there.
        dtype: torch.float32 (default) or torch.float64.
        seed: seeds FPS, support subsets, RANSAC (not thread-deterministic in Open3D:
            :func:`~riga.registration.estimators.estimate_ransac`) and (untrained) weights;
            the caller's random generators are left as they were.
        voxel_size: overrides the config's voxel size (0 disables downsampling).
        restarts: overrides ``estimator.restarts`` (register R times, each with its own node
            sampling, and keep the result with most inlier correspondences).
    """

    def __init__(self, config: str | Path | RigaConfig = "indoor", weights: str | Path | None = "default",
                 device: str | torch.device = "cpu", dtype: torch.dtype = torch.float32, seed: int = 0,
                 voxel_size: float | None = None, restarts: int | None = None):
        self.seed = validate.seed(seed)
        weights = _weights_value(weights)
        if not isinstance(config, (RigaConfig, str, Path)):
            raise InputError(f"config must be a preset name, a YAML path or a RigaConfig, got {config!r}")
        if dtype not in (torch.float32, torch.float64):
            raise InputError(f"dtype must be torch.float32 or torch.float64, got {dtype!r}")
        voxel_size = validate.real(voxel_size, "voxel_size", minimum=0.0, allow_none=True)
        self.config, self.preset = resolve_config(config, voxel_size)
        if restarts is not None:
            restarts = validate.integer(restarts, "restarts", minimum=1)
            self.config = self.config.replace(estimator={"restarts": restarts}).validate()
        self.device = torch.device(validate.torch_device(device))
        self.dtype = dtype
        self.estimator: Estimator = build_estimator(self.config, seed=self.seed)
        with torch.random.fork_rng(devices=[]):  # untrained weights from the seed, the caller's RNG untouched
            torch.manual_seed(self.seed)
            self.model = RIGA.from_config(self.config)
        self.weights_path: Path | None = None
        if weights == "default":
            weights = shipped_weights(self.preset) if self.preset else None
            misfit = False  # a YAML's base preset ships weights that do not fit it
            if self.preset is None and not isinstance(config, RigaConfig):
                weights = yaml_weights(config)  # the YAML's own weights: key, if it has one
            if weights is None and self.preset is None:
                self.weights_path, misfit = self._load_base_weights(config)
            if weights is None and self.weights_path is None:
                what = (f"no shipped weights fit {config}" if misfit
                        else f"a RigaConfig object ({self.config.name!r}) gets no shipped weights by default"
                        if isinstance(config, RigaConfig)
                        else f"no trained weights are shipped for {self.config.name!r}")
                warnings.warn(f"{what}: using untrained (seeded random) weights; descriptors are rotation "
                              f"invariant but not learned (pass weights trained for this network)")
        if weights is not None:
            load_weights(self.model, weights, self.config)
            self.weights_path = Path(weights)
        self.model.to(device=self.device, dtype=self.dtype).eval()

    def _load_base_weights(self, config) -> tuple[Path | None, bool]:
        """For a YAML config: load the shipped weights of the nearest preset it builds on
        (``base``) that ships weights, if they fit its network and inputs. Returns (their path,
        False); (None, True) with a warning that names what does not fit when they do not
        (``load_weights`` refuses before it changes the model); (None, False) when no base ships any."""
        if isinstance(config, RigaConfig):
            return None, False
        for name in yaml_base_presets(config):
            path = shipped_weights(name)
            if path is None:
                continue
            try:
                load_weights(self.model, path, self.config)
            except WeightsError as e:
                warnings.warn(f"{config}: the weights shipped for its base preset {name!r} do not fit it ({e})")
                return None, True
            return path, False
        return None, False

    @property
    def weights_sha256(self) -> str | None:
        return None if self.weights_path is None else file_sha256(self.weights_path)

    @classmethod
    def from_weights(cls, path: str | Path, **kw) -> "Registrator":
        """A Registrator whose configuration is the one stored in the weights file."""
        cfg = weights_config(path)
        if cfg is None:
            raise InputError(f"{path} stores no configuration; pass config= as well")
        return cls(cfg, weights=path, **kw)

    # ---- stages -----------------------------------------------------------------------
    def prepare(self, cloud: PointCloud, name: str, use_file_normals: bool = False,
                seed: int | None = None) -> PreparedFrame:
        """:func:`~riga.model.frame.prepare_frame` under this config and seed (or ``seed``;
        frame on the CPU, float64)."""
        return prepare_frame(cloud, self.config, name, use_file_normals, self.seed if seed is None else seed)

    def _prepare_both(self, source: PointCloud, target: PointCloud,
                      use_file_normals: bool, seed: int | None = None) -> tuple[PreparedFrame, PreparedFrame]:
        """:meth:`prepare` of both clouds; in two threads when torch may use more than one.

        The two preparations share nothing and are deterministic, so the frames are the same
        either way; NumPy's and SciPy's kernels release the GIL, so the second cloud's normals
        run on the core the first leaves idle. In the threads each KD-tree query runs on one core
        (:func:`~riga.geometry.neighbors.single_threaded_queries`): both threads' all-core queries
        fought over the cores (0.63-0.68 s against 0.47-0.54 s for a 3DMatch pair, same frames).
        An error is the source's first, as in sequence.
        """
        if torch.get_num_threads() < 2:
            return (self.prepare(source, "source", use_file_normals, seed),
                    self.prepare(target, "target", use_file_normals, seed))

        def one_core(cloud: PointCloud, name: str) -> PreparedFrame:
            with single_threaded_queries():
                return self.prepare(cloud, name, use_file_normals, seed)

        with ThreadPoolExecutor(2) as pool:
            fs = pool.submit(one_core, source, "source")
            ft = pool.submit(one_core, target, "target")
            return fs.result(), ft.result()  # the pool waits for both before an error leaves

    def estimator_for(self, method: str | None = None, icp: bool | None = None) -> Estimator:
        """This Registrator's estimator, or the one ``method`` / ``icp`` ask for instead."""
        if method is None and icp is None:
            return self.estimator
        return build_estimator(self.config, method, icp, self.seed)

    def estimate(self, problem: PoseProblem, estimator: str | None = None, icp: bool | None = None) -> PoseEstimate:
        """The pose of ``problem`` by this Registrator's estimator, or by ``estimator`` / ``icp``."""
        return self.estimator_for(estimator, icp)(problem)

    # ---- the whole path ---------------------------------------------------------------
    def register(self, source, target, *, source_sensor=None, target_sensor=None, estimator: str | None = None,
                 icp: bool | None = None, use_file_normals: bool = False,
                 keep_descriptors: bool = False, progress=None) -> RegistrationResult:
        """Register ``source`` into ``target``.

        Args:
            source, target: paths, (N, 3) arrays, Open3D clouds or PointClouds.
            source_sensor, target_sensor: (3,) sensor positions in each cloud's own frame,
                for orienting normals (default: the cloud's own, else its origin).
            estimator: ``sc2`` | ``ransac`` | ``lgr`` | ``svd`` (default from the config).
            icp: refine with point-to-plane ICP (default from the config).
            keep_descriptors: attach :class:`Descriptors` of both clouds to the result.
            progress: optional callable receiving a short message as each stage starts.
        """
        source_sensor = validate.vector3(source_sensor, "source_sensor")
        target_sensor = validate.vector3(target_sensor, "target_sensor")
        icp = validate.flag(icp, "icp")
        est = self.estimator_for(estimator, icp)  # an unknown estimator is refused before any work
        use_file_normals = validate.flag(use_file_normals, "use_file_normals", allow_none=False)
        keep_descriptors = validate.flag(keep_descriptors, "keep_descriptors", allow_none=False)
        if progress is not None and not callable(progress):
            raise InputError(f"progress must be a callable or None, got {progress!r}")
        say = progress or (lambda msg: None)
        t0 = time.perf_counter()
        src_cloud, tgt_cloud, timings = _load_pair(source, target, source_sensor, target_sensor)
        restarts = self.config.estimator.restarts
        if restarts == 1:
            return self._register_once(src_cloud, tgt_cloud, est, use_file_normals, keep_descriptors, say, timings,
                                       t0, self.seed)
        runs = []
        for k in range(restarts):
            if k:
                say(f"restart {k + 1} of {restarts}")
            runs.append(self._register_once(src_cloud, tgt_cloud, est, use_file_normals, keep_descriptors, say,
                                            Timings(stages=dict(timings.stages)) if k == 0 else Timings(),
                                            time.perf_counter(), restart_seed(self.seed, k)))
        return _best_restart(runs)

    def _register_once(self, src_cloud: PointCloud, tgt_cloud: PointCloud, est: Estimator, use_file_normals: bool,
                       keep_descriptors: bool, say, timings: Timings, t0: float, seed: int) -> RegistrationResult:
        """:meth:`register` from the validated clouds on: one sampling (``seed``), description,
        matching and estimation."""
        matched = self._describe_and_match(src_cloud, tgt_cloud, isinstance(est, Refined), use_file_normals, say,
                                           timings, t0, seed)
        return self._estimate_matched(matched, est, keep_descriptors, say)

    def match_pair(self, source, target, *, estimator: str | None = None, icp: bool | None = None,
                   use_file_normals: bool = False) -> "MatchedPair":
        """:meth:`register` up to the pose: the clouds prepared, described and matched, as a
        :class:`MatchedPair` that :meth:`estimate_matched` turns into the result of each estimator.

        ``estimate_matched(match_pair(s, t, estimator=e), e)`` is ``register(s, t, estimator=e)``
        (the same pose, correspondences and support; the timings of its own run). Several
        estimators share one description this way (the benchmark's RIGA rows): each still runs
        its own arbitration between node-pair sets, second pose and ICP. ``estimator`` / ``icp``
        decide only whether both node-pair sets are matched (the arbiter needs ICP); an estimator
        needs a pair matched for one with ICP if it has ICP, and without if not. Refused under ``estimator.restarts`` > 1, where every
        restart samples anew: register each estimator instead.
        """
        if self.config.estimator.restarts != 1:
            raise InputError("match_pair needs estimator.restarts = 1 (every restart samples and describes anew); "
                             "call register for each estimator")
        est = self.estimator_for(estimator, validate.flag(icp, "icp"))
        use_file_normals = validate.flag(use_file_normals, "use_file_normals", allow_none=False)
        t0 = time.perf_counter()
        src_cloud, tgt_cloud, timings = _load_pair(source, target)
        return self._describe_and_match(src_cloud, tgt_cloud, isinstance(est, Refined), use_file_normals,
                                        lambda msg: None, timings, t0, self.seed)

    def estimate_matched(self, matched: "MatchedPair", estimator: str | None = None,
                         icp: bool | None = None) -> RegistrationResult:
        """The result of ``estimator`` (default from the config) on a :meth:`match_pair`: its
        arbitration, second pose and ICP as :meth:`register` runs them. The timings are the
        shared description's and matching's plus this estimation's; the FPFH matches of the
        second pose are computed once per pair and charged to every estimator that uses them."""
        est = self.estimator_for(estimator, validate.flag(icp, "icp"))
        if isinstance(est, Refined) != matched.refined:
            with_icp = "with" if matched.refined else "without"
            raise InputError(f"estimator {est.name!r} and the pair's matching differ in ICP (the pair was "
                             f"matched for an estimator {with_icp} it); call match_pair with the same estimator and icp")
        return self._estimate_matched(matched, est, False, lambda msg: None)

    def _describe_and_match(self, src_cloud: PointCloud, tgt_cloud: PointCloud, refined: bool,
                            use_file_normals: bool, say, timings: Timings, t0: float, seed: int) -> "MatchedPair":
        """Preparation, description and matching of :meth:`register` (``refined``: the estimator
        refines with ICP, so the arbiter's two node-pair sets are both matched)."""
        t = time.perf_counter()
        say(f"preprocessing source and target ({len(src_cloud)} + {len(tgt_cloud)} points): downsampling, normals, nodes")
        sp, tp = self._prepare_both(src_cloud, tgt_cloud, use_file_normals, seed)
        sf, tf = sp.frame.to(self.device, self.dtype), tp.frame.to(self.device, self.dtype)
        timings.stages["preprocess_s"] = time.perf_counter() - t

        t = time.perf_counter()
        say(f"describing {len(sp.points)} + {len(tp.points)} points")
        with torch.no_grad():
            ds, dt = self.model.describe(sf, tf)
        timings.stages["network_s"] = time.perf_counter() - t
        timings.description_s = time.perf_counter() - t0

        t1 = time.perf_counter()
        say("matching coarse to fine")
        m = self.config.matching
        arbiter = m.consensus_arbiter and m.consensus_candidates > 0 and m.coarse_to_fine
        with torch.no_grad():
            if not m.coarse_to_fine:  # the FPFH matches alone (below)
                matched = (_Matched.empty(sf.node_points.device),)
            elif arbiter and refined:  # (consensus, ranking)
                matched = self._match_both(sf, tf, ds, dt)
            elif arbiter:  # without ICP the arbiter keeps the ranking's pose (_arbitrated)
                ranked = ranked_node_pairs(ds.node_proj, dt.node_proj, m, prior=self.model.node_prior(ds, dt))
                matched = (_Matched.of(self.model.match(sf, tf, ds, dt, ranked)),)
            else:
                matched = (_Matched.of(self.model.match(sf, tf, ds, dt)),)
        timings.stages["matching_s"] = time.perf_counter() - t1
        fpfh = None
        if m.fpfh_matches > 0:
            say("FPFH matches" + (f" fused with RIGA's (λ = {m.fpfh_fusion:g})" if m.fpfh_fusion > 0 else ""))
            t = time.perf_counter()
            with torch.no_grad():
                fpfh = self._fpfh_matches(sp, tp, sf, tf, ds, dt, seed)
            timings.stages["fpfh_s"] = time.perf_counter() - t
        problems = [_pose_problem(sp, tp, x, fpfh) for x in matched]
        return MatchedPair(src_cloud, tgt_cloud, sp, tp, ds, dt, matched, problems, timings,
                           time.perf_counter() - t1, arbiter, refined, seed, {})

    def _estimate_matched(self, d: "MatchedPair", est: Estimator, keep_descriptors: bool, say) -> RegistrationResult:
        """The estimation half of :meth:`register` on ``d`` (left unchanged: the timings are a copy)."""
        t1 = time.perf_counter()
        timings = Timings(d.timings.description_s, 0.0, dict(d.timings.stages))
        m = self.config.matching
        sp, tp, matched, problems = d.source_frame, d.target_frame, d.matched, d.problems
        say(f"estimating the pose ({est.name}, {problems[0][0].num_correspondences} correspondences)")
        info = {}
        if d.arbiter and d.refined:
            pose, k, info = self._arbitrated(est, problems[0][0], problems[1][0])
        else:
            pose, k = est(problems[0][0]), 0
            if d.arbiter:
                info = {"node_pairs": "ranking", "arbiter": "no ICP", "arbiter_support": None}
        (problem, rows), chosen = problems[k], matched[k]
        timings.stages.update(pose.stages or {})
        num_fpfh = problem.num_correspondences - len(chosen.src_rows)
        shared_s = 0.0
        if m.fpfh_pose:
            t = time.perf_counter()
            second, info["fpfh_pose"], shared_s = self._fpfh_pose(d, est, pose, problem, say)
            timings.stages["fpfh_pose_s"] = time.perf_counter() - t + shared_s
            if second is not None:
                pose, (problem, rows) = second
                num_fpfh = problem.num_correspondences
        timings.registration_s = d.matching_s + time.perf_counter() - t1 + shared_s

        result = RegistrationResult(
            transformation=pose.transformation,
            correspondences=rows,
            confidence=problem.confidence,
            timings=timings,
            estimator=est.name,
            source=d.source,
            target=d.target,
            info={"config": self.config.name, "num_source_points": len(sp.points),
                  "num_target_points": len(tp.points), "seed": d.seed,
                  "inlier_threshold": self.config.estimator.inlier_threshold,
                  "fpfh_matches": num_fpfh, **info},
            node_pair=problem.groups,
            prepared=(sp, tp),
            **self._support(pose.transformation, problem),
        )
        if keep_descriptors:
            result.source_descriptors = _descriptors(sp, d.source_descriptors)
            result.target_descriptors = _descriptors(tp, d.target_descriptors)
        return result

    def _fpfh_matches(self, sp, tp, sf, tf, ds, dt, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(src rows, tgt rows, Lowe ratio) of the ``matching.fpfh_matches`` most distinctive mutual
        matches: of FPFH alone (:func:`~riga.geometry.fpfh.fpfh_correspondences`) or, with
        ``matching.fpfh_fusion`` λ > 0, of FPFH fused with RIGA's d̂ (:mod:`riga.registration.fusion`),
        among ``matching.fpfh_points`` points of each cloud when that is > 0."""
        m, voxel = self.config.matching, self.config.sampling.voxel_size
        if m.fpfh_fusion == 0 and m.fpfh_points == 0:
            return fpfh_correspondences(sp.points, sp.normals, tp.points, tp.normals, voxel, m.fpfh_matches)
        feats = []
        for k, (prep, fr, d) in enumerate(((sp, sf, ds), (tp, tf, dt))):
            dev = d.node_proj.device
            rows = torch.arange(len(prep.points), device=dev)
            if 0 < m.fpfh_points < len(rows):
                gen = torch.Generator().manual_seed(int(seed) * 2 + k)
                rows = torch.sort(torch.randperm(len(rows), generator=gen)[:m.fpfh_points]).values.to(dev)
            f = torch.as_tensor(fpfh_features(prep.points, prep.normals, voxel), device=dev)[rows]
            r = point_node_descriptors(d.node_proj, fr.interp_index[rows], fr.interp_distance[rows])
            feats.append((fused_features(f, r, m.fpfh_fusion), rows.cpu().numpy()))
        si, ti, ratio = (x.cpu().numpy() for x in mutual_nearest(feats[0][0], feats[1][0]))
        si, ti, ratio = most_distinctive(feats[0][1][si], feats[1][1][ti], ratio.astype(np.float64), m.fpfh_matches)
        return si, ti, ratio

    def _fpfh_pose(self, d: "MatchedPair", est: Estimator, pose: PoseEstimate, problem: PoseProblem, say):
        """A second pose from FPFH's own mutual matches (``matching.fpfh_pose``) -> ((pose,
        (problem, rows)) when it replaces RIGA's ``pose`` on ``problem``, else None; info;
        the seconds of FPFH matches computed by an earlier estimator on ``d`` and reused here, 0
        when computed now).

        The matches are :func:`~riga.geometry.fpfh.fpfh_correspondences` of the prepared clouds
        (all mutual ones, Lowe's ratio as confidence, each its own group; FPFH's voxel is
        ``sampling.voxel_size``, or ``estimator.inlier_threshold`` / 4 without downsampling), estimated by ``est``
        (the preset's estimator and ICP). :func:`~riga.registration.arbiter.fpfh_choice` keeps one.
        """
        m, thr = self.config.matching, self.config.estimator.inlier_threshold
        sp, tp = d.source_frame, d.target_frame
        own = int(correspondence_inliers(pose.transformation, problem.src, problem.tgt, thr).sum())
        if m.fpfh_pose_below and own >= m.fpfh_pose_below:
            return None, {"estimated": False, "riga_inliers": own}, 0.0
        say("a second pose from FPFH matches")
        voxel = self.config.sampling.voxel_size or thr / 4  # 2.5 cm at indoor's 10 cm, the baseline's ratio
        key = ("fpfh_pose", float(voxel), int(m.fpfh_pose_points), int(self.seed))
        reused = key in d.memo
        if not reused:
            t = time.perf_counter()
            d.memo[key] = (fpfh_correspondences(sp.points, sp.normals, tp.points, tp.normals, voxel,
                                                points=m.fpfh_pose_points, seed=self.seed), time.perf_counter() - t)
        fpfh, seconds = d.memo[key]
        shared_s = seconds if reused else 0.0
        if len(fpfh[0]) < 3:
            return None, {"estimated": False, "riga_inliers": own, "fpfh_matches": len(fpfh[0])}, shared_s
        fproblem, frows = _pose_problem(sp, tp, _Matched.empty("cpu"), fpfh)
        try:
            fpose = self._fpfh_estimator(est)(fproblem)
        except (InputError, DegenerateGeometryError) as e:  # degenerate FPFH matches: RIGA's pose stands
            return None, {"estimated": False, "riga_inliers": own, "fpfh_matches": len(fpfh[0]),
                          "error": str(e)}, shared_s
        support = fpfh_support(pose.transformation, fpose.transformation, (problem.src, problem.tgt),
                               (fproblem.src, fproblem.tgt), thr)
        apart = point_distances(pose.transformation, fpose.transformation, sp.points)
        apart = float(np.sqrt(np.mean(apart * apart)))
        use = fpfh_choice(support, apart < min(self.icp_thresholds))
        info = {"estimated": True, "riga_inliers": own, "chosen": bool(use), "apart_m": apart,
                "support": support._asdict(), "transformation": fpose.transformation.tolist(),
                "riga_transformation": pose.transformation.tolist(),
                "fitness": {"riga": overlap_ratio(sp.points, tp.points, pose.transformation, thr),
                            "fpfh": overlap_ratio(sp.points, tp.points, fpose.transformation, thr)}}
        return ((fpose, (fproblem, frows)) if use else None), info, shared_s

    def _fpfh_estimator(self, est: Estimator) -> Estimator:
        """``est`` with its ICP at ``matching.fpfh_pose_icp_scales`` for the FPFH pose (``est``
        itself when that is null or ``est`` has no ICP; its global estimator alone for [])."""
        scales = self.config.matching.fpfh_pose_icp_scales
        if scales is None or not isinstance(est, Refined) or not isinstance(est.then, Icp):
            return est
        if len(scales) == 0:
            return est.first
        e = replace(self.config.estimator, icp_scales=list(scales))
        return Refined(est.first, replace(est.then, thresholds=tuple(e.icp_thresholds(self.config.sampling.voxel_size))))

    def _match_both(self, sf, tf, ds, dt) -> tuple["_Matched", "_Matched"]:
        """The correspondences of the consensus's node pairs and of the ranking's alone
        (``matching.consensus_arbiter``), from one fine matching of their union: a node pair's
        matches depend on that pair only, so each set's are exactly those of its own matching."""
        m = self.config.matching
        prior = self.model.node_prior(ds, dt)
        cons = select_node_pairs(ds.node_proj, dt.node_proj, m, sf.node_points, tf.node_points, prior)
        ranked = ranked_node_pairs(ds.node_proj, dt.node_proj, m, prior=prior)
        n = int(tf.node_points.shape[0])
        key_r, key_c = ranked.src * n + ranked.tgt, cons.src * n + cons.tgt
        union = NodePairs(*(torch.cat([a, b[~torch.isin(key_c, key_r)]]) for a, b in zip(ranked, cons)))
        key_u = union.src * n + union.tgt
        out = self.model.match(sf, tf, ds, dt, union)
        in_union = (key_c[:, None] == key_u[None, :]).to(torch.int8).argmax(1)  # each consensus pair's slot
        return (_Matched.of(out, in_union), _Matched.of(out, torch.arange(len(ranked.src), device=key_u.device)))

    def _arbitrated(self, est: Estimator, consensus: PoseProblem, ranked: PoseProblem):
        """The pose of the consensus's or the ranking's correspondences
        (``matching.consensus_arbiter``) -> (pose, 0 for the consensus or 1 for the ranking,
        info for the result).

        Both global poses first. When they agree (RMS distance over the prepared source points
        below the finest ICP threshold), ICP would refine both into one basin: the ranking's is
        refined alone. Otherwise each is refined and
        :func:`~riga.registration.arbiter.arbitrate` picks by cross support. ``est`` refines
        (:class:`Refined`): without ICP, :meth:`register` matches and uses the ranking's node
        pairs alone, because cross support on unrefined poses chose the right one on 2 of the
        8 tuning pairs where the two sets disagree, against 7 after ICP (docs/presets.md).
        """
        first, then = est.first, est.then
        problems = (consensus, ranked)
        poses = [first(p) for p in problems]
        stages = _summed_stages(poses)
        tol = min(self.icp_thresholds)
        apart = point_distances(poses[0].transformation, poses[1].transformation, ranked.source_points)
        if float(np.sqrt(np.mean(apart * apart))) < tol:
            pose = then(ranked, poses[1].transformation)
            info = {"node_pairs": "ranking", "arbiter": "poses agree", "arbiter_support": None}
            return PoseEstimate(pose.transformation, pose.inliers, {**stages, **(pose.stages or {})}), 1, info
        poses = [then(p, q.transformation) for p, q in zip(problems, poses)]
        stages.update(_summed_stages(poses))
        choice = arbitrate(poses[1].transformation, poses[0].transformation, (ranked.src, ranked.tgt),
                           (consensus.src, consensus.tgt), self.config.estimator.inlier_threshold)
        k = 0 if choice.use_consensus else 1
        info = {"node_pairs": ("consensus", "ranking")[k], "arbiter": "cross support",
                "arbiter_support": {"ranking": choice.ranked_support, "consensus": choice.consensus_support}}
        return PoseEstimate(poses[k].transformation, poses[k].inliers, stages), k, info

    def reestimate(self, result: RegistrationResult, estimator: str, icp: bool | None = None) -> RegistrationResult:
        """The same correspondences, another pose estimator (no new description/matching).

        ``icp``: refine with ICP as :meth:`register` does (default from the config; needs a
        result of :meth:`register`, which keeps its prepared clouds). Timings keep the
        description and matching of ``result`` and replace the estimation. Under
        ``matching.consensus_arbiter`` these are the correspondences of the set the arbiter
        chose in :meth:`register`; there is no new arbitration.
        """
        sp, tp = result.prepared if result.prepared is not None else (None, None)
        problem = PoseProblem(result.source_points, result.target_points, result.confidence, result.node_pair,
                              None if sp is None else sp.points, None if tp is None else tp.points,
                              None if tp is None else tp.normals)
        est = self.estimator_for(estimator, icp)
        pose = est(problem)
        stages = {k: v for k, v in result.timings.stages.items() if k not in ("estimation_s", "icp_s")}
        stages.update(pose.stages or {})
        timings = Timings(result.timings.description_s,
                          stages.get("matching_s", 0.0) + sum((pose.stages or {}).values()), stages)
        return replace(result, transformation=pose.transformation, timings=timings, estimator=est.name,
                       **self._support(pose.transformation, problem))

    def _support(self, T: np.ndarray, problem: PoseProblem) -> dict:
        """The result's support fields of pose ``T``: inliers under the config's threshold,
        their count and ratio, the fitness on the prepared clouds (nan without them), success."""
        e = self.config.estimator
        inl = correspondence_inliers(T, problem.src, problem.tgt, e.inlier_threshold)
        fitness = (overlap_ratio(problem.source_points, problem.target_points, T, e.inlier_threshold)
                   if problem.source_points is not None else float("nan"))
        return {"inliers": inl, "num_inliers": int(inl.sum()), "inlier_ratio": float(inl.mean()) if len(inl) else 0.0,
                "fitness": fitness, "success": bool(inl.sum() >= e.min_inliers)}

    @property
    def icp_thresholds(self) -> list[float]:
        """ICP distance thresholds in metres, coarse to fine (``icp_threshold`` × ``icp_scales``)."""
        return self.config.estimator.icp_thresholds(self.config.sampling.voxel_size)


def second_pose_candidates(info: dict) -> tuple[dict[str, np.ndarray], dict]:
    """Split a result's ``info["fpfh_pose"]`` record (``matching.fpfh_pose``) into its two
    candidate poses, {"riga": (4, 4), "fpfh": (4, 4)} (empty when the second pose was not
    estimated), and the rest of the record (a copy)."""
    rest = dict(info.get("fpfh_pose") or {})
    if "transformation" not in rest:
        return {}, rest
    return {"riga": np.asarray(rest.pop("riga_transformation"), dtype=np.float64),
            "fpfh": np.asarray(rest.pop("transformation"), dtype=np.float64)}, rest


def restart_seed(seed: int, k: int) -> int:
    """The sampling seed of restart ``k`` (``estimator.restarts``); restart 0 is ``seed`` itself,
    so one restart is exactly the plain registration."""
    return int((seed + 1_000_003 * k) % 2**32)


def _best_restart(runs: list[RegistrationResult]) -> RegistrationResult:
    """Of the restarts' results, the one with most inlier correspondences, on a tie the higher
    fitness (then the first), with the summed timings of all and, in ``info["restarts"]``, each
    one's seed, inliers and fitness.

    Inliers first, not the fitness: on the 90 real posed tuning pairs, with 3 restarts each, the
    inlier count kept a right pose on 62–65 pairs, the fitness alone on 59–60 (two draws of
    seeds; docs/presets.md, "Restarts")."""
    def key(i: int):
        fit = runs[i].fitness
        return runs[i].num_inliers, fit if np.isfinite(fit) else -1.0, -i

    k = max(range(len(runs)), key=key)
    best = runs[k]
    stages: dict[str, float] = {}
    for r in runs:
        for name, v in r.timings.stages.items():
            stages[name] = stages.get(name, 0.0) + v
    timings = Timings(sum(r.timings.description_s for r in runs), sum(r.timings.registration_s for r in runs), stages)
    info = {**best.info, "restarts": [{"seed": r.info["seed"], "num_inliers": r.num_inliers, "fitness": r.fitness}
                                      for r in runs],
            "restart_chosen": k}
    return replace(best, timings=timings, info=info)


def _weights_value(weights):
    """'default', None or a path; anything else is refused at the door."""
    if weights is None or weights == "default":
        return weights
    if isinstance(weights, (str, Path)):
        return weights
    raise InputError(f"weights must be 'default', None or a .safetensors path, got {weights!r}")


@dataclass
class MatchedPair:
    """A pair after :meth:`Registrator.match_pair`: what every estimator starts from.

    source, target: the validated clouds; source_frame, target_frame: the prepared frames;
    source_descriptors, target_descriptors: the network's description; matched: the node-pair
    sets' correspondences (consensus and ranking under the arbiter with ICP, else one set);
    problems: their (PoseProblem, rows); timings: load, preprocessing, network and matching;
    matching_s: the seconds from matching to the problems; arbiter, refined: how it was
    matched; seed: the sampling's; memo: work the estimators share (the second pose's FPFH
    matches and the seconds they took).
    """

    source: PointCloud
    target: PointCloud
    source_frame: PreparedFrame
    target_frame: PreparedFrame
    source_descriptors: object
    target_descriptors: object
    matched: tuple
    problems: list
    timings: Timings
    matching_s: float
    arbiter: bool
    refined: bool
    seed: int
    memo: dict = field(default_factory=dict)


class _Matched(NamedTuple):
    """RIGA's correspondences of one node-pair set: (C,) rows of the two prepared clouds, their
    confidence, and the node pair (0 … P − 1, in the set's order) each came from."""

    src_rows: torch.Tensor
    tgt_rows: torch.Tensor
    confidence: torch.Tensor
    pair: torch.Tensor

    @classmethod
    def empty(cls, device) -> "_Matched":
        """No correspondences (``matching.coarse_to_fine: false``)."""
        z = torch.zeros(0, dtype=torch.long, device=device)
        return cls(z, z, torch.zeros(0, dtype=torch.float64, device=device), z)

    @classmethod
    def of(cls, out, pairs: torch.Tensor | None = None) -> "_Matched":
        """From a :class:`~riga.model.riga.RigaOutput`; with ``pairs`` (P,), the matches of
        those of its node pairs only, numbered and ordered as in ``pairs``."""
        fields = (out.src_rows, out.tgt_rows, out.confidence, out.matches.pair)
        if pairs is None:
            return cls(*fields)
        renumber = torch.full((len(out.node_pairs.src),), -1, dtype=torch.long, device=pairs.device)
        renumber[pairs] = torch.arange(len(pairs), device=pairs.device)
        new = renumber[out.matches.pair]
        keep = torch.nonzero(new >= 0).squeeze(1)
        keep = keep[torch.argsort(new[keep], stable=True)]  # by pair, each pair's matches in order
        return cls(*(f[keep] for f in fields[:3]), new[keep])


def _summed_stages(poses) -> dict:
    """Seconds per stage over several :class:`PoseEstimate`."""
    out: dict = {}
    for p in poses:
        for k, v in (p.stages or {}).items():
            out[k] = out.get(k, 0.0) + v
    return out


def _pose_problem(sp: PreparedFrame, tp: PreparedFrame, out: _Matched, fpfh=None) -> tuple[PoseProblem, np.ndarray]:
    """The :class:`PoseProblem` of one set of correspondences (:class:`_Matched`): RIGA's
    correspondences, grouped by node pair, then the ``fpfh`` matches ((src rows, tgt rows,
    Lowe ratios) of :func:`~riga.geometry.fpfh.fpfh_correspondences`, or None), each in a group
    of its own after RIGA's node pairs, with its ratio as confidence; and the (C, 2) rows of the
    input clouds that the correspondences join."""
    src_rows = out.src_rows.cpu().numpy()
    tgt_rows = out.tgt_rows.cpu().numpy()
    confidence = out.confidence.double().cpu().numpy()
    groups = out.pair.cpu().numpy()
    if fpfh is not None:
        fs, ft, ratio = fpfh
        first = int(groups.max()) + 1 if len(groups) else 0
        src_rows, tgt_rows = np.concatenate([src_rows, fs]), np.concatenate([tgt_rows, ft])
        confidence = np.concatenate([confidence, ratio])
        groups = np.concatenate([groups, first + np.arange(len(fs))])
    problem = PoseProblem(sp.points[src_rows], tp.points[tgt_rows], confidence, groups, sp.points, tp.points,
                          tp.normals)
    return problem, np.stack([sp.rows[src_rows], tp.rows[tgt_rows]], 1).astype(np.int64)


def _descriptors(prep: PreparedFrame, d) -> Descriptors:
    f = lambda x: None if x is None else x.detach().double().cpu().numpy()  # noqa: E731
    return Descriptors(
        node_rows=prep.rows[prep.frame.node_index.cpu().numpy()],
        node_local=f(d.local),
        node_structural=f(d.structural),
        node_final=f(d.node),
        point_rows=prep.rows,
        point_desc=f(d.point),
        point_desc_proj=f(d.point_proj),
    )


def register(source, target, *, preset: str = "indoor", weights: str | Path | None = "default",
             estimator: str | None = None, icp: bool | None = None, voxel_size: float | None = None,
             seed: int = 0, source_sensor=None, target_sensor=None, use_file_normals: bool = False,
             keep_descriptors: bool = False, device: str = "cpu", progress=None,
             restarts: int | None = None) -> RegistrationResult:
    """Register two point clouds with RIGA (one call; a :class:`Registrator` keeps the model
    loaded for many pairs).

    Args:
        source, target: paths (.ply .pcd .xyz .xyzn .pts .npy .pth .bin .obj .off .stl),
            (N, 3) arrays, Open3D point clouds or :class:`~riga.geometry.cloud.PointCloud`.
        preset: ``indoor`` (metres, 2.5 cm voxels), ``object`` (unit sphere), ``outdoor``,
            ``paper-3dmatch``, ``paper-modelnet``, or a YAML path.
        voxel_size: override the preset's voxel size (0 disables downsampling).
        restarts: override ``estimator.restarts`` (:class:`Registrator`).
    Returns:
        RegistrationResult; ``result.transformation`` maps source into target.
    """
    if not isinstance(preset, (str, Path)):
        raise InputError(f"preset must be a preset name or a YAML path, got {preset!r}")
    reg = Registrator(preset, weights=weights, device=device, seed=seed, voxel_size=voxel_size, restarts=restarts)
    return reg.register(source, target, source_sensor=source_sensor, target_sensor=target_sensor,
                        estimator=estimator, icp=icp, use_file_normals=use_file_normals,
                        keep_descriptors=keep_descriptors, progress=progress)
