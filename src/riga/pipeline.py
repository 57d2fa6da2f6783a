"""Registrator: the whole path of one pair of clouds, top to bottom.

    load -> prepare_frame (preprocessing + grouping) -> RIGA.describe -> RIGA.match
         -> pose stage (estimator + policies, riga.registration.policies) -> RegistrationResult

Each step is one call into the module that owns it; nothing here re-implements them.
"""

from __future__ import annotations

import time
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import torch

from riga import validate
from riga.config import MAX_RESTARTS, RigaConfig, is_yaml_path, yaml_base_presets
from riga.errors import InputError, WeightsError
from riga.geometry.cloud import PointCloud
from riga.geometry.neighbors import single_threaded_queries
from riga.model.frame import PreparedCloud, PreparedFrame, prepare_frame, preprocess_seeded
from riga.model.matching import Correspondences, ranked_node_pairs, select_node_pairs
from riga.model.riga import RIGA
from riga.model.weights import file_sha256, load_weights, shipped_weights, weights_config, yaml_weights
from riga.registration.estimators import Estimator, PoseEstimate, PoseProblem, Refined, build_estimator
from riga.registration.policies import (
    PosePair,
    PoseStage,
    Restarts,
    build_pose_stage,
    matches_both_sets,
    reestimate,
    restart_seed,  # noqa: F401 (public here: riga.pipeline.restart_seed)
)
from riga.registration.result import RegistrationResult, Timings


SURVEY_SUFFIXES = (".las", ".laz", ".e57")  # read voxelised chunk by chunk: never whole in memory


def _as_cloud(x, name: str, voxel: float = 0.0) -> PointCloud:
    """A PointCloud of ``x``; a survey file (LAS/LAZ/E57) is voxelised at ``voxel`` while it is read
    (the preset's own rule, so the points the network sees are the same; its rows index the
    voxelised cloud)."""
    if isinstance(x, PointCloud):
        return x
    from riga.geometry.io import load_cloud

    return load_cloud(x, name=name, voxel_size=survey_voxel(x, voxel))


def survey_voxel(path, voxel: float) -> float | None:
    """The voxel a file is read at: ``voxel`` for a survey file (LAS/LAZ/E57) when ``voxel > 0``,
    else None (read whole)."""
    survey = isinstance(path, (str, Path)) and str(path).lower().endswith(SURVEY_SUFFIXES)
    return float(voxel) if survey and voxel > 0 else None


