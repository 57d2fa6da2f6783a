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


def test_fpfh_sc2_registers_on_the_most_distinctive_feature_matches():
    from riga.evaluation.baselines import SC2_MATCHES, fpfh_matches, fpfh_sc2
    from riga.geometry.fpfh import most_distinctive

    pair = S.make_indoor_pair(11, overlap_range=(0.3, 1.0), n_views=4, resolution_scale=0.5)
    b = fpfh_sc2(pair.source, pair.target, 0.025, seed=0)
    m = fpfh_matches(pair.source, pair.target, 0.025)
    assert len(m.source_rows) > SC2_MATCHES == b.num_correspondences == 2500  # 3311 mutual matches here
    si, ti, ratio = most_distinctive(m.source_rows, m.target_rows, m.ratio, SC2_MATCHES)
    np.testing.assert_array_equal(b.source_points, pair.source.points[m.source.rows[si]])
    np.testing.assert_array_equal(b.target_points, pair.target.points[m.target.rows[ti]])
    assert ratio.min() >= np.sort(m.ratio)[-SC2_MATCHES]  # no match left out is more distinctive
    # a consensus maximiser: its pose has more support than the true pose among the matches (on
    # this pair a wrong pose has 38 inliers against the truth's 17, and FPFH + RANSAC fails too;
    # the final refinement may drop one of the winning hypothesis's 39)
    T = pair.transform
    true_support = int((np.linalg.norm(b.source_points @ T[:3, :3].T + T[:3, 3] - b.target_points, axis=1)
                        < 0.1).sum())
    assert b.info["consensus_size"] >= b.num_inliers > true_support > 10
    every = fpfh_sc2(pair.source, pair.target, 0.025, seed=0, max_matches=None, features=m)
    assert every.num_correspondences == len(m.source_rows)


def test_a_cloud_already_sampled_at_the_voxel_keeps_every_point():
    """A 2.5 cm fragment moved by a rotation is not sampled again (a new grid would drop about a
    third of it); a denser cloud is; ``resample="always"`` samples every cloud."""
    import pytest

    from riga.errors import InputError
    from riga.evaluation.baselines import baseline_rows
    from riga.geometry.sampling import voxel_downsample
    from riga.geometry.se3 import make_transform, random_rotation, transform_points

    rng = np.random.default_rng(3)
    dense = np.c_[rng.uniform(0, 2, 40000), rng.uniform(0, 2, 40000), np.zeros(40000)]  # 5 mm apart
    dense = np.r_[dense, np.c_[np.zeros(20000), rng.uniform(0, 2, 20000), rng.uniform(0, 1, 20000)]]
    sampled = dense[voxel_downsample(dense, 0.025)]
    moved = transform_points(make_transform(random_rotation(rng), [0.3, -0.2, 0.1]), sampled)
    again = voxel_downsample(moved, 0.025)
    assert 0.5 * len(moved) < len(again) < 0.9 * len(moved)  # a new grid cuts the old cells
    np.testing.assert_array_equal(baseline_rows(moved, 0.025), np.arange(len(moved)))
    np.testing.assert_array_equal(baseline_rows(moved, 0.025, "always"), again)
    np.testing.assert_array_equal(baseline_rows(dense, 0.025), voxel_downsample(dense, 0.025))
    assert len(baseline_rows(dense, 0.025)) < 0.2 * len(dense)
    with pytest.raises(InputError, match="resample must be one of"):
        baseline_rows(moved, 0.025, "never")


def test_the_pipeline_keeps_an_already_sampled_cloud_whole_under_the_auto_rule():
    """``sampling.resample: auto`` (riga.geometry.sampling.grid_rows) in the pipeline's preprocessing:
    a moved 2.5 cm cloud keeps every point, a dense one is sampled as under ``always``; any other
    value is refused by the config check."""
    import pytest

    from riga.config import RigaConfig
    from riga.errors import InputError
    from riga.geometry.cloud import PointCloud
    from riga.geometry.sampling import voxel_downsample
    from riga.geometry.se3 import make_transform, random_rotation, transform_points
    from riga.model.frame import preprocess

    rng = np.random.default_rng(5)
    dense = np.c_[rng.uniform(0, 2, 40000), rng.uniform(0, 2, 40000), rng.normal(0, 0.002, 40000)]
    moved = transform_points(make_transform(random_rotation(rng), [0.1, 0.2, 0.3]), dense[voxel_downsample(dense, 0.025)])
    auto = RigaConfig.preset("indoor").replace(sampling={"resample": "auto"}).sampling
    always = RigaConfig.preset("indoor").sampling
    assert always.resample == "always"
    np.testing.assert_array_equal(preprocess(PointCloud(moved), auto).rows, np.arange(len(moved)))
    assert len(preprocess(PointCloud(moved), always).rows) < 0.9 * len(moved)
    np.testing.assert_array_equal(preprocess(PointCloud(dense), auto).rows, preprocess(PointCloud(dense), always).rows)
    with pytest.raises(InputError, match="sampling.resample must be one of always, auto"):
        RigaConfig.preset("indoor").replace(sampling={"resample": "never"}).validate()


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
    # SC² runs on the most distinctive of the matches RANSAC starts from
    ransac = {tuple(x) for x in np.c_[out["fpfh-ransac"].source_points, out["fpfh-ransac"].target_points]}
    assert {tuple(x) for x in np.c_[sc2.source_points, sc2.target_points]} <= ransac
    assert len(sc2.source_points) == min(2500, len(ransac))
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
