"""The FPFH baselines: FPFH + RANSAC reports IR/FMR on its feature matches, not on RANSAC's inliers;
FPFH + SC² runs the SC² consensus on those same matches."""

import numpy as np

from riga.data import synthetic as S
from riga.evaluation.baselines import fpfh_correspondences, fpfh_ransac


def test_fpfh_ransac_correspondences_are_the_feature_matches():
    pair = S.make_indoor_pair(11, overlap_range=(0.3, 1.0), n_views=4, resolution_scale=0.5)
    b = fpfh_ransac(pair.source, pair.target, 0.025, seed=0)
    src, tgt = fpfh_correspondences(pair.source, pair.target, 0.025)
    # the same mutual nearest neighbours in FPFH space that fpfh_correspondences finds
    assert b.num_correspondences == len(src) > 100
    np.testing.assert_allclose(np.sort(b.source_points, axis=0), np.sort(src, axis=0))
    # only a part of them are right under the ground truth (Open3D's correspondence_set,
    # spatial neighbours under RANSAC's pose, would give ~1 here)
    moved = b.source_points @ pair.transform[:3, :3].T + pair.transform[:3, 3]
    ir = float(np.mean(np.linalg.norm(moved - b.target_points, axis=1) < 0.1))
    assert 0.0 < ir < 0.9


def test_fpfh_sc2_registers_on_the_same_feature_matches():
    from riga.evaluation.baselines import fpfh_sc2
    pair = S.make_indoor_pair(11, overlap_range=(0.3, 1.0), n_views=4, resolution_scale=0.5)
    b = fpfh_sc2(pair.source, pair.target, 0.025, seed=0)
    src, _ = fpfh_correspondences(pair.source, pair.target, 0.025)
    np.testing.assert_allclose(np.sort(b.source_points, axis=0), np.sort(src, axis=0))
    # a consensus maximiser: its pose has at least the support the true pose has among the
    # matches (on this pair, IR 0.8 %, a wrong pose has more, and FPFH + RANSAC fails too)
    T = pair.transform
    true_support = int((np.linalg.norm(b.source_points @ T[:3, :3].T + T[:3, 3] - b.target_points, axis=1)
                        < 0.1).sum())
    assert b.num_inliers >= b.info["consensus_size"] >= true_support > 10
