"""The registration methods a benchmark compares, behind one interface.

A :class:`Method` turns a :class:`~riga.data.pair.RegistrationPair` into a
:class:`MethodOutput` (estimate, correspondences, seconds): RIGA with each estimator
(``riga-ransac``, ``riga-lgr``, ``riga-svd``, ``riga-sc2``), Open3D FPFH + RANSAC
(``fpfh-ransac``, and ``fpfh-ransac-icp`` refined by the RIGA preset's ICP schedule), FPFH +
SC² consensus (``fpfh-sc2``) and point-to-plane ICP from the identity (``icp``, whose
correspondences are its final correspondence set). RIGA rows also report the pose by RIGA's own
correspondences (``extra["own_pose"]``: before the FPFH second pose could replace it).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from riga.data.pair import RegistrationPair
from riga.errors import InputError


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


def _fpfh_matches(cache: dict | None, pair: RegistrationPair, voxel_size: float):
    """The pair's :func:`~riga.evaluation.baselines.fpfh_matches`, once per pair and voxel for
    the methods sharing ``cache`` (a fresh computation without one)."""
    from riga.evaluation.baselines import fpfh_matches

    if cache is None:
        return fpfh_matches(pair.source, pair.target, voxel_size)
    per_voxel = cache.setdefault(float(voxel_size), {})
    return _once_per_pair(per_voxel, pair, lambda: fpfh_matches(pair.source, pair.target, voxel_size))[0]


class RigaMethod(Method):
    """RIGA through :meth:`Registrator.register` with one estimator.

    Methods sharing a ``cache`` (a dict) prepare, describe and match each pair once
    (:meth:`Registrator.match_pair`); each estimator then runs its own estimation on it
    (:meth:`Registrator.estimate_matched`: the arbitration, the second pose and ICP as
    :meth:`register` runs them), so every row is what ``register(..., estimator=...)`` gives,
    and the timings share the description and matching and differ in the estimation. Under
    ``policies.restarts`` > 1 every estimator registers on its own.
    """

    def __init__(self, registrator, estimator: str = "ransac", name: str | None = None, label: str | None = None,
                 cache: dict | None = None):
        self.registrator = registrator
        self.estimator = estimator
        self.name = name or f"riga-{estimator}"
        self.label = label or METHOD_LABELS.get(self.name, self.name)
        if label is None and registrator.config.estimator.icp.enabled:
            self.label += " + ICP"  # the preset refines every estimate with ICP
        if label is None and registrator.config.policies.second_pose.enabled:
            self.label += " + FPFH 2nd pose"  # the preset may keep a pose from FPFH's matches instead
        self.cache = cache

    def run(self, pair: RegistrationPair) -> MethodOutput:
        from riga.registration.policies import second_pose_candidates

        reg = self.registrator
        if self.cache is None or reg.config.policies.restarts != 1:
            res = reg.register(pair.source, pair.target, estimator=self.estimator)
        else:
            matched, _ = _once_per_pair(self.cache, pair, lambda: reg.match_pair(
                pair.source, pair.target, estimator=self.estimator))
            res = reg.estimate_matched(matched, self.estimator)
        extra = {"num_inliers": res.num_inliers, "fitness": res.fitness, "success_indicator": res.success,
                 "stages": dict(res.timings.stages)}
        if "verification" in res.info:
            extra["verification"] = {k: res.info["verification"][k] for k in ("index", "candidates", "replaced")
                                     if k in res.info["verification"]}
        if "restarts" in res.info:  # policies.restarts: how many node samplings ran
            extra["runs"] = len(res.info["restarts"])
        poses, choice = second_pose_candidates(res.info)  # policies.second_pose: both poses, for the record
        if poses:
            extra["poses"] = poses
        if choice:
            extra["choice"] = choice
        # the pose by RIGA's own correspondences, before the second pose could replace it: the
        # record's when the second pose was estimated, else the final pose itself
        extra["own_pose"] = poses["riga"] if poses else np.asarray(res.transformation, dtype=np.float64)
        return MethodOutput(
            np.asarray(res.transformation, dtype=np.float64), res.source_points, res.target_points,
            res.timings.description_s, res.timings.registration_s, np.asarray(res.confidence, dtype=np.float64),
            extra,
        )


class FpfhRansacMethod(Method):
    """Open3D FPFH + RANSAC; with ``icp_thresholds`` refined by the same coarse-to-fine
    point-to-plane ICP as a RIGA preset (so "+ ICP" rows compare like with like).

    Methods sharing a ``cache`` (a dict) run FPFH + RANSAC once per pair; FPFH methods sharing
    ``features`` (a dict) compute each pair's FPFH features and matches once
    (:func:`~riga.evaluation.baselines.fpfh_matches`) and each report the seconds they took.
    """

    def __init__(self, voxel_size: float, seed: int = 0, icp_thresholds=None, icp_iterations: int = 30,
                 cache: dict | None = None, features: dict | None = None):
        self.voxel_size = float(voxel_size)
        self.seed = int(seed)
        self.icp_thresholds = None if icp_thresholds is None else [float(x) for x in icp_thresholds]
        self.icp_iterations = int(icp_iterations)
        self.cache = cache
        self.features = features
        self.name = "fpfh-ransac" if self.icp_thresholds is None else "fpfh-ransac-icp"
        self.label = METHOD_LABELS[self.name]

    def run(self, pair: RegistrationPair) -> MethodOutput:
        from riga.evaluation.baselines import fpfh_ransac
        from riga.registration.estimators import refine_icp

        b, _ = _once_per_pair(self.cache, pair, lambda: fpfh_ransac(
            pair.source, pair.target, self.voxel_size, self.seed,
            features=_fpfh_matches(self.features, pair, self.voxel_size)))
        T, reg_s, extra = b.transformation, b.timings.registration_s, {"fitness": b.fitness}
        if self.icp_thresholds is not None:
            t = time.perf_counter()
            sp, tp = b.prepared  # the clouds FPFH + RANSAC ran on
            T = refine_icp(sp.points, tp.points, tp.normals, T, self.icp_thresholds, self.icp_iterations)
            reg_s += time.perf_counter() - t
            extra["icp_thresholds"] = self.icp_thresholds
        return MethodOutput(T, b.source_points, b.target_points, b.timings.description_s, reg_s, None, extra)


class FpfhSc2Method(Method):
    """Open3D FPFH, the 2500 most distinctive mutual feature matches, SC² consensus, no ICP
    (:func:`riga.evaluation.baselines.fpfh_sc2`)."""

    name = "fpfh-sc2"
    label = METHOD_LABELS["fpfh-sc2"]

    def __init__(self, voxel_size: float, seed: int = 0, features: dict | None = None):
        self.voxel_size = float(voxel_size)
        self.seed = int(seed)
        self.features = features  # shared with FPFH + RANSAC: see FpfhRansacMethod

    def run(self, pair: RegistrationPair) -> MethodOutput:
        from riga.evaluation.baselines import fpfh_sc2

        b = fpfh_sc2(pair.source, pair.target, self.voxel_size, self.seed,
                     features=_fpfh_matches(self.features, pair, self.voxel_size))
        return MethodOutput(b.transformation, b.source_points, b.target_points, b.timings.description_s,
                            b.timings.registration_s, None, {"num_inliers": b.num_inliers, **b.info})


class IcpMethod(Method):
    name = "icp"
    label = METHOD_LABELS["icp"]

    def __init__(self, voxel_size: float):
        self.voxel_size = float(voxel_size)

    def run(self, pair: RegistrationPair) -> MethodOutput:
        from riga.evaluation.baselines import icp_point_to_plane

        b = icp_point_to_plane(pair.source, pair.target, self.voxel_size)
        return MethodOutput(b.transformation, b.source_points, b.target_points, b.timings.description_s,
                            b.timings.registration_s, None, {"fitness": b.fitness})


def build_methods(names: Sequence[str], registrator, voxel: float, seed: int) -> list[Method]:
    out: list[Method] = []
    shared: dict = {}  # one description per pair for all RIGA estimators
    fpfh: dict = {}  # one FPFH + RANSAC per pair, with and without ICP
    features: dict = {}  # one set of FPFH features and matches per pair, for RANSAC and SC²
    for n in names:
        if n.startswith("riga-"):
            if registrator is not None:
                out.append(RigaMethod(registrator, n.split("-", 1)[1], cache=shared))
        elif n == "fpfh-ransac":
            out.append(FpfhRansacMethod(voxel, seed, cache=fpfh, features=features))
        elif n == "fpfh-ransac-icp":
            # the RIGA preset's ICP schedule, scaled to the baseline's voxel
            icp = icp_schedule(registrator, voxel)
            out.append(FpfhRansacMethod(voxel, seed, icp_thresholds=icp[0], icp_iterations=icp[1], cache=fpfh,
                                       features=features))
        elif n == "fpfh-sc2":
            out.append(FpfhSc2Method(voxel, seed, features=features))
        elif n == "icp":
            out.append(IcpMethod(voxel))
        else:
            raise InputError(f"unknown method {n!r}; choose from {', '.join(METHODS)}")
    return out


def icp_schedule(registrator, voxel: float) -> tuple[list[float], int]:
    """(thresholds, iterations) of the registrator's ICP for a baseline at ``voxel``
    (indoor: 0.2, 0.1, 0.05 m at 2.5 cm)."""
    from riga.config import EstimatorConfig

    e = registrator.config.estimator if registrator is not None else EstimatorConfig()
    return e.icp_thresholds(voxel), int(e.icp.iterations)
