"""Choosing between the poses of two node-pair sets (``matching.consensus_arbiter``; not in the paper).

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
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from riga.geometry.overlap import correspondence_inliers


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
