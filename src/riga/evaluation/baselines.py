"""The methods a user would otherwise pick, run through the same code path and metrics:
Open3D FPFH + RANSAC (feature matching), FPFH + SC² and point-to-plane ICP from the identity.

All return the :class:`~riga.registration.result.RegistrationResult` RIGA returns: the
correspondences are rows of the input clouds, ``prepared`` holds the downsampled clouds the
method ran on, ``success`` is the presets' rule (at least ``min_inliers`` inliers).

Each baseline is run as a careful user runs it, so that a benchmark is measured against its
strongest form: a cloud already sampled at the voxel keeps every point (:func:`baseline_rows`),
and FPFH + SC² runs SC² on the most distinctive mutual matches (:func:`fpfh_sc2`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from riga.geometry.cloud import PointCloud
from riga.geometry.fpfh import fpfh_features, most_distinctive, mutual_matches
from riga.geometry.normals import estimate_normals, orient_normals
from riga.geometry.overlap import correspondence_inliers
from riga.geometry.sampling import grid_rows
from riga.model.frame import PreparedCloud
from riga.registration.result import RegistrationResult, Timings

MIN_INLIERS = 20  # the presets' success rule


def _o3d_cloud(points: np.ndarray, normals: np.ndarray | None = None):
    import open3d as o3d

    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    if normals is not None:
        pc.normals = o3d.utility.Vector3dVector(normals)
    return pc


def baseline_rows(points: np.ndarray, voxel: float, resample: str = "auto") -> np.ndarray:
    """(M,) sorted rows of (N, 3) ``points`` a baseline runs on: :func:`~riga.geometry.sampling.grid_rows`
    with the ``"auto"`` rule by default (an already sampled cloud keeps every point). Sampled again,
    the rotated 3DMatch fragments kept 63-67 % of their points, and FPFH + SC² registered 30 of the 45
    rotated 3DLoMatch pairs of motion seeds 0-2 against 35 with every point (experiments/judge-own-pose).
    """
    return grid_rows(points, voxel, resample)


def _prepare(cloud: PointCloud, voxel: float, normal_radius: float, resample: str = "auto") -> PreparedCloud:
    rows = baseline_rows(cloud.points, voxel, resample)
    pts = cloud.points[rows]
    nrm = orient_normals(pts, estimate_normals(pts, k=30, radius=normal_radius), "sensor", cloud.sensor)
    return PreparedCloud(rows, pts, nrm, cloud.sensor)


def _result(name: str, T: np.ndarray, source: PointCloud, target: PointCloud, sp: PreparedCloud,
            tp: PreparedCloud, si: np.ndarray, ti: np.ndarray, threshold: float, fitness: float,
            description_s: float, registration_s: float, info: dict) -> RegistrationResult:
    """The result of a baseline whose correspondences are rows ``si``, ``ti`` of ``sp``, ``tp``."""
    T = np.asarray(T, dtype=np.float64).copy()
    inl = correspondence_inliers(T, sp.points[si], tp.points[ti], threshold)
    return RegistrationResult(
        transformation=T, correspondences=np.stack([sp.rows[si], tp.rows[ti]], 1).astype(np.int64),
        confidence=np.ones(len(si)), inliers=inl, num_inliers=int(inl.sum()),
        inlier_ratio=float(inl.mean()) if len(inl) else 0.0, fitness=float(fitness),
        success=bool(inl.sum() >= MIN_INLIERS), timings=Timings(description_s, registration_s),
        estimator=name, source=source, target=target,
        info={"inlier_threshold": float(threshold), "fitness": float(fitness), **info}, prepared=(sp, tp))


def _fpfh(cloud: PointCloud, voxel_size: float, resample: str = "auto"):
    """(prepared cloud, (N, 33) FPFH): :func:`riga.geometry.fpfh.fpfh_features` (radius
    5·voxel, 100 nn) on normals of radius 2·voxel (30 nn) oriented toward the sensor, as Open3D's
    global registration tutorial; the points by :func:`baseline_rows`."""
    prep = _prepare(cloud, voxel_size, 2 * voxel_size, resample)
    return prep, fpfh_features(prep.points, prep.normals, voxel_size)


@dataclass(frozen=True)
class FpfhMatches:
    """Both clouds of a pair prepared for FPFH, their features and mutual feature matches.

    source, target: the prepared clouds; source_features (N, 33), target_features (M, 33);
    source_rows, target_rows: (C,) rows of the prepared clouds that match; ratio: (C,) each
    match's Lowe ratio 1 − d₁/d₂ (:func:`~riga.geometry.fpfh.mutual_matches`); feature_s / matching_s:
    the seconds the features and the matching took when they were computed. The FPFH
    baselines of one benchmark pair share one of these (:func:`fpfh_matches`), so the features
    are computed once and each method reports the seconds they cost.
    """

    source: PreparedCloud
    target: PreparedCloud
    source_features: np.ndarray
    target_features: np.ndarray
    source_rows: np.ndarray
    target_rows: np.ndarray
    ratio: np.ndarray
    feature_s: float
    matching_s: float


def fpfh_matches(source: PointCloud, target: PointCloud, voxel_size: float = 0.025,
                 resample: str = "auto") -> FpfhMatches:
    """:class:`FpfhMatches` of a pair: :func:`_fpfh` of both clouds, then their mutual nearest
    neighbours in FPFH space (:func:`~riga.geometry.fpfh.mutual_matches`), each timed.
    ``resample``: :func:`baseline_rows`' rule."""
    t0 = time.perf_counter()
    (sp, sf), (tp, tf) = _fpfh(source, voxel_size, resample), _fpfh(target, voxel_size, resample)
    t1 = time.perf_counter()
    si, ti, ratio = mutual_matches(sf, tf)
    return FpfhMatches(sp, tp, sf, tf, si, ti, ratio, t1 - t0, time.perf_counter() - t1)


