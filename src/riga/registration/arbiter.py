"""Choosing between two poses (not in the paper): those of two node-pair sets
(``policies.arbiter``), and RIGA's against FPFH's (``policies.second_pose``).

Node consensus (:func:`riga.model.matching.node_consensus`) raises the inlier ratio where the
overlap is large, but at low overlap the largest length-consistent node-pair set is often a
wrong motion, and the preset's ranking alone would have registered the pair. The arbiter
keeps both: the pipeline matches and estimates once per node-pair set, and :func:`arbitrate`
picks a pose by *cross support*: each pose is counted on the correspondences of the other set,
the ones it was not estimated from. Counting a pose on its own correspondences favours it
(the estimator chose it because they agree with it), and the consensus set is chosen for its
self-agreement, so a wrong but consistent motion would win there.

Chosen on 120 tuning pairs (docs/presets.md, "Node consensus"): registration recall 69 with
either set alone, 72 with cross support, 71 counting both poses on the ranking's set, 71 on
their own sets, 68 by fitness; 73 for an oracle.

The second choice here is between RIGA's pose and a pose from FPFH's own matches
(``policies.second_pose``; :func:`fpfh_support`, :func:`fpfh_choice`). There the two sets differ in
size and in kind (a few hundred coarse-to-fine correspondences against thousands of feature
matches), and cross support loses at low overlap (:func:`fpfh_choice`), so the pose with more
inliers over both sets together is kept; with ``choice: inliers+normals`` not if it lays less than
half as much of the source on the target with agreeing normals (:func:`normal_fitness`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from riga.config import FPFH_CHOICES
from riga.errors import InputError
from riga.geometry.overlap import correspondence_inliers
from riga.geometry.se3 import rotate_vectors, transform_points

NORMAL_RADIUS = 0.05  # metres: normal_fitness's default reach (the second pose passes its finest ICP threshold)
NORMAL_ANGLE = 30.0  # degrees: how far a moved normal may turn from its target neighbour's
NORMAL_SHARE = 0.5  # inliers+normals: the FPFH pose needs at least this share of RIGA's normal fitness


class ArbiterChoice(NamedTuple):
    """use_consensus: the consensus pose won; ranked_support: the consensus set's
    correspondences within the threshold of the ranking's pose; consensus_support: the
    ranking's correspondences within the threshold of the consensus pose."""

    use_consensus: bool
    ranked_support: int
    consensus_support: int


def arbitrate(ranked_pose: np.ndarray, consensus_pose: np.ndarray, ranked: tuple[np.ndarray, np.ndarray],
              consensus: tuple[np.ndarray, np.ndarray], threshold: float) -> ArbiterChoice:
    """Keep the consensus pose only if it has strictly more cross support.

    Args:
        ranked_pose, consensus_pose: (4, 4) poses estimated from the ranking's and the
            consensus's correspondences.
        ranked, consensus: the two correspondence sets, each a pair of (C, 3) arrays
            (source points, target points); C may differ between them.
        threshold: inlier distance (``estimator.inlier_threshold``).
    Ties go to the ranking's pose (the preset's own answer).
    """
    a = int(correspondence_inliers(ranked_pose, *consensus, threshold).sum())
    b = int(correspondence_inliers(consensus_pose, *ranked, threshold).sum())
    return ArbiterChoice(b > a, a, b)


class FpfhSupport(NamedTuple):
    """Inlier counts (within the threshold) of RIGA's pose and the FPFH pose on RIGA's
    correspondences and on FPFH's matches: riga_on_riga, riga_on_fpfh, fpfh_on_riga,
    fpfh_on_fpfh; num_riga, num_fpfh: the two sets' sizes."""

    riga_on_riga: int
    riga_on_fpfh: int
    fpfh_on_riga: int
    fpfh_on_fpfh: int
    num_riga: int
    num_fpfh: int


def fpfh_support(riga_pose: np.ndarray, fpfh_pose: np.ndarray, riga: tuple[np.ndarray, np.ndarray],
                 fpfh: tuple[np.ndarray, np.ndarray], threshold: float) -> FpfhSupport:
    """Both poses counted on both correspondence sets (each a pair of (C, 3) arrays)."""
    count = lambda T, s: int(correspondence_inliers(T, *s, threshold).sum())  # noqa: E731
    return FpfhSupport(count(riga_pose, riga), count(riga_pose, fpfh), count(fpfh_pose, riga),
                       count(fpfh_pose, fpfh), len(riga[0]), len(fpfh[0]))


