"""The LiDAR baseline a LiDAR user would pick: KISS-Matcher (pip ``kiss-matcher``, an optional
dependency: ``pip install 'riga[lidar]'``), behind the benchmark's :class:`~riga.evaluation.methods.Method`
interface.

KISS-Matcher (Lim et al., ICRA 2025) voxelises both clouds, computes its own faster-PFH
features, matches them, prunes the matches by graph-theoretic max clique (ROBIN) and solves the
pose with GNC-TLS. Its matches index its own keypoints, so the benchmark scores its pose only.
"""

from __future__ import annotations

import importlib.util
import time

import numpy as np

from riga.data.pair import RegistrationPair
from riga.evaluation.methods import Method, MethodOutput

KISS_MATCHER = "kiss-matcher"


def kiss_matcher_available() -> bool:
    """Whether the optional ``kiss_matcher`` package can be imported here."""
    return importlib.util.find_spec("kiss_matcher") is not None


class KissMatcherMethod(Method):
    """KISS-Matcher at ``voxel_size`` (its one parameter; 0.3 m is its outdoor default and the
    ``outdoor`` preset's voxel). Its whole ``estimate`` (voxelisation, features, matching,
    pruning, solver) is the registration time; there is no separate description."""

    name = KISS_MATCHER
    label = "KISS-Matcher"

    def __init__(self, voxel_size: float = 0.3):
        self.voxel_size = float(voxel_size)

    def run(self, pair: RegistrationPair) -> MethodOutput:
        import kiss_matcher as km

        t0 = time.perf_counter()
        matcher = km.KISSMatcher(km.KISSMatcherConfig(self.voxel_size))
        sol = matcher.estimate(np.ascontiguousarray(pair.source.points, dtype=np.float64),
                               np.ascontiguousarray(pair.target.points, dtype=np.float64))
        seconds = time.perf_counter() - t0
        T = np.eye(4)
        T[:3, :3] = np.asarray(sol.rotation, dtype=np.float64).reshape(3, 3)
        T[:3, 3] = np.asarray(sol.translation, dtype=np.float64).reshape(3)
        if not np.isfinite(T).all():
            T = np.eye(4)
        none = np.zeros((0, 3))  # its matches are indices into its own keypoints: not scored here
        return MethodOutput(T, none, none, 0.0, seconds, None,
                            {"valid": bool(sol.valid), "final_inliers": int(matcher.get_num_final_inliers()),
                             "rotation_inliers": int(matcher.get_num_rotation_inliers())})
