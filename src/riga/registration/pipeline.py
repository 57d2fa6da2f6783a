"""Registrator: preprocessing -> RIGA -> correspondences -> pose -> result.

Read top to bottom, this is the whole path of one pair of clouds.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from riga import validate
from riga.errors import InputError
from riga.geometry.cloud import PointCloud
from riga.model.config import RigaConfig
from riga.model.frame import Frame, prepare_frame
from riga.model.riga import RIGA, RigaOutput
from riga.model.weights import file_sha256, load_weights, shipped_weights, weights_config
from riga.registration.estimators import (
    PoseEstimate,
    estimate_local_to_global,
    estimate_ransac,
    estimate_svd,
    inliers_under,
    local_hypotheses,
    refine_icp,
    select_refined,
)
from riga.registration.preprocess import PreparedCloud, preprocess
from riga.registration.sc2 import estimate_sc2


@dataclass
class Timings:
    """Seconds. description: loading checks, downsampling, normals, grouping and the
    network up to the dense descriptors; registration: matching and pose estimation."""

    description_s: float = 0.0
    registration_s: float = 0.0
    stages: dict[str, float] = field(default_factory=dict)

    @property
    def total_s(self) -> float:
        return self.description_s + self.registration_s

    def to_dict(self) -> dict:
        return {"description_s": self.description_s, "registration_s": self.registration_s,
                "total_s": self.total_s, "stages": dict(self.stages)}


@dataclass
class Descriptors:
    """Descriptors of one cloud, for saving or plotting. Rows index the input cloud.

    node_rows: (N',); node_local g, node_structural s (or None), node_final d~: (N', c);
    point_rows: (N,); point_desc d~: (N, c); point_desc_proj d̂: (N, 32).
    """

    node_rows: np.ndarray
    node_local: np.ndarray
    node_structural: np.ndarray | None
    node_final: np.ndarray
    point_rows: np.ndarray
    point_desc: np.ndarray
    point_desc_proj: np.ndarray


@dataclass
class RegistrationResult:
    """What ``register`` returns.

    transformation: (4, 4) maps the source into the target (x_t = R x_s + t).
    correspondences: (C, 2) rows of the input source and target clouds.
    confidence: (C,) Sinkhorn confidences; inliers: (C,) bool under the estimate.
    num_inliers / inlier_ratio: support of the estimate among the correspondences.
    fitness: fraction of (downsampled) source points with a target point within the
        inlier threshold after alignment (Open3D's definition), i.e. the apparent overlap.
    success: ``num_inliers >= estimator.min_inliers`` — act on it: a False result should
        not be trusted (too little overlap, wrong preset or units, or untrained weights).
    """

    transformation: np.ndarray
    correspondences: np.ndarray
    confidence: np.ndarray
    inliers: np.ndarray
    num_inliers: int
    inlier_ratio: float
    fitness: float
    success: bool
    timings: Timings
    estimator: str
    source: PointCloud
    target: PointCloud
    source_descriptors: Descriptors | None = None
    target_descriptors: Descriptors | None = None
    info: dict = field(default_factory=dict)
    node_pair: np.ndarray | None = None  # (C,) index of the node pair each correspondence came from
    # the downsampled clouds the estimate was made on (for re-estimation with ICP)
    prepared: tuple | None = field(default=None, repr=False, compare=False)

    @property
    def num_correspondences(self) -> int:
        return int(len(self.correspondences))

    @property
    def source_points(self) -> np.ndarray:
        """(C, 3) source points of the correspondences."""
        return self.source.points[self.correspondences[:, 0]]

    @property
    def target_points(self) -> np.ndarray:
        return self.target.points[self.correspondences[:, 1]]

    def to_json(self) -> dict:
        return {
            "transformation": self.transformation.tolist(),
            "num_correspondences": self.num_correspondences,
            "num_inliers": self.num_inliers,
            "inlier_ratio": self.inlier_ratio,
            "fitness": self.fitness,
            "success": self.success,
            "estimator": self.estimator,
            "timings": self.timings.to_dict(),
            **self.info,
        }


def _as_cloud(x, name: str) -> PointCloud:
    if isinstance(x, PointCloud):
        return x
    from riga.geometry.io import load_cloud

    return load_cloud(x, name=name)


class Registrator:
    """Holds a loaded model and registers many pairs with it.

    Args:
        config: a preset name (``indoor``, ``object``, ``outdoor``, ``paper-3dmatch``,
            ``paper-modelnet``), a YAML path, or a :class:`RigaConfig`.
        weights: ``"default"`` (the weights shipped for the preset, else untrained with a
            warning), a ``.safetensors`` path, or None (untrained, seeded).
        device: torch device; the model and all tensors live there.
        dtype: torch.float32 (default) or torch.float64.
        seed: seeds FPS, support subsets, RANSAC and (untrained) weights.
    """

    def __init__(self, config: str | Path | RigaConfig = "indoor", weights: str | Path | None = "default",
                 device: str | torch.device = "cpu", dtype: torch.dtype = torch.float32, seed: int = 0):
        self.seed = validate.seed(seed)
        weights = _weights_value(weights)
        if not isinstance(config, (RigaConfig, str, Path)):
            raise InputError(f"config must be a preset name, a YAML path or a RigaConfig, got {config!r}")
        if dtype not in (torch.float32, torch.float64):
            raise InputError(f"dtype must be torch.float32 or torch.float64, got {dtype!r}")
        device = validate.torch_device(device)
        self.preset = None
        if isinstance(config, RigaConfig):
            cfg = config
        elif isinstance(config, Path) or str(config).endswith((".yaml", ".yml")):
            cfg = RigaConfig.from_yaml(config)
        else:
            self.preset = str(config)
            cfg = RigaConfig.preset(self.preset)
        self.config = cfg.validate()
        self.device = torch.device(device)
        self.dtype = dtype
        torch.manual_seed(self.seed)
        self.model = RIGA.from_config(self.config)
        self.weights_path: Path | None = None
        if weights == "default":
            weights = shipped_weights(self.preset) if self.preset else None
            if weights is None:
                warnings.warn(f"no trained weights are shipped for {self.config.name!r}: using untrained "
                              f"(seeded random) weights; descriptors are rotation invariant but not learned")
        if weights is not None:
            load_weights(self.model, weights, self.config)
            self.weights_path = Path(weights)
        self.model.to(device=self.device, dtype=self.dtype).eval()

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
    def prepare(self, cloud: PointCloud, name: str, use_file_normals: bool = False) -> tuple[PreparedCloud, Frame]:
        prep = preprocess(cloud, self.config.sampling, name, use_file_normals, self.seed)
        frame = prepare_frame(prep.points, prep.normals, self.config.sampling, self.config.matching,
                              self.seed, torch.float64, name)
        return prep, frame.to(self.device, self.dtype)

    @torch.no_grad()
    def match(self, src: Frame, tgt: Frame) -> RigaOutput:
        return self.model(src, tgt)

    def estimate(self, src_pts: np.ndarray, tgt_pts: np.ndarray, confidence: np.ndarray, groups: np.ndarray,
                 method: str) -> PoseEstimate:
        e = self.config.estimator
        if len(src_pts) < 3:
            warnings.warn(f"only {len(src_pts)} correspondences: returning the identity")
            return PoseEstimate(np.eye(4), np.zeros(len(src_pts), dtype=bool))
        if method == "ransac":
            return estimate_ransac(src_pts, tgt_pts, e.inlier_threshold, e.ransac_iterations, e.ransac_confidence,
                                   e.ransac_n, e.ransac_edge_length, self.seed)
        if method == "lgr":
            return estimate_local_to_global(src_pts, tgt_pts, groups, confidence, e.lgr_inlier_threshold,
                                            e.lgr_min_correspondences, e.lgr_refine_iterations)
        if method == "svd":
            return estimate_svd(src_pts, tgt_pts, confidence, e.inlier_threshold)
        if method == "sc2":
            return estimate_sc2(src_pts, tgt_pts, confidence, e.sc2_threshold or e.inlier_threshold, e.sc2_seeds,
                                e.sc2_k1, e.sc2_k2, e.sc2_max_correspondences, e.lgr_refine_iterations, self.seed)
        raise InputError(f"unknown estimator {method!r}; choose ransac, lgr, svd or sc2")

    # ---- the whole path ---------------------------------------------------------------
    def register(self, source, target, *, source_sensor=None, target_sensor=None, estimator: str | None = None,
                 icp: bool | None = None, use_file_normals: bool = False,
                 keep_descriptors: bool = False, progress=None) -> RegistrationResult:
        """Register ``source`` into ``target``.

        Args:
            source, target: paths, (N, 3) arrays, Open3D clouds or PointClouds.
            source_sensor, target_sensor: (3,) sensor positions in each cloud's own frame,
                for orienting normals (default: the cloud's own, else its origin).
            estimator: ``ransac`` | ``lgr`` | ``svd`` | ``sc2`` (default from the config).
            icp: refine with point-to-plane ICP (default from the config).
            keep_descriptors: attach :class:`Descriptors` of both clouds to the result.
            progress: optional callable receiving a short message as each stage starts.
        """
        source_sensor = validate.vector3(source_sensor, "source_sensor")
        target_sensor = validate.vector3(target_sensor, "target_sensor")
        estimator = _estimator_value(estimator)
        icp = validate.flag(icp, "icp")
        use_file_normals = validate.flag(use_file_normals, "use_file_normals", allow_none=False)
        keep_descriptors = validate.flag(keep_descriptors, "keep_descriptors", allow_none=False)
        if progress is not None and not callable(progress):
            raise InputError(f"progress must be a callable or None, got {progress!r}")
        say = progress or (lambda msg: None)
        timings = Timings()
        t0 = time.perf_counter()
        src_cloud = _as_cloud(source, "source")
        tgt_cloud = _as_cloud(target, "target")
        validate.coordinates(src_cloud.points, "source")
        validate.coordinates(tgt_cloud.points, "target")
        if source_sensor is not None:
            src_cloud = src_cloud.with_sensor(source_sensor)
        if target_sensor is not None:
            tgt_cloud = tgt_cloud.with_sensor(target_sensor)
        timings.stages["load_s"] = time.perf_counter() - t0

        t = time.perf_counter()
        say(f"preprocessing source ({len(src_cloud)} points): downsampling, normals, nodes")
        sp, sf = self.prepare(src_cloud, "source", use_file_normals)
        say(f"preprocessing target ({len(tgt_cloud)} points)")
        tp, tf = self.prepare(tgt_cloud, "target", use_file_normals)
        timings.stages["preprocess_s"] = time.perf_counter() - t

        t = time.perf_counter()
        say(f"describing {len(sp.points)} + {len(tp.points)} points")
        with torch.no_grad():
            ds, dt = self.model.describe(sf, tf)
        timings.stages["network_s"] = time.perf_counter() - t
        timings.description_s = time.perf_counter() - t0

        t1 = time.perf_counter()
        say("matching coarse to fine")
        with torch.no_grad():
            out = self._match_described(sf, tf, ds, dt)
        timings.stages["matching_s"] = time.perf_counter() - t1
        src_rows_local = out.src_rows.cpu().numpy()
        tgt_rows_local = out.tgt_rows.cpu().numpy()
        conf = out.confidence.double().cpu().numpy()
        groups = out.matches.pair.cpu().numpy()
        src_pts, tgt_pts = sp.points[src_rows_local], tp.points[tgt_rows_local]

        method = estimator or self.config.estimator.method
        say(f"estimating the pose ({method}, {len(src_pts)} correspondences)")
        T, stages, use_icp = self._pose(src_pts, tgt_pts, conf, groups, method, icp, (sp, tp))
        timings.stages.update(stages)
        timings.registration_s = time.perf_counter() - t1

        thr = self.config.estimator.inlier_threshold
        inl = inliers_under(T, src_pts, tgt_pts, thr)
        result = RegistrationResult(
            transformation=T,
            correspondences=np.stack([sp.rows[src_rows_local], tp.rows[tgt_rows_local]], 1).astype(np.int64),
            confidence=conf,
            inliers=inl,
            num_inliers=int(inl.sum()),
            inlier_ratio=float(inl.mean()) if len(inl) else 0.0,
            fitness=_fitness(sp.points, tp.points, T, thr),
            success=bool(inl.sum() >= self.config.estimator.min_inliers),
            timings=timings,
            estimator=method + ("+icp" if use_icp else ""),
            source=src_cloud,
            target=tgt_cloud,
            info={"config": self.config.name, "num_source_points": len(sp.points),
                  "num_target_points": len(tp.points), "seed": self.seed},
            node_pair=groups,
            prepared=(sp, tp),
        )
        if keep_descriptors:
            result.source_descriptors = _descriptors(sp, sf, ds)
            result.target_descriptors = _descriptors(tp, tf, dt)
        return result

    def reestimate(self, result: RegistrationResult, estimator: str, icp: bool | None = None) -> RegistrationResult:
        """The same correspondences, another pose estimator (no new description/matching).

        ``icp``: refine with ICP as :meth:`register` does (default from the config; needs a
        result of :meth:`register`, which keeps its downsampled clouds). Timings keep the
        description and matching of ``result`` and replace the estimation.
        """
        src_pts, tgt_pts = result.source_points, result.target_points
        groups = result.node_pair if result.node_pair is not None else np.zeros(len(src_pts), dtype=np.int64)
        T, new, use_icp = self._pose(src_pts, tgt_pts, result.confidence, groups, estimator, icp, result.prepared)
        thr = self.config.estimator.inlier_threshold
        inl = inliers_under(T, src_pts, tgt_pts, thr)
        stages = {k: v for k, v in result.timings.stages.items() if k not in ("estimation_s", "icp_s")}
        stages.update(new)
        timings = Timings(result.timings.description_s, stages.get("matching_s", 0.0) + sum(new.values()), stages)
        from dataclasses import replace

        return replace(result, transformation=T, inliers=inl, num_inliers=int(inl.sum()),
                       inlier_ratio=float(inl.mean()) if len(inl) else 0.0, timings=timings,
                       estimator=estimator + ("+icp" if use_icp else ""),
                       success=bool(inl.sum() >= self.config.estimator.min_inliers),
                       fitness=(_fitness(result.prepared[0].points, result.prepared[1].points, T, thr)
                                if result.prepared is not None else float("nan")))

    def _pose(self, src_pts: np.ndarray, tgt_pts: np.ndarray, confidence: np.ndarray, groups: np.ndarray,
              method: str, icp: bool | None, prepared: tuple | None) -> tuple[np.ndarray, dict, bool]:
        """Estimate, then ICP if asked (``icp`` None: the config's) -> (T, stage seconds, ICP used)."""
        t = time.perf_counter()
        T = self.estimate(src_pts, tgt_pts, confidence, groups, method).transformation
        stages = {"estimation_s": time.perf_counter() - t}
        use_icp = self.config.estimator.icp if icp is None else icp
        if use_icp:
            if prepared is None:
                raise InputError("re-estimation with ICP needs a result of Registrator.register")
            t = time.perf_counter()
            e = self.config.estimator
            cands = [T]
            if e.icp_hypotheses > 0 and len(src_pts) >= 3:
                cands += local_hypotheses(src_pts, tgt_pts, groups, confidence, e.inlier_threshold,
                                          e.icp_hypotheses, e.lgr_min_correspondences)
            if len(cands) > 1:
                # choose on a random subset of the source (ICP's cost is per source point),
                # then refine the winner on the whole cloud
                n = len(prepared[0].points)
                sub = np.random.default_rng(self.seed).choice(n, min(n, e.icp_hypothesis_points), replace=False)
                T, _ = select_refined(cands, lambda P: self._icp(*prepared, P, sub), src_pts, tgt_pts,
                                      e.inlier_threshold)
            T = self._icp(*prepared, T)
            stages["icp_s"] = time.perf_counter() - t
        return T, stages, use_icp

    def _match_described(self, sf, tf, ds, dt) -> RigaOutput:
        """Matching half of ``RIGA.forward`` on already computed descriptors."""
        from riga.model.matching import fine_matches, top_node_pairs

        m = self.model
        pairs = top_node_pairs(ds.node_proj, dt.node_proj, m.matching_cfg.num_node_pairs)
        vx, mx = sf.vicinity_index[pairs.src], sf.vicinity_mask[pairs.src]
        vy, my = tf.vicinity_index[pairs.tgt], tf.vicinity_mask[pairs.tgt]
        log_z = m.matcher(ds.point_proj[vx], dt.point_proj[vy], mx, my)
        mm = fine_matches(log_z, mx, my, m.matching_cfg)
        return RigaOutput(ds, dt, pairs, log_z, mm, vx[mm.pair, mm.row], vy[mm.pair, mm.col], mm.confidence)

    def _icp(self, sp: PreparedCloud, tp: PreparedCloud, T: np.ndarray, source_rows=None) -> np.ndarray:
        """The config's ICP schedule from ``T``; ``source_rows``: only these source points."""
        src = sp.points if source_rows is None else sp.points[source_rows]
        return refine_icp(src, tp.points, tp.normals, T, self.icp_thresholds, self.config.estimator.icp_iterations)

    @property
    def icp_thresholds(self) -> list[float]:
        """ICP distance thresholds in metres, coarse to fine (``icp_threshold`` × ``icp_scales``)."""
        return self.config.estimator.icp_thresholds(self.config.sampling.voxel_size)


def _weights_value(weights):
    """'default', None or a path; anything else is refused at the door."""
    if weights is None or weights == "default":
        return weights
    if isinstance(weights, (str, Path)):
        return weights
    raise InputError(f"weights must be 'default', None or a .safetensors path, got {weights!r}")


def _estimator_value(estimator):
    if estimator is None or estimator in ("ransac", "lgr", "svd", "sc2"):
        return estimator
    raise InputError(f"unknown estimator {estimator!r}; choose ransac, lgr, svd or sc2")


def _fitness(src: np.ndarray, tgt: np.ndarray, T: np.ndarray, thr: float) -> float:
    from scipy.spatial import cKDTree

    d, _ = cKDTree(tgt).query(src @ T[:3, :3].T + T[:3, 3], k=1, distance_upper_bound=thr, workers=-1)
    return float(np.isfinite(d).mean())


def _descriptors(prep: PreparedCloud, frame: Frame, d) -> Descriptors:
    f = lambda x: None if x is None else x.detach().double().cpu().numpy()  # noqa: E731
    return Descriptors(
        node_rows=prep.rows[frame.node_index.cpu().numpy()],
        node_local=f(d.local),
        node_structural=f(d.structural),
        node_final=f(d.node),
        point_rows=prep.rows,
        point_desc=f(d.point),
        point_desc_proj=f(d.point_proj),
    )


_DEFAULT: dict = {}


def register(source, target, *, preset: str = "indoor", weights: str | Path | None = "default",
             estimator: str | None = None, icp: bool | None = None, voxel_size: float | None = None,
             seed: int = 0, source_sensor=None, target_sensor=None, use_file_normals: bool = False,
             keep_descriptors: bool = False, device: str = "cpu", progress=None) -> RegistrationResult:
    """Register two point clouds with RIGA (one call; see :class:`Registrator` for many pairs).

    Args:
        source, target: paths (.ply .pcd .xyz .xyzn .pts .npy .pth .bin .obj .off .stl),
            (N, 3) arrays, Open3D point clouds or :class:`~riga.geometry.cloud.PointCloud`.
        preset: ``indoor`` (metres, 2.5 cm voxels), ``object`` (unit sphere), ``outdoor``,
            ``paper-3dmatch``, ``paper-modelnet``, or a YAML path.
        voxel_size: override the preset's voxel size (0 disables downsampling).
    Returns:
        RegistrationResult; ``result.transformation`` maps source into target.
    """
    seed = validate.seed(seed)
    weights = _weights_value(weights)
    voxel_size = validate.real(voxel_size, "voxel_size", minimum=0.0, allow_none=True)
    validate.torch_device(device)
    if not isinstance(preset, (str, Path)):
        raise InputError(f"preset must be a preset name or a YAML path, got {preset!r}")
    cfg = RigaConfig.from_yaml(preset) if str(preset).endswith((".yaml", ".yml")) else RigaConfig.preset(preset)
    if voxel_size is not None:
        cfg = cfg.replace(sampling={"voxel_size": float(voxel_size)})
    if weights == "default":
        weights = shipped_weights(preset)
        if weights is None:
            warnings.warn(f"no trained weights are shipped for {preset!r}: using untrained weights")
    key = (str(cfg.to_dict()), str(weights), seed, device)
    reg = _DEFAULT.get(key)
    if reg is None:
        _DEFAULT.clear()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            reg = Registrator(cfg, weights=weights, device=device, seed=seed)
        _DEFAULT[key] = reg
    return reg.register(source, target, source_sensor=source_sensor, target_sensor=target_sensor,
                        estimator=estimator, icp=icp, use_file_normals=use_file_normals,
                        keep_descriptors=keep_descriptors, progress=progress)