def normal_fitness(T: np.ndarray, src_points: np.ndarray, src_normals: np.ndarray, tgt_points: np.ndarray,
                   tgt_normals: np.ndarray, radius: float = NORMAL_RADIUS, max_angle: float = NORMAL_ANGLE,
                   tree=None) -> float:
    """The fraction of the (N, 3) source points that pose ``T`` (4, 4) lays within ``radius`` of
    their nearest (M, 3) target point with the moved normal within ``max_angle`` degrees of that
    point's normal. Normals oriented toward the sensors (the indoor preset's) make this a test of
    the side a surface is seen from: a wrong pose that lays a surface against the back of another,
    or a wall on a floor, finds points near it but not normals that agree. ``tree``: a SciPy
    cKDTree of ``tgt_points`` when one is at hand."""
    from scipy.spatial import cKDTree

    from riga.geometry.neighbors import query_workers

    src_points = np.asarray(src_points, dtype=np.float64)
    if len(src_points) == 0 or len(tgt_points) == 0:
        return 0.0
    tree = tree if tree is not None else cKDTree(np.asarray(tgt_points, dtype=np.float64))
    d, j = tree.query(transform_points(T, src_points), k=1, distance_upper_bound=radius, workers=query_workers())
    near = np.isfinite(d)
    if not near.any():
        return 0.0
    moved = rotate_vectors(np.asarray(T)[:3, :3], np.asarray(src_normals, dtype=np.float64)[near])
    agree = np.einsum("ij,ij->i", moved, np.asarray(tgt_normals, dtype=np.float64)[j[near]]) > np.cos(
        np.radians(max_angle))
    return float(agree.sum() / len(src_points))


def fpfh_choice(support: FpfhSupport, agree: bool, rule: str = "inliers",
                normals: tuple[float, float] | None = None) -> bool:
    """Whether the FPFH pose replaces RIGA's (``policies.second_pose``): never when the two poses
    agree; otherwise when it has strictly more inliers among all the correspondences, RIGA's
    and FPFH's together (SC²'s own rule between hypotheses). Ties keep RIGA's pose.

    Chosen on three validation sets, 170 registrations with both poses recorded
    (docs/presets.md, "A second pose from FPFH"): cross support (each pose counted on the
    other's set, the consensus arbiter's rule) keeps RIGA's wrong pose at low overlap on real
    scans, where RIGA's few right correspondences cannot outvote the chance inliers of
    FPFH's thousands.

    ``rule="inliers+normals"`` (``policies.second_pose.choice``): the same, unless the FPFH pose's
    :func:`normal_fitness` is under half of RIGA's (``normals`` = (RIGA's, FPFH's)): a pose that
    lays surfaces against their backs finds chance inliers among thousands of FPFH matches, but
    few normals that agree. Chosen on the tuning pairs of experiments/judge-own-pose (the held-out
    walk's posed fragments and the posed slambook frames, 201 registrations): of the 34 pairs where
    exactly one of the two poses registers, the inlier rule kept the right pose on 33; it lost one
    to an FPFH pose whose normal fitness was 0.00 against RIGA's 0.19. Where the inlier rule chose
    FPFH's pose, FPFH's normal fitness was at most 0.001 of RIGA's on 12 pairs (all 12 FPFH poses
    wrong) and at least 0.65 of it on the other 20; the half lies in that gap. Requiring the larger
    normal fitness instead lost a right FPFH pose whose normal fitness was 0.92 of RIGA's.
    """
    if rule not in FPFH_CHOICES:
        raise InputError(f"unknown second-pose choice {rule!r}; choose from {', '.join(FPFH_CHOICES)}")
    if agree:
        return False
    fpfh = support.fpfh_on_riga + support.fpfh_on_fpfh
    riga = support.riga_on_riga + support.riga_on_fpfh
    if rule == "inliers":
        return fpfh > riga
    if normals is None:
        raise InputError("the inliers+normals choice needs the normal fitness of both poses")
    return fpfh > riga and normals[1] >= NORMAL_SHARE * normals[0]