def _o3d_feature(f: np.ndarray):
    import open3d as o3d

    feat = o3d.pipelines.registration.Feature()
    feat.data = np.ascontiguousarray(f.T)
    return feat


def fpfh_ransac(source: PointCloud, target: PointCloud, voxel_size: float = 0.025, seed: int = 0,
                max_iterations: int = 100000, confidence: float = 0.999, mutual_filter: bool = True,
                distance_factor: float = 1.5, features: FpfhMatches | None = None,
                resample: str = "auto") -> RegistrationResult:
    """Open3D FPFH (radius 5·voxel, 100 nn) + ``registration_ransac_based_on_feature_matching``.

    Normals with radius 2·voxel (30 nn), distance threshold ``distance_factor``·voxel,
    edge-length 0.9 and distance checkers, criteria (max_iterations, confidence): the
    settings of Open3D's global registration tutorial. ``features``: the pair's
    :func:`fpfh_matches` when already computed (its ``feature_s`` is the description time);
    ``resample``: :func:`baseline_rows`' rule.
    """
    import open3d as o3d

    reg = o3d.pipelines.registration
    m = features if features is not None else fpfh_matches(source, target, voxel_size, resample)
    sp, sf, tp, tf = m.source, m.source_features, m.target, m.target_features
    t1 = time.perf_counter()
    o3d.utility.random.seed(int(seed))
    thr = distance_factor * voxel_size
    res = reg.registration_ransac_based_on_feature_matching(
        _o3d_cloud(sp.points, sp.normals), _o3d_cloud(tp.points, tp.normals), _o3d_feature(sf), _o3d_feature(tf),
        mutual_filter, thr,
        reg.TransformationEstimationPointToPoint(False), 3,
        [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9), reg.CorrespondenceCheckerBasedOnDistance(thr)],
        reg.RANSACConvergenceCriteria(int(max_iterations), float(confidence)),
    )
    t2 = time.perf_counter()
    # IR/FMR are measured on the feature matches RANSAC starts from (mutual nearest neighbours
    # in FPFH space, what ``mutual_filter`` keeps), not on ``res.correspondence_set``: that is
    # the source points with a target point within the threshold under RANSAC's own pose
    # (spatial neighbours, not feature matches), whose "inlier ratio" is ~1 whenever it succeeds
    return _result("fpfh-ransac", res.transformation, source, target, sp, tp, m.source_rows, m.target_rows, thr,
                   res.fitness, m.feature_s, t2 - t1, {})


