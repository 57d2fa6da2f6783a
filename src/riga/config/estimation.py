"""Options of the pose stage: one small options object per estimator, and the policies around them.

Open3D's way: each estimator reads its own options object, and each option is declared once.
``estimator.method`` picks the global estimator, ``estimator.icp.enabled`` adds ICP after it, and
the ``policies:`` section names the choices beyond the paper that wrap the estimator
(:mod:`riga.registration.policies`): the arbiter between two node-pair sets, a second pose from
FPFH's own matches, FPFH matches beside RIGA's, and restarts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from riga.argtypes import MAX_RESTARTS  # the command line parses the same bound
from riga.errors import InputError

FPFH_CHOICES = ("inliers", "inliers+normals")  # policies.second_pose.choice (riga.registration.arbiter.fpfh_choice)
VERIFY_SCORES = ("fitness", "normals", "visibility", "combined")


def _num(x, lo=None, hi=None, integer=False, strict_lo=False) -> bool:
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
        return False
    if integer and not float(x).is_integer():
        return False
    if lo is not None and (x <= lo if strict_lo else x < lo):
        return False
    return hi is None or x <= hi


@dataclass
class RansacOptions:
    """Open3D correspondence RANSAC (``estimator.method: ransac``)."""

    iterations: int = 50000  # the worst case; RANSAC stops once it is ``confidence`` sure
    confidence: float = 0.999
    sample_size: int = 3
    edge_length: float = 0.9  # Open3D's edge-length checker

    def checks(self):
        return [(_num(self.iterations, 1, 10**7, True), "estimator.ransac.iterations must be an integer in [1, 1e7]"),
                (_num(self.confidence, 0, 1, strict_lo=True), "estimator.ransac.confidence must be in (0, 1]"),
                (_num(self.sample_size, 3, 100, True), "estimator.ransac.sample_size must be an integer in [3, 100]"),
                (_num(self.edge_length, 0, 1, strict_lo=True), "estimator.ransac.edge_length must be in (0, 1]")]


@dataclass
class LgrOptions:
    """Local-to-global registration, RANSAC-free (``estimator.method: lgr``; GeoTransformer)."""

    min_correspondences: int = 3  # of a node pair, for its own Procrustes hypothesis
    refine_iterations: int = 5
    inlier_threshold: float = 0.1

    def checks(self):
        return [(_num(self.min_correspondences, 3, None, True), "estimator.lgr.min_correspondences must be an integer >= 3"),
                (_num(self.refine_iterations, 0, 1000, True), "estimator.lgr.refine_iterations must be an integer in [0, 1000]"),
                (_num(self.inlier_threshold, 0, strict_lo=True), "estimator.lgr.inlier_threshold must be > 0")]


@dataclass
class Sc2Options:
    """Second-order spatial compatibility (``estimator.method: sc2``; riga.registration.sc2)."""

    threshold: float | None = None  # compatibility / inlier radius; None: estimator.inlier_threshold
    seeds: int = 100  # after non-maximum suppression
    k1: int = 30  # the two consensus-set sizes
    k2: int = 20
    max_correspondences: int = 2500  # memory 8 C² bytes; above it a draw by confidence
    refine_iterations: int = 5
    # node pairs as groups: correspondences of one node pair do not vouch for each other, and
    # hypotheses rank by node pairs with an inlier first
    distinct_groups: bool = False

    def checks(self):
        return [(self.threshold is None or _num(self.threshold, 0, strict_lo=True),
                 "estimator.sc2.threshold must be > 0 or null"),
                (_num(self.k2, 3, None, True) and _num(self.k1, self.k2, None, True),
                 "estimator.sc2: need integers k1 >= k2 >= 3"),
                (_num(self.seeds, 1, 10**5, True), "estimator.sc2.seeds must be an integer in [1, 1e5]"),
                (_num(self.max_correspondences, 3, 20000, True),
                 "estimator.sc2.max_correspondences must be an integer in [3, 20000]"),
                (_num(self.refine_iterations, 0, 1000, True), "estimator.sc2.refine_iterations must be an integer in [0, 1000]"),
                (isinstance(self.distinct_groups, bool), "estimator.sc2.distinct_groups must be true or false")]


@dataclass
class IcpOptions:
    """Point-to-plane ICP after the global estimate (``estimator.icp.enabled``)."""

    enabled: bool = False
    threshold: float | None = None  # default: 2 x sampling.voxel_size (or the inlier threshold)
    iterations: int = 30  # per scale
    # coarse to fine: ICP runs once per entry, at threshold x entry, in order ([4, 2, 1]: 4x, then
    # 2x, then 1x), which widens ICP's basin beyond one fixed radius
    scales: tuple[float, ...] = (1.0,)
    # source points of every pass but the last (0: all). Measured on the redkitchen runtime pair
    # (19k points): 4000 takes ICP from 0.31 s to 0.12 s and moves the pose by 0.005° and 0.2 mm
    coarse_points: int = 4000
    # true: ICP's pose is kept only if it has at least as many correspondence inliers as the pose it
    # started from (at low overlap ICP can slide a right pose off); false: ICP's pose always
    keep_support: bool = False
    # also refine the best this many node-pair poses (local hypotheses, as LGR makes them) and keep
    # the refined pose with most inliers
    hypotheses: int = 0
    hypothesis_points: int = 2000  # source points the candidates are refined on, before the winner gets all
    min_correspondences: int = 3  # of a node pair, for its local hypothesis

    def thresholds(self, voxel_size: float, inlier_threshold: float) -> list[float]:
        """ICP distance thresholds, coarse to fine: ``threshold`` (default 2 x ``voxel_size``, or
        ``inlier_threshold`` without voxels) times each of ``scales``."""
        base = self.threshold or (2 * voxel_size if voxel_size > 0 else inlier_threshold)
        return [float(base) * float(s) for s in self.scales]

    def checks(self):
        return [(isinstance(self.enabled, bool), "estimator.icp.enabled must be true or false"),
                (self.threshold is None or _num(self.threshold, 0, strict_lo=True), "estimator.icp.threshold must be > 0 or null"),
                (_num(self.iterations, 1, 10000, True), "estimator.icp.iterations must be an integer in [1, 10000]"),
                (isinstance(self.scales, (list, tuple)) and 1 <= len(self.scales) <= 16
                 and all(_num(x, 0, strict_lo=True) for x in self.scales),
                 "estimator.icp.scales must be a list of 1-16 positive numbers"),
                (_num(self.coarse_points, 0, None, True), "estimator.icp.coarse_points must be an integer >= 0"),
                (isinstance(self.keep_support, bool), "estimator.icp.keep_support must be true or false"),
                (_num(self.hypotheses, 0, 1000, True), "estimator.icp.hypotheses must be an integer in [0, 1000]"),
                (_num(self.hypothesis_points, 3, None, True), "estimator.icp.hypothesis_points must be an integer >= 3"),
                (_num(self.min_correspondences, 3, None, True), "estimator.icp.min_correspondences must be an integer >= 3")]


@dataclass
class EstimatorConfig:
    """The pose from correspondences: the global estimator and its ICP."""

    method: str = "ransac"  # a name in riga.registration.estimators.ESTIMATORS: ransac | lgr | svd | sc2
    inlier_threshold: float = 0.05  # metres: RANSAC's distance, inlier counting, the result's support
    min_inliers: int = 20  # success indicator: at least this many inlier correspondences
    ransac: RansacOptions = field(default_factory=RansacOptions)
    lgr: LgrOptions = field(default_factory=LgrOptions)
    sc2: Sc2Options = field(default_factory=Sc2Options)
    icp: IcpOptions = field(default_factory=IcpOptions)

    def icp_thresholds(self, voxel_size: float) -> list[float]:
        return self.icp.thresholds(voxel_size, self.inlier_threshold)

    def checks(self):
        return [(_num(self.inlier_threshold, 0, strict_lo=True), "estimator.inlier_threshold must be > 0"),
                (_num(self.min_inliers, 0, None, True), "estimator.min_inliers must be an integer >= 0"),
                *self.ransac.checks(), *self.lgr.checks(), *self.sc2.checks(), *self.icp.checks()]


@dataclass
class SecondPoseOptions:
    """A second pose from FPFH's own mutual matches of the prepared clouds, estimated by the
    preset's estimator, kept over RIGA's when it has more inliers over both correspondence sets
    (riga.registration.policies.SecondPose; not in the paper; docs/presets.md)."""

    enabled: bool = False
    below: int = 0  # n > 0: only when RIGA's pose has fewer than n inlier correspondences; 0: always
    # ICP of the FPFH pose: the scales of the ICP threshold ([] = none); null: the estimator's own
    icp_scales: tuple[float, ...] | None = None
    points: int = 0  # n > 0: match among n random points of each cloud (the features use all); 0: all
    max_matches: int = 0  # n > 0: the n mutual matches with the best Lowe ratio go to the estimator; 0: all
    # how one of the two poses is kept (riga.registration.arbiter.fpfh_choice): "inliers" (FPFH's when
    # it has more inliers over both correspondence sets), "inliers+normals" (that, unless FPFH's pose
    # lays under half as much of the source near the target with agreeing normals as RIGA's)
    choice: str = "inliers"

    def checks(self):
        return [(isinstance(self.enabled, bool), "policies.second_pose.enabled must be true or false"),
                (self.choice in FPFH_CHOICES,
                 f"policies.second_pose.choice must be one of {', '.join(FPFH_CHOICES)}, got {self.choice!r}"),
                (_num(self.below, 0, None, True), "policies.second_pose.below must be an integer >= 0"),
                (self.icp_scales is None or all(_num(x, 0, strict_lo=True) for x in self.icp_scales),
                 "policies.second_pose.icp_scales must be null or a list of positive numbers"),
                (_num(self.points, 0, None, True), "policies.second_pose.points must be an integer >= 0"),
                (_num(self.max_matches, 0, None, True), "policies.second_pose.max_matches must be an integer >= 0")]


@dataclass
class FpfhMatchesOptions:
    """FPFH matches beside RIGA's correspondences, each its own group, for the consensus
    estimators (riga.registration.policies.with_fpfh_matches; not in the paper)."""

    count: int = 0  # the n most distinctive mutual FPFH matches (Lowe's ratio); 0: none
    # λ >= 0: mutual nearest neighbours of [FPFH/‖FPFH‖, λ·d̂/‖d̂‖], d̂ RIGA's node descriptor
    # interpolated at each point (riga.registration.fusion); 0: FPFH alone
    fusion: float = 0.0
    points: int = 0  # points of each cloud that take part (a draw of the seed; features use all); 0: all
    only: bool = False  # true: the estimator gets the FPFH matches alone (no coarse-to-fine matching)

    def checks(self):
        return [(_num(self.count, 0, 10**6, True), "policies.fpfh_matches.count must be an integer in [0, 1e6]"),
                (_num(self.fusion, 0), "policies.fpfh_matches.fusion must be a number >= 0"),
                (self.fusion == 0 or self.count > 0, "policies.fpfh_matches.fusion > 0 needs count > 0"),
                (_num(self.points, 0, None, True), "policies.fpfh_matches.points must be an integer >= 0"),
                (isinstance(self.only, bool), "policies.fpfh_matches.only must be true or false"),
                (not self.only or self.count > 0, "policies.fpfh_matches.only needs count > 0 (else nothing is matched)")]


@dataclass(frozen=True)
class VerifyOptions:
    """Hypothesis verification (``policies.verify``; riga.registration.verify; not in the paper):
    candidate poses scored by what the whole clouds say, the best kept. Lengths are multiples of
    ``threshold`` (τ, in the clouds' units).

    enabled: the policy is on (riga.registration.policies.Verified).
    sc2_hypotheses: candidates from SC²'s best distinct hypotheses (with estimator.method sc2).
    node_pair_hypotheses: candidates from the best node-pair poses (local hypotheses).
    threshold: τ, the ICP and match radius (null: estimator.inlier_threshold).
    score: which score ranks the candidates (higher is better, ties: lower rmse, then the
        earlier candidate): ``fitness``; ``normals`` (fitness × normal agreement: the share
        of source points matched with agreeing normals); ``visibility`` (fitness minus
        ``free_space_weight`` × the free-space share); ``combined`` (fitness × normal
        agreement minus ``free_space_weight`` × the free-space share).
    free_space_weight: w above.
    icp_scales: the ICP radii from each candidate, in τ, coarse to fine (empty: score it as it is).
    icp_iterations: point-to-plane iterations at each radius.
    normal_angle_deg: θ of the normal test.
    free_space_margin: how far in front of the other cloud's surface (in τ) a point must lie
        to count as in free space.
    pixel_spacings: cube-map pixel width, in median angular point spacings.
    max_points: source (and target) points scored, evenly spaced rows (0: all).
    coarse_target_points: the target points every ICP radius but the last pulls toward, evenly
        spaced rows (0: all of them). A wide radius needs no dense target, and each short ICP
        builds a KD-tree of its target, most of its time.
    keep_margin: the first candidate (the estimator's pose) is replaced only by one whose
        score is higher by more than this.
    flip_angles_deg: :class:`HypothesisVerifier` adds the first candidate turned by each of
        these about each principal axis (:func:`flip_candidates`; empty: no flips).
    flip_search: the grid of axis positions each flip tries (``search``; 1: the centroid).
    below: n > 0: verify only when the estimator's pose has fewer than n inlier correspondences
        (a pose with that much support is kept as it is); 0: always.
    """

    enabled: bool = False
    sc2_hypotheses: int = 3
    node_pair_hypotheses: int = 0
    threshold: float | None = None
    score: str = "visibility"
    free_space_weight: float = 2.0
    icp_scales: tuple[float, ...] = (4.0, 2.0, 1.0)
    icp_iterations: int = 10
    normal_angle_deg: float = 45.0
    free_space_margin: float = 1.0
    pixel_spacings: float = 2.0
    max_points: int = 1000
    coarse_target_points: int = 0
    keep_margin: float = 0.0
    flip_angles_deg: tuple[float, ...] = (180.0,)
    flip_search: int = 9
    below: int = 0

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool):
            raise InputError(f"policies.verify.enabled must be true or false, got {self.enabled!r}")
        if not _num(self.below, 0, None, True):
            raise InputError(f"policies.verify.below must be an integer >= 0, got {self.below!r}")
        if not (_num(self.sc2_hypotheses, 0, 100, True) and _num(self.node_pair_hypotheses, 0, 100, True)):
            raise InputError("policies.verify.sc2_hypotheses and node_pair_hypotheses must be integers in [0, 100]")
        if self.threshold is not None and not _num(self.threshold, 0, strict_lo=True):
            raise InputError(f"policies.verify.threshold must be positive or null, got {self.threshold!r}")
        if self.score not in VERIFY_SCORES:
            raise InputError(f"policies.verify.score must be one of {', '.join(VERIFY_SCORES)}, got {self.score!r}")
        if self.icp_iterations < 0 or self.max_points < 0 or any(not x > 0 for x in self.icp_scales):
            raise InputError("policies.verify: icp_iterations and max_points must be non-negative, icp_scales positive")
        if not _num(self.coarse_target_points, 0, None, True):
            raise InputError(f"policies.verify.coarse_target_points must be an integer >= 0, got {self.coarse_target_points!r}")
        if not 0 < self.normal_angle_deg < 180:
            raise InputError(f"policies.verify.normal_angle_deg must be in (0, 180), got {self.normal_angle_deg!r}")
        if self.free_space_margin <= 0 or self.pixel_spacings <= 0 or not self.free_space_weight >= 0:
            raise InputError("policies.verify: free_space_margin and pixel_spacings must be positive, free_space_weight >= 0")
        if self.flip_search < 1 or not all(math.isfinite(float(a)) for a in self.flip_angles_deg):
            raise InputError("policies.verify: flip_search must be at least 1 and flip_angles_deg finite")


    def checks(self):
        return []  # checked when built (__post_init__), so a direct VerifyOptions(...) is checked too

    def resolved(self, threshold: float) -> "VerifyOptions":
        """These options with ``threshold`` set (the estimator's inlier threshold when null)."""
        return self if self.threshold is not None else replace(self, threshold=float(threshold))


@dataclass
class PoliciesConfig:
    """Choices beyond the paper around the estimator, each a wrapper (riga.registration.policies)."""

    # with matching.consensus_candidates > 0: estimate a pose from the consensus's node pairs and
    # one from the ranking's alone, keep the consensus pose only when it has more cross support
    # (riga.registration.arbiter; needs ICP; docs/presets.md, "Node consensus")
    arbiter: bool = False
    second_pose: SecondPoseOptions = field(default_factory=SecondPoseOptions)
    fpfh_matches: FpfhMatchesOptions = field(default_factory=FpfhMatchesOptions)
    # register this many times, each with its own node sampling, keep the result with most inlier
    # correspondences (about R times slower; docs/presets.md, "Restarts")
    restarts: int = 1
    # with verify on: restart k + 1 runs only while every run before it has a verified score below
    # this and no two of them agree on the pose; the run of the highest verified score is kept
    # (null: every restart runs and the inlier count decides; docs/presets.md, "Restarts")
    restart_below: float | None = None
    verify: VerifyOptions = field(default_factory=VerifyOptions)

    def checks(self):
        return [(isinstance(self.arbiter, bool), "policies.arbiter must be true or false"),
                (_num(self.restarts, 1, MAX_RESTARTS, True), f"policies.restarts must be an integer in [1, {MAX_RESTARTS}]"),
                (self.restart_below is None or _num(self.restart_below, -2.0, 2.0),
                 "policies.restart_below must be a number in [-2, 2] or null"),
                (self.restart_below is None or self.verify.enabled,
                 "policies.restart_below needs policies.verify.enabled (it reads the verified score)"),
                *self.second_pose.checks(), *self.fpfh_matches.checks()]
