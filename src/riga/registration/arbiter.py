"""Choosing between the poses of two node-pair sets (``matching.consensus_arbiter``; not in the paper).

Node consensus (:func:`riga.model.matching.node_consensus`) raises the inlier ratio where the
overlap is large, but at low overlap the largest length-consistent node-pair set is often a
wrong motion, and the preset's ranking alone would have registered the pair. The arbiter
keeps both: the pipeline matches and estimates once per node-pair set, and this module picks
the pose that more of the *ranking's* correspondences agree with. Those correspondences were
chosen without looking at lengths, so they are an independent vote: a wrong motion that the
consensus made self-consistent finds few supporters among them.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from riga.geometry.overlap import correspondence_inliers


class ArbiterChoice(NamedTuple):
    """use_consensus: the consensus pose won; ranked_support / consensus_support: the
    ranking's correspondences within the threshold of each pose."""

    use_consensus: bool
    ranked_support: int
    consensus_support: int


def arbitrate(ranked_pose: np.ndarray, consensus_pose: np.ndarray, src: np.ndarray, tgt: np.ndarray,
              threshold: float) -> ArbiterChoice:
    """Keep the consensus pose only if strictly more of the ranking's correspondences support it.

    Args:
        ranked_pose, consensus_pose: (4, 4) poses estimated from the ranking's and the
            consensus's node pairs.
        src, tgt: (C, 3) the ranking's correspondences.
        threshold: inlier distance (``estimator.inlier_threshold``).
    Ties go to the ranking's pose (the preset's own answer).
    """
    a = int(correspondence_inliers(ranked_pose, src, tgt, threshold).sum())
    b = int(correspondence_inliers(consensus_pose, src, tgt, threshold).sum())
    return ArbiterChoice(b > a, a, b)