def fpfh_correspondences(source: PointCloud, target: PointCloud, voxel_size: float = 0.025,
                         resample: str = "auto"):
    """Mutual nearest neighbours in FPFH space: (src_points, tgt_points) (C, 3) each, for IR/FMR."""
    m = fpfh_matches(source, target, voxel_size, resample)
    return m.source.points[m.source_rows], m.target.points[m.target_rows]


def icp_point_to_plane(source: PointCloud, target: PointCloud, voxel_size: float = 0.025,
                       threshold: float | None = None, init: np.ndarray | None = None,
                       max_iterations: int = 50, resample: str = "auto") -> RegistrationResult:
    """Open3D point-to-plane ICP from the identity (or ``init``): what works without features
    when the clouds are already roughly aligned, and fails under large rotations. ``resample``:
    :func:`baseline_rows`' rule."""
    import open3d as o3d

    reg = o3d.pipelines.registration
    t0 = time.perf_counter()
    sp = _prepare(source, voxel_size, 2 * voxel_size, resample)
    tp = _prepare(target, voxel_size, 2 * voxel_size, resample)
    t1 = time.perf_counter()
    thr = threshold if threshold is not None else 4 * voxel_size
    res = reg.registration_icp(_o3d_cloud(sp.points), _o3d_cloud(tp.points, tp.normals), thr,
                               np.eye(4) if init is None else init,
                               reg.TransformationEstimationPointToPlane(),
                               reg.ICPConvergenceCriteria(max_iteration=max_iterations))
    t2 = time.perf_counter()
    corr = np.asarray(res.correspondence_set, dtype=np.int64).reshape(-1, 2)
    return _result("icp", res.transformation, source, target, sp, tp, corr[:, 0], corr[:, 1], thr, res.fitness,
                   t1 - t0, t2 - t1, {})


SC2_MATCHES = 2500  # the most distinctive mutual matches SC² runs on (its memory cap, riga.registration.sc2)


def fpfh_sc2(source: PointCloud, target: PointCloud, voxel_size: float = 0.025, seed: int = 0,
             distance_factor: float = 4.0, features: FpfhMatches | None = None,
             max_matches: int | None = SC2_MATCHES, resample: str = "auto", **sc2_options) -> RegistrationResult:
    """Open3D FPFH (as :func:`fpfh_ransac`), the ``max_matches`` mutual nearest feature matches with
    the best Lowe ratio (:func:`~riga.geometry.fpfh.most_distinctive`; None: all), then the SC²
    consensus of :mod:`riga.registration.sc2` at ``distance_factor``·voxel (0.1 m at 2.5 cm, the
    SC²-PCR 3DMatch setting), no ICP: the method a user would pick instead of RIGA.

    The cap by distinctiveness, not SC²'s own draw among all matches above its cap: on the 45
    rotated 3DLoMatch pairs of motion seeds 0-2, with every point of the fragments, 36 registered
    with the 2500 most distinctive against 35 with the draw (and 36 for an independent FPFH + SC²,
    experiments/judge-own-pose). The result's correspondences are the matches SC² ran on.

    ``features``: the pair's :func:`fpfh_matches` when already computed (its ``feature_s`` +
    ``matching_s`` are the description time). ``resample``: :func:`baseline_rows`' rule.
    ``sc2_options``: keyword arguments of :func:`~riga.registration.sc2.sc2_consensus`.
    """
    from riga.registration.sc2 import sc2_consensus

    m = features if features is not None else fpfh_matches(source, target, voxel_size, resample)
    t1 = time.perf_counter()
    si, ti, _ = most_distinctive(m.source_rows, m.target_rows, m.ratio, max_matches)
    sp, tp = m.source, m.target
    thr = distance_factor * voxel_size
    if len(si) >= 3:
        r = sc2_consensus(sp.points[si], tp.points[ti], inlier_threshold=thr, seed=seed, **sc2_options)
        T, info = r.transformation, {"consensus_size": r.consensus_size}
    else:  # too few feature matches for any pose
        T, info = np.eye(4), {}
    t2 = time.perf_counter()
    return _result("fpfh-sc2", T, source, target, sp, tp, si, ti, thr, float("nan"), m.feature_s + m.matching_s,
                   t2 - t1, info)