def _load_pair(source, target, source_sensor=None, target_sensor=None,
               voxel: float = 0.0) -> tuple[PointCloud, PointCloud, Timings]:
    """Both clouds read and checked (finite coordinates), with the given (validated) sensors,
    and Timings holding the seconds this took as ``load_s``."""
    t0 = time.perf_counter()
    src_cloud, tgt_cloud = _as_cloud(source, "source", voxel), _as_cloud(target, "target", voxel)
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
    elif is_yaml_path(config):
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
        restarts: overrides ``policies.restarts`` (register R times, 1 <= R <= 64, each with its
            own node sampling, and keep the result with most inlier correspondences).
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
            restarts = validate.integer(restarts, "restarts", minimum=1, maximum=MAX_RESTARTS)
            self.config = self.config.replace(policies={"restarts": restarts}).validate()
        self.device = torch.device(validate.torch_device(device))
        self.dtype = dtype
        self.estimator: Estimator = build_estimator(self.config, seed=self.seed)
        self._stages: dict[str, PoseStage] = {}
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
        """For a YAML config: load the shipped weights of the nearest preset it builds on that
        ships weights, if they fit its network and inputs. Returns (their path, False); (None,
        True) with a warning that names what does not fit when they do not (``load_weights``
        refuses before it changes the model); (None, False) when no base ships any."""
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

    @property
    def icp_thresholds(self) -> list[float]:
        """ICP distance thresholds in the clouds' units, coarse to fine."""
        return self.config.estimator.icp_thresholds(self.config.sampling.voxel_size)

    # ---- stages -----------------------------------------------------------------------
    def prepare(self, cloud: PointCloud, name: str, use_file_normals: bool = False,
                seed: int | None = None, prep: PreparedCloud | None = None) -> PreparedFrame:
        """:func:`~riga.model.frame.prepare_frame` under this config and seed (or ``seed``;
        frame on the CPU, float64); ``prep``: the cloud's preprocessing, done before."""
        return prepare_frame(cloud, self.config, name, use_file_normals, self.seed if seed is None else seed, prep)

    def _prepare_both(self, source: PointCloud, target: PointCloud, use_file_normals: bool, seed: int | None = None,
                      before: tuple[PreparedFrame, PreparedFrame] | None = None) -> tuple[PreparedFrame, PreparedFrame]:
        """:meth:`prepare` of both clouds; in two threads when torch may use more than one.
        ``before``: the frames of another node sampling of the same clouds (a restart): their
        downsampling and normals are reused where the preprocessing does not depend on the seed.

        The two preparations share nothing and are deterministic, so the frames are the same
        either way; NumPy's and SciPy's kernels release the GIL, so the second cloud's normals
        run on the core the first leaves idle. In the threads each KD-tree query runs on one core
        (:func:`~riga.geometry.neighbors.single_threaded_queries`): both threads' all-core queries
        fought over the cores (0.63-0.68 s against 0.47-0.54 s for a 3DMatch pair, same frames).
        An error is the source's first, as in sequence.
        """
        ps, pt = (None, None) if before is None or preprocess_seeded(self.config.sampling) else before
        if torch.get_num_threads() < 2:
            return (self.prepare(source, "source", use_file_normals, seed, ps),
                    self.prepare(target, "target", use_file_normals, seed, pt))

        def one_core(cloud: PointCloud, name: str, prep) -> PreparedFrame:
            with single_threaded_queries():
                return self.prepare(cloud, name, use_file_normals, seed, prep)

        with ThreadPoolExecutor(2) as pool:
            fs = pool.submit(one_core, source, "source", ps)
            ft = pool.submit(one_core, target, "target", pt)
            return fs.result(), ft.result()  # the pool waits for both before an error leaves

    def estimator_for(self, method: str | None = None, icp: bool | None = None) -> Estimator:
        """This Registrator's estimator, or the one ``method`` / ``icp`` ask for instead."""
        if method is None and icp is None:
            return self.estimator
        return build_estimator(self.config, method, icp, self.seed)

    def pose_stage(self, method: str | None = None, icp: bool | None = None) -> tuple[PoseStage, bool]:
        """(the pose stage of ``method`` / ``icp``: the estimator with the config's policies, built
        once; whether the estimator refines with ICP)."""
        est = self.estimator_for(method, icp)
        if est.name not in self._stages:
            self._stages[est.name] = build_pose_stage(self.config, est, self.seed)
        return self._stages[est.name], isinstance(est, Refined)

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
        stage, refined = self.pose_stage(estimator, validate.flag(icp, "icp"))  # unknown estimator: refused first
        use_file_normals = validate.flag(use_file_normals, "use_file_normals", allow_none=False)
        keep_descriptors = validate.flag(keep_descriptors, "keep_descriptors", allow_none=False)
        if progress is not None and not callable(progress):
            raise InputError(f"progress must be a callable or None, got {progress!r}")
        say = progress or (lambda msg: None)
        t0 = time.perf_counter()
        src_cloud, tgt_cloud, timings = _load_pair(source, target, source_sensor, target_sensor,
                                                   self.config.sampling.voxel_size)
        restarts = Restarts.of(self.config, self.seed)
        runs = []
        for k, seed in enumerate(restarts.seeds()):  # policies.restarts: each with its own node sampling
            if k and restarts.settled(runs, pair.source_frame.points):
                break  # policies.restart_below: a run is verified well enough, or two runs agree
            if k:
                say(f"restart {k + 1} of {restarts.runs}")
            pair = self._describe_and_match(src_cloud, tgt_cloud, refined, use_file_normals, say,
                                            Timings(stages=dict(timings.stages)) if k == 0 else Timings(),
                                            t0 if k == 0 else time.perf_counter(), seed,
                                            before=(pair.source_frame, pair.target_frame) if k else None)
            runs.append(stage(pair, keep_descriptors, say))
        return restarts.best(runs)

    def match_pair(self, source, target, *, estimator: str | None = None, icp: bool | None = None,
                   use_file_normals: bool = False) -> PosePair:
        """:meth:`register` up to the pose: the clouds prepared, described and matched, as a
        :class:`~riga.registration.policies.PosePair` that :meth:`estimate_matched` turns into the
        result of each estimator.

        ``estimate_matched(match_pair(s, t, estimator=e), e)`` is ``register(s, t, estimator=e)``
        (the same pose, correspondences and support; the timings of its own run). Several
        estimators share one description this way (the benchmark's RIGA rows); each still runs
        its own policies. ``estimator`` / ``icp`` decide only whether both node-pair sets are
        matched (the arbiter needs ICP), so an estimator needs a pair matched for one with ICP if
        it has ICP, and without if not. Refused under ``policies.restarts`` > 1, where every restart
        samples anew: register each estimator instead.
        """
        if self.config.policies.restarts != 1:
            raise InputError("match_pair needs policies.restarts = 1 (every restart samples and describes anew); "
                             "call register for each estimator")
        _, refined = self.pose_stage(estimator, validate.flag(icp, "icp"))
        use_file_normals = validate.flag(use_file_normals, "use_file_normals", allow_none=False)
        t0 = time.perf_counter()
        src_cloud, tgt_cloud, timings = _load_pair(source, target, voxel=self.config.sampling.voxel_size)
        return self._describe_and_match(src_cloud, tgt_cloud, refined, use_file_normals, lambda msg: None, timings,
                                        t0, self.seed)

    def estimate_matched(self, matched: PosePair, estimator: str | None = None,
                         icp: bool | None = None) -> RegistrationResult:
        """The result of ``estimator`` (default from the config) on a :meth:`match_pair`, with its
        policies as :meth:`register` runs them. The timings are the shared description's and
        matching's plus this estimation's; work the policies share on the pair (the second pose's
        FPFH matches) is done once and its seconds charged to every estimator that uses it."""
        if not isinstance(matched, PosePair):
            raise InputError(f"estimate_matched needs the PosePair of match_pair, got {type(matched).__name__}")
        stage, refined = self.pose_stage(estimator, validate.flag(icp, "icp"))
        if refined != matched.refined:
            with_icp = "with" if matched.refined else "without"
            raise InputError(f"estimator {stage.name!r} and the pair's matching differ in ICP (the pair was "
                             f"matched for an estimator {with_icp} it); call match_pair with the same estimator and icp")
        return stage(matched)

    def _describe_and_match(self, src_cloud: PointCloud, tgt_cloud: PointCloud, refined: bool,
                            use_file_normals: bool, say, timings: Timings, t0: float, seed: int,
                            before: tuple[PreparedFrame, PreparedFrame] | None = None) -> PosePair:
        """Preparation, description and matching of one sampling (``seed``) of the pair, for an
        estimator that refines with ICP (``refined``) or not; ``before``: as :meth:`_prepare_both`."""
        t = time.perf_counter()
        say(f"preprocessing source and target ({len(src_cloud)} + {len(tgt_cloud)} points): downsampling, normals, nodes")
        sp, tp = self._prepare_both(src_cloud, tgt_cloud, use_file_normals, seed, before)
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
        m, p = self.config.matching, self.config.policies
        both = matches_both_sets(self.config, refined)
        with torch.no_grad():
            if p.fpfh_matches.only:  # the FPFH matches alone (the pose stage adds them)
                sets = (Correspondences.empty(sf.node_points.device),)
            elif p.arbiter and m.consensus_candidates > 0:
                prior = self.model.node_prior(ds, dt)
                ranked = ranked_node_pairs(ds.node_proj, dt.node_proj, m, prior=prior)
                if both:  # (consensus, ranking); the union is matched once, in the ranking's order first
                    cons = select_node_pairs(ds.node_proj, dt.node_proj, m, sf.node_points, tf.node_points, prior)
                    ranking, consensus = self.model.match_sets(sf, tf, ds, dt, [ranked, cons])
                    sets = (consensus, ranking)
                else:  # without ICP the arbiter keeps the ranking's pose: match its pairs alone
                    sets = (Correspondences.of(self.model.match(sf, tf, ds, dt, ranked)),)
            else:
                sets = (Correspondences.of(self.model.match(sf, tf, ds, dt)),)
        timings.stages["matching_s"] = time.perf_counter() - t1
        return PosePair(src_cloud, tgt_cloud, sp, tp, (sf, tf), ds, dt, sets, timings, time.perf_counter() - t1,
                        bool(p.arbiter and m.consensus_candidates > 0), refined, seed)

    def reestimate(self, result: RegistrationResult, estimator: str, icp: bool | None = None) -> RegistrationResult:
        """The same correspondences, another pose estimator (no new description, matching or
        policy). ``icp``: refine with ICP as :meth:`register` does (default from the config; needs
        a result of :meth:`register`, which keeps its prepared clouds)."""
        e = self.config.estimator
        return reestimate(result, self.estimator_for(estimator, icp), e.inlier_threshold, e.min_inliers)


