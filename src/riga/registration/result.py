"""What a registration returns, for RIGA and for the baselines alike: :class:`RegistrationResult`
(Open3D's ``RegistrationResult`` idea: the pose with the evidence a user can act on)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from riga.geometry.cloud import PointCloud
from riga.geometry.overlap import correspondence_inliers, overlap_ratio
from riga.model.frame import PreparedCloud, PreparedFrame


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
    info: the config name, point counts, seed, inlier threshold, FPFH matches added; with
        ``policies.arbiter``, also ``node_pairs`` (``"ranking"`` or ``"consensus"``:
        whose correspondences and pose these are), ``arbiter`` (``"poses agree"``,
        ``"cross support"`` or ``"no ICP"``) and ``arbiter_support`` (the two cross supports, or None).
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
    # the prepared (downsampled) clouds the estimate was made on, for re-estimation with ICP
    prepared: tuple[PreparedCloud, PreparedCloud] | None = field(default=None, repr=False, compare=False)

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


def support_fields(T: np.ndarray, problem, inlier_threshold: float, min_inliers: int) -> dict:
    """A result's support fields of pose ``T`` on a :class:`~riga.registration.estimators.PoseProblem`:
    inliers within ``inlier_threshold``, their count and ratio, the fitness on the prepared clouds
    (nan without them), and success (at least ``min_inliers`` inliers)."""
    inl = correspondence_inliers(T, problem.src, problem.tgt, inlier_threshold)
    fitness = (overlap_ratio(problem.source_points, problem.target_points, T, inlier_threshold)
               if problem.source_points is not None else float("nan"))
    return {"inliers": inl, "num_inliers": int(inl.sum()), "inlier_ratio": float(inl.mean()) if len(inl) else 0.0,
            "fitness": fitness, "success": bool(inl.sum() >= min_inliers)}


def descriptors_of(prep: PreparedFrame, d) -> Descriptors:
    """:class:`Descriptors` of a prepared frame and its :class:`~riga.model.riga.FrameDescriptors`."""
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

