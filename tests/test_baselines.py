"""The FPFH baselines: FPFH + RANSAC reports IR/FMR on its feature matches, not on RANSAC's inliers;
FPFH + SC² runs the SC² consensus on those same matches."""

import numpy as np
import pytest

from riga.data import synthetic as S
from riga.evaluation.baselines import fpfh_correspondences, fpfh_ransac

pytestmark = pytest.mark.slow  # each test registers a virtual pair with FPFH (5-25 s on a loaded 2-core machine)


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


def test_fpfh_methods_of_a_benchmark_share_one_feature_computation(monkeypatch):
    """FPFH + RANSAC, its ICP variant and FPFH + SC² compute a pair's features and matches once;
    FPFH + SC² gives the pose and matches it gives alone, and each method reports the seconds
    the shared features took (SC² adding the matching's)."""
    from riga.evaluation import baselines
    from riga.evaluation.baselines import fpfh_sc2
    from riga.evaluation.methods import build_methods

    pair = S.make_indoor_pair(11, overlap_range=(0.3, 1.0), n_views=4, max_points=6000)
    alone = fpfh_sc2(pair.source, pair.target, 0.025, seed=0)
    calls = []
    real = baselines.fpfh_matches

    def counted(*a, **k):
        calls.append(a[0])
        return real(*a, **k)

    monkeypatch.setattr(baselines, "fpfh_matches", counted)
    methods = build_methods(["fpfh-ransac", "fpfh-ransac-icp", "fpfh-sc2"], None, 0.025, 0)
    out = {m.name: m.run(pair) for m in methods}
    assert len(calls) == 1
    sc2 = out["fpfh-sc2"]
    np.testing.assert_array_equal(sc2.transformation, alone.transformation)
    np.testing.assert_array_equal(sc2.source_points, alone.source_points)
    np.testing.assert_array_equal(out["fpfh-ransac"].source_points, sc2.source_points)
    assert out["fpfh-ransac"].description_s == out["fpfh-ransac-icp"].description_s > 0
    assert sc2.description_s > out["fpfh-ransac"].description_s
    # a second pair is computed anew, not served from the first one's cache
    other = S.make_indoor_pair(12, overlap_range=(0.3, 1.0), n_views=4, max_points=6000)
    methods[2].run(other)
    assert len(calls) == 2 and calls[1] is other.source


def test_the_runtime_warm_up_leaves_the_timed_run_its_own_work(monkeypatch):
    """`riga benchmark --suite runtime` warms every method up on the first pair; the timed run
    of that pair must compute the shared FPFH features again, not report the warm-up's."""
    from riga.evaluation import baselines
    from riga.evaluation.methods import build_methods
    from riga.evaluation.suites import warm_up

    pair = S.make_indoor_pair(11, overlap_range=(0.3, 1.0), n_views=4, max_points=6000)
    calls = []
    real = baselines.fpfh_matches
    monkeypatch.setattr(baselines, "fpfh_matches", lambda *a, **k: calls.append(a[0]) or real(*a, **k))
    methods = build_methods(["fpfh-sc2"], None, 0.025, 0)
    warm_up(methods, pair)
    methods[0].run(pair)
    assert len(calls) == 2