def _weights_value(weights):
    """'default', None or a path; anything else is refused at the door."""
    if weights is None or weights == "default":
        return weights
    if isinstance(weights, (str, Path)):
        return weights
    raise InputError(f"weights must be 'default', None or a .safetensors path, got {weights!r}")


def register(source, target, *, preset: str = "indoor", weights: str | Path | None = "default",
             estimator: str | None = None, icp: bool | None = None, voxel_size: float | None = None,
             seed: int = 0, source_sensor=None, target_sensor=None, use_file_normals: bool = False,
             keep_descriptors: bool = False, device: str = "cpu", progress=None,
             restarts: int | None = None) -> RegistrationResult:
    """Register two point clouds with RIGA (one call; a :class:`Registrator` keeps the model
    loaded for many pairs).

    Args:
        source, target: paths (.ply .pcd .xyz .xyzn .pts .npy .pth .bin .obj .off .stl .las .laz
            .e57), (N, 3) arrays, Open3D point clouds or :class:`~riga.geometry.cloud.PointCloud`.
        preset: ``indoor`` (metres, 2.5 cm voxels), ``object`` (unit sphere), ``outdoor``,
            ``paper-3dmatch``, ``paper-modelnet``, or a YAML path.
        voxel_size: override the preset's voxel size (0 disables downsampling).
        restarts: override ``policies.restarts`` (:class:`Registrator`).
    Returns:
        RegistrationResult; ``result.transformation`` maps source into target.
    """
    if not isinstance(preset, (str, Path)):
        raise InputError(f"preset must be a preset name or a YAML path, got {preset!r}")
    reg = Registrator(preset, weights=weights, device=device, seed=seed, voxel_size=voxel_size, restarts=restarts)
    return reg.register(source, target, source_sensor=source_sensor, target_sensor=target_sensor,
                        estimator=estimator, icp=icp, use_file_normals=use_file_normals,
                        keep_descriptors=keep_descriptors, progress=progress)


MIN_EXTENT_RADII = 2.0  # a cloud narrower than this many support radii is in other units than the preset


def scale_fits_preset(clouds, config: RigaConfig, preset_name: str, quiet: bool = False) -> float:
    """Warn when the clouds are far smaller than the preset's scale: a cloud whose central 90 %
    spans fewer than ``MIN_EXTENT_RADII`` support radii (3DMatch rooms under ``outdoor``: 0.9-1.1;
    indoor data under ``indoor``: 5-13; KITTI under ``outdoor``: 15) is in other units than the
    preset, and its descriptors each see the whole cloud. ``config``: the resolved config of
    ``preset_name`` (the name the warning shows). Returns the smallest ratio."""
    import warnings

    radius = float(config.sampling.support_radius)
    ratios = []
    for pts in clouds:
        pts = np.asarray(pts, dtype=np.float64)
        pts = pts[np.isfinite(pts).all(axis=1)]
        if len(pts) < 2:
            continue
        lo, hi = np.percentile(pts[:: max(1, len(pts) // 20000)], [5, 95], axis=0)
        ratios.append(float(np.linalg.norm(hi - lo)) / radius)
    worst = min(ratios) if ratios else float("inf")
    if worst < MIN_EXTENT_RADII and not quiet:
        warnings.warn(f"the clouds span only {worst:.2g} support radii of preset {str(preset_name)!r} "
                      f"(support radius {radius:g}): they look smaller than this preset expects, and the "
                      "result is unlikely to be right; check the preset (indoor: rooms in metres, outdoor: "
                      "street-scale LiDAR in metres, object: shapes scaled to the unit sphere) and the units",
                      stacklevel=2)
    return worst


__all__ = ["Registrator", "register", "resolve_config", "scale_fits_preset", "survey_voxel"]
