"""Hypothesis verification (riga.registration.verify): candidates, scores, the choice."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from riga.errors import InputError
from riga.geometry.se3 import axis_angle_to_matrix, make_transform, random_rotation, rotation_angle, transform_points
from riga.registration.sc2 import sc2_consensus
from riga.registration.verify import (HypothesisVerifier, RangeImage, VerifyOptions, flip_candidates, free_space,
                                      normal_agreement, sc2_hypotheses, verify_hypotheses)


def _grid(nx: int, ny: int, step: float) -> np.ndarray:
    x, y = np.meshgrid(np.arange(nx) * step, np.arange(ny) * step, indexing="ij")
    return np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], 1)


def _correspondences(seed: int, n_in: int = 60, n_out: int = 140, decoy: int = 0):
    """n_in right correspondences under a random pose, n_out random ones, and ``decoy``
    consistent ones under a second pose; returns src, tgt, T, T_decoy."""
    rng = np.random.default_rng(seed)
    T = make_transform(random_rotation(rng), rng.uniform(-1, 1, 3))
    D = make_transform(random_rotation(rng), rng.uniform(-1, 1, 3))
    a = rng.uniform(-2, 2, (n_in, 3))
    b = rng.uniform(-2, 2, (decoy, 3))
    src = np.concatenate([a, b, rng.uniform(-2, 2, (n_out, 3))])
    tgt = np.concatenate([transform_points(T, a) + rng.normal(0, 0.005, a.shape), transform_points(D, b),
                          rng.uniform(-2, 2, (n_out, 3))])
    return src, tgt, T, D


@pytest.mark.parametrize("grouped", [False, True])
def test_sc2_hypotheses_first_is_sc2s_pose_and_the_rest_differ(grouped):
    src, tgt, T, D = _correspondences(0, decoy=25)
    groups = np.arange(len(src)) // 2 if grouped else None
    ref = sc2_consensus(src, tgt, inlier_threshold=0.05, groups=groups)
    hy = sc2_hypotheses(src, tgt, inlier_threshold=0.05, groups=groups, top=4)
    np.testing.assert_allclose(hy.transformations[0], ref.transformation, atol=1e-9)
    assert rotation_angle(hy.transformations[0][:3, :3].T @ T[:3, :3]) < 1.0
    # the decoy motion's 25 consistent correspondences make a distinct second hypothesis
    err_decoy = [np.degrees(rotation_angle(P[:3, :3].T @ D[:3, :3])) for P in hy.transformations[1:]]
    assert min(err_decoy) < 1.0
    # distinct: no two kept hypotheses put the source correspondences within the threshold
    for i in range(len(hy.transformations)):
        for j in range(i):
            d = np.linalg.norm(transform_points(hy.transformations[i], src) - transform_points(hy.transformations[j], src), axis=1)
            assert np.sqrt(np.mean(d * d)) >= 0.05
    assert hy.inliers[0] >= 55 and len(hy.seeds) == len(hy.transformations)


def test_flip_candidates_turn_half_way_about_the_principal_axes():
    rng = np.random.default_rng(1)
    pts = rng.normal(size=(500, 3)) * [3.0, 1.0, 0.3]  # axes x > y > z
    T = make_transform(random_rotation(rng), [1.0, 2.0, 3.0])
    flips = flip_candidates(T, pts)
    assert len(flips) == 3
    moved = transform_points(T, pts)
    for k, (F, axis) in enumerate(zip(flips, np.eye(3))):
        rel = F @ np.linalg.inv(T)  # the flip in the target frame
        assert np.degrees(rotation_angle(rel[:3, :3])) == pytest.approx(180.0, abs=1e-4)
        # about the k-th largest axis of the moved cloud, through its centroid
        a = T[:3, :3] @ axis
        assert abs(rel[:3, :3] @ a @ a) == pytest.approx(1.0, abs=1e-2)
        np.testing.assert_allclose(transform_points(rel, moved.mean(0)[None])[0], moved.mean(0), atol=1e-9)
    with pytest.raises(InputError):
        flip_candidates(np.eye(3), pts)


def test_range_image_knows_what_the_sensor_saw_through():
    wall = _grid(60, 60, 0.05) - [1.5, 1.5, -2.0]  # a 3 x 3 m wall 2 m in front (z = 2)
    view = RangeImage(wall, np.zeros(3))
    probe = np.array([[0.0, 0.0, 1.0], [0.2, 0.1, 2.0], [0.0, 0.0, 3.0], [0.0, 5.0, 1.0]])
    seen, front = view.in_front(probe, margin=0.1)
    assert seen.tolist() == [True, True, True, False]  # the last looks where nothing returned
    assert front.tolist() == [True, False, False, False]  # in front / on / behind the wall


def _box_scan(step: float = 0.1):
    """The inside of a 12 x 4 x 3 m hall seen from a sensor at (2, 2, 1.5), 1 m from one
    end, walls only where the sensor sees them (all of them: it is inside); outward normals
    toward the inside."""
    pts, nrm = [], []
    L, W, H = 12.0, 4.0, 3.0
    for axis, size in ((0, L), (1, W), (2, H)):
        others = [a for a in range(3) if a != axis]
        dims = {0: L, 1: W, 2: H}
        u = np.arange(0, dims[others[0]], step)
        v = np.arange(0, dims[others[1]], step)
        uu, vv = np.meshgrid(u, v, indexing="ij")
        for side in (0.0, size):
            p = np.zeros((uu.size, 3))
            p[:, others[0]], p[:, others[1]], p[:, axis] = uu.ravel(), vv.ravel(), side
            n = np.zeros_like(p)
            n[:, axis] = 1.0 if side == 0 else -1.0
            pts.append(p)
            nrm.append(n)
    return np.concatenate(pts), np.concatenate(nrm), np.array([1.0, 2.0, 1.5])


def test_free_space_tells_a_slide_along_a_hall_from_the_truth():
    pts, nrm, sensor = _box_scan()
    # the target sees only the first 8 m of the hall: the source sees the whole of it
    keep = pts[:, 0] <= 8.0
    view_t, view_s = RangeImage(pts[keep], sensor), RangeImage(pts, sensor)
    slide = make_transform(np.eye(3), [-3.0, 0.0, 0.0])
    true = free_space(np.eye(3 + 1), pts, view_t, pts[keep], view_s, margin=0.3)
    slid = free_space(slide, pts, view_t, pts[keep], view_s, margin=0.3)
    # the truth puts nothing in seen-through space; the slide puts the target's end wall (6 %
    # of the hall's surface, half of it in the source's view) in front of the source's far wall
    assert true == 0.0 and slid > 0.02


def test_verification_keeps_the_truth_over_a_slide_along_the_hall():
    pts, nrm, sensor = _box_scan()
    keep = pts[:, 0] <= 8.0
    slide = make_transform(np.eye(3), [-3.0, 0.0, 0.0])
    v = verify_hypotheses([slide, np.eye(4)], pts, nrm, sensor, pts[keep], nrm[keep], sensor,
                          VerifyOptions(threshold=0.1))
    s_slide, s_true = v.scores
    assert v.index == 1 and np.allclose(v.transformation[:3, 3], 0.0, atol=0.05)
    assert s_true.free_space < 0.01 < 0.02 < s_slide.free_space
    assert s_true.score == pytest.approx(s_true.fitness - 2.0 * s_true.free_space)


def test_without_sensors_there_is_no_free_space_term():
    pts, nrm, sensor = _box_scan()
    keep = pts[:, 0] <= 8.0
    slide = make_transform(np.eye(3), [-3.0, 0.0, 0.0])
    opts = VerifyOptions(threshold=0.1, icp_scales=())
    seen = verify_hypotheses([slide], pts, nrm, sensor, pts[keep], nrm[keep], sensor, opts).scores[0]
    blind = verify_hypotheses([slide], pts, nrm, None, pts[keep], nrm[keep], sensor, opts).scores[0]
    assert seen.free_space > 0.02 and blind.free_space == 0.0
    assert blind.fitness == pytest.approx(seen.fitness) and blind.score == pytest.approx(blind.fitness)
    with pytest.raises(InputError):
        verify_hypotheses([slide], pts, nrm, [0.0, np.nan, 0.0], pts[keep], nrm[keep], sensor, opts)


def test_normal_agreement_of_a_one_sided_sheet_flipped():
    sheet = _grid(40, 40, 0.025) - [0.5, 0.5, 0.0]
    up = np.tile([0.0, 0.0, 1.0], (len(sheet), 1))
    flip = make_transform(axis_angle_to_matrix(np.array([1.0, 0, 0]), np.pi), np.zeros(3))
    fit_t, agree_t = normal_agreement(np.eye(4), sheet, up, sheet, up, 0.02)
    fit_f, agree_f = normal_agreement(flip, sheet, up, sheet, up, 0.02)
    assert fit_t == pytest.approx(1.0) and fit_f == pytest.approx(1.0, abs=0.03)  # the fitness cannot tell
    assert agree_t == pytest.approx(1.0) and agree_f == pytest.approx(0.0)


def test_verification_keeps_the_true_pose_over_the_flip_the_fitness_cannot_tell():
    # a sheet with a small bump, seen from above by both sensors; the flip about x puts the
    # sheet on itself with its normals reversed
    rng = np.random.default_rng(3)
    sheet = _grid(40, 40, 0.025) - [0.5, 0.5, 0.0]
    sheet[:, 2] = 0.02 * np.exp(-((sheet[:, 0] - 0.1) ** 2 + sheet[:, 1] ** 2) / 0.02)
    from riga.geometry.normals import estimate_normals

    n = estimate_normals(sheet, k=12)
    T = make_transform(random_rotation(rng), rng.uniform(-1, 1, 3))
    tgt, tn, ts = transform_points(T, sheet), n @ T[:3, :3].T, transform_points(T, np.array([[0, 0, 5.0]]))[0]
    wrong = flip_candidates(T, sheet)[1]  # 180° about the sheet's second in-plane axis
    opts = VerifyOptions(threshold=0.02, score="normals")
    v = verify_hypotheses([wrong, T], sheet, n, np.array([0, 0, 5.0]), tgt, tn, ts, opts)
    assert v.index == 1
    assert np.degrees(rotation_angle(v.transformation[:3, :3].T @ T[:3, :3])) < 1.0
    s_wrong, s_true = v.scores
    assert s_true.normal_agreement > 0.9 > 0.1 > s_wrong.normal_agreement
    # the verifier adds the flips of the first hypothesis itself
    v2 = HypothesisVerifier(opts)([wrong], sheet, n, np.array([0, 0, 5.0]), tgt, tn, ts)
    assert len(v2.scores) == 4 and np.degrees(rotation_angle(v2.transformation[:3, :3].T @ T[:3, :3])) < 1.0


def test_keep_margin_keeps_the_estimators_pose():
    sheet = _grid(20, 20, 0.05)
    up = np.tile([0.0, 0.0, 1.0], (len(sheet), 1))
    shifted = make_transform(np.eye(3), [0.01, 0.0, 0.0])
    cands = [shifted, np.eye(4)]
    opts = VerifyOptions(threshold=0.02, icp_scales=(), score="fitness")
    assert verify_hypotheses(cands, sheet, up, [0, 0, 1.0], sheet, up, [0, 0, 1.0], opts).index == 0  # a tie
    far = make_transform(np.eye(3), [0.025, 0.0, 0.0])  # no point within 0.02: fitness 0 against 1
    v = verify_hypotheses([far, np.eye(4)], sheet, up, [0, 0, 1.0], sheet, up, [0, 0, 1.0], opts)
    assert v.index == 1 and v.scores[0].fitness == 0.0
    kept = verify_hypotheses([far, np.eye(4)], sheet, up, [0, 0, 1.0], sheet, up, [0, 0, 1.0],
                             VerifyOptions(threshold=0.02, icp_scales=(), score="fitness", keep_margin=1.0))
    assert kept.index == 0 and np.array_equal(kept.transformation, far)


def test_bad_input_is_refused():
    pts = _grid(5, 5, 0.1)
    up = np.tile([0.0, 0.0, 1.0], (len(pts), 1))
    with pytest.raises(InputError):
        VerifyOptions(score="votes")
    with pytest.raises(InputError):
        VerifyOptions(threshold=0.0)
    with pytest.raises(InputError):
        verify_hypotheses([], pts, up, None, pts, up, None)
    with pytest.raises(InputError):
        verify_hypotheses([np.eye(3)], pts, up, None, pts, up, None)
    with pytest.raises(InputError):
        verify_hypotheses([np.eye(4)], pts, up[:3], None, pts, up, None)
    with pytest.raises(InputError):
        verify_hypotheses([np.eye(4)], pts * np.nan, up, None, pts, up, None)
    src, tgt, _, _ = _correspondences(2)
    for bad in (dict(top=0), dict(inlier_threshold=0.0), dict(groups=np.zeros(3))):
        with pytest.raises(InputError):
            sc2_hypotheses(src, tgt, **bad)


# ------------------------------------------------------------------ the policy in the pipeline


def _bunny_pair():
    import riga
    from riga.geometry.cloud import PointCloud
    from riga.paths import data_root

    path = data_root() / "objects" / "scanned-and-cad-models" / "stanford-bunny.obj"
    if not path.is_file():
        pytest.skip("no shared meshes")
    pts = riga.load_cloud(path).points
    pts = (pts - pts.mean(0)) / np.abs(pts - pts.mean(0)).max()
    rng = np.random.default_rng(3)
    T = make_transform(random_rotation(rng), rng.uniform(-0.5, 0.5, 3))
    src = PointCloud(pts[:2500])
    return src, PointCloud(transform_points(T, pts[800:3300])), T


def test_the_verified_policy_replaces_a_flipped_pose_by_the_truth():
    """The object preset's stage with its inner policy replaced by one that answers the true pose
    turned 180° about the cloud's long axis (what a near-symmetric shape gives SC²): the flips of
    that pose include the truth, and the clouds say so."""
    from riga.pipeline import Registrator
    from riga.registration.policies import Outcome, Verified
    from riga.registration.estimators import PoseEstimate

    src, tgt, T = _bunny_pair()
    reg = Registrator("object")
    stage, _ = reg.pose_stage()
    assert isinstance(stage.policy, Verified) and stage.policy.options.threshold == 0.03
    pair = reg.match_pair(src, tgt)
    sets = stage.sets(pair, lambda m: None)
    c = src.points.mean(0)
    axis = np.linalg.svd(src.points - c)[2][0]
    F = make_transform(axis_angle_to_matrix(axis, np.pi), c - axis_angle_to_matrix(axis, np.pi) @ c)

    class Flipped:
        name = "flipped"

        def __call__(self, pair, sets, say):
            return Outcome(PoseEstimate(T @ F, np.zeros(0, bool)), sets[0], {})

    out = dataclasses.replace(stage.policy, inner=Flipped())(pair, sets, lambda m: None)
    assert out.info["verification"]["replaced"] and out.info["verification"]["index"] > 0
    rre = np.degrees(np.arccos(np.clip((np.trace(out.pose.transformation[:3, :3].T @ T[:3, :3]) - 1) / 2, -1, 1)))
    assert rre < 3.0 and np.linalg.norm(out.pose.transformation[:3, 3] - T[:3, 3]) < 0.05
    assert "verify_s" in out.pose.stages


def test_verification_keeps_a_right_pose_and_is_switchable():
    from riga.config import RigaConfig
    from riga.pipeline import Registrator
    from riga.registration.policies import Verified

    src, tgt, T = _bunny_pair()
    on = Registrator("object").register(src, tgt)
    assert on.info["verification"]["index"] == 0  # the estimator's pose was right and stays
    assert np.abs(on.transformation - T).max() < 0.05
    off = Registrator(RigaConfig.preset("object").replace(policies={"verify": {"enabled": False}}))
    assert not isinstance(off.pose_stage()[0].policy, Verified)
    assert "verification" not in off.register(src, tgt).info
    with pytest.raises(InputError, match="policies.verify.score"):
        RigaConfig.preset("object").replace(policies={"verify": {"score": "votes"}})


def test_a_pose_with_enough_support_is_kept_unverified_under_below():
    """``policies.verify.below``: verification runs only where the estimator's pose has fewer inlier
    correspondences than that; a pose with more stands as the estimator gave it."""
    from riga.config import RigaConfig
    from riga.model.weights import shipped_weights
    from riga.pipeline import Registrator

    src, tgt, T = _bunny_pair()
    weights = shipped_weights("object")
    on = Registrator(RigaConfig.preset("object"), weights=weights).register(src, tgt)
    inliers = on.info["verification"]
    assert inliers["candidates"] > 1 and "skipped_inliers" not in inliers
    cfg = RigaConfig.preset("object")
    low = Registrator(cfg.replace(policies={"verify": {"below": 3}}), weights=weights).register(src, tgt)
    v = low.info["verification"]
    assert v["candidates"] == 0 and not v["replaced"] and v["skipped_inliers"] >= 3
    assert "verify_s" not in low.timings.stages
    assert np.abs(low.transformation - T).max() < 0.05
    high = Registrator(cfg.replace(policies={"verify": {"below": 10**6}}), weights=weights).register(src, tgt)
    assert high.info["verification"]["candidates"] > 1
    with pytest.raises(InputError, match="policies.verify.below must be an integer >= 0"):
        cfg.replace(policies={"verify": {"below": -1}})


def test_the_verifiers_fitness_is_open3ds():
    """The verifier scores fitness and inlier RMSE from one KD-tree of the target built once;
    they equal Open3D's ``evaluate_registration`` (which builds one per call)."""
    import open3d as o3d
    from scipy.spatial import cKDTree

    from riga.registration.verify import _Icp

    rng = np.random.default_rng(4)
    tgt = rng.uniform(-1, 1, (3000, 3))
    src = transform_points(np.linalg.inv(make_transform(random_rotation(rng), [0.1, 0, 0])), tgt[:1500])
    src = src + rng.normal(0, 0.01, src.shape)
    icp = _Icp(src, tgt, np.tile([0.0, 0.0, 1.0], (len(tgt), 1)), cKDTree(tgt))
    s = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(src))
    t = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(tgt))
    for T in (np.eye(4), make_transform(random_rotation(rng), [0.2, 0.1, 0.0])):
        e = o3d.pipelines.registration.evaluate_registration(s, t, 0.05, T)
        fit, rmse = icp.evaluate(T, 0.05)
        assert 0.05 < fit < 1.0
        assert fit == pytest.approx(e.fitness, abs=1e-12) and rmse == pytest.approx(e.inlier_rmse, rel=1e-9)


def test_range_image_from_the_preparations_spacing_is_the_same_image():
    """The normals' neighbour query gives each point's nearest-neighbour distance on the way
    (``PreparedCloud.spacing``); a range image built from it is the one it builds itself."""
    from riga.config import RigaConfig
    from riga.geometry.cloud import PointCloud
    from riga.model.frame import preprocess

    pts, _, sensor = _box_scan(0.07)
    rng = np.random.default_rng(5)
    prep = preprocess(PointCloud(pts + rng.normal(0, 0.01, pts.shape), sensor=sensor), RigaConfig.preset("indoor").sampling)
    from scipy.spatial import cKDTree

    assert np.array_equal(prep.spacing, cKDTree(prep.points).query(prep.points, k=2)[0][:, 1])
    own, given = RangeImage(prep.points, sensor), RangeImage(prep.points, sensor, nn_distance=prep.spacing)
    assert own.pixel == given.pixel and np.array_equal(own.keys, given.keys) and np.array_equal(own.ranges, given.ranges)
    wrong = RangeImage(prep.points, sensor, nn_distance=2 * prep.spacing)  # it is used: a wider pixel
    assert wrong.pixel == pytest.approx(2 * own.pixel)
    with pytest.raises(InputError, match="nn_distance"):
        RangeImage(prep.points, sensor, nn_distance=prep.spacing[:-1])
    # a point at the sensor leaves the image, and the distances are then found again
    at = np.vstack([prep.points, sensor])
    assert RangeImage(at, sensor, nn_distance=np.append(prep.spacing, 0.0)).pixel == own.pixel


def test_the_candidates_icp_in_two_threads_scores_as_in_one():
    """The verifier's short ICPs run two at a time where torch may use two threads; every
    score is the same as one at a time (to rounding: Open3D's threads sum in their own order)."""
    import torch

    pts, nrm, sensor = _box_scan()
    keep = pts[:, 0] <= 8.0
    rng = np.random.default_rng(2)
    cands = [np.eye(4), make_transform(np.eye(3), [-3.0, 0.0, 0.0]), make_transform(np.eye(3), [-1.2, 0.3, 0.0]),
             make_transform(axis_angle_to_matrix(np.array([0.0, 0.0, 1.0]), 0.6), [0.5, -0.5, 0.0])] + [
        make_transform(axis_angle_to_matrix(rng.normal(size=3), 0.05), rng.normal(0, 0.1, 3)) for _ in range(3)]
    before = torch.get_num_threads()
    try:
        out = {}
        for t in (1, 2):
            torch.set_num_threads(t)
            v = verify_hypotheses(cands, pts, nrm, sensor, pts[keep], nrm[keep], sensor, VerifyOptions(threshold=0.1))
            out[t] = v
    finally:
        torch.set_num_threads(before)
    a, b = out[1], out[2]
    assert a.index == b.index == 0
    assert len({tuple(np.round(s.transformation, 4).ravel()) for s in a.scores}) > 1  # the slide stays a slide
    for x, y in zip(a.scores, b.scores):
        assert x.index == y.index and np.abs(x.transformation - y.transformation).max() < 1e-9
        assert (x.fitness, x.free_space) == (y.fitness, y.free_space)
        assert x.rmse == pytest.approx(y.rmse, abs=1e-12) and x.score == pytest.approx(y.score, abs=1e-12)


def test_the_coarse_icp_may_pull_toward_fewer_target_points():
    """policies.verify.coarse_target_points: every ICP radius but the last uses that many evenly
    spaced target points; the last, and the scores, use all. Off (0) or at least the target's
    size, nothing changes; a sparse coarse target still keeps the truth over the slide."""
    from riga.registration import verify as V

    pts, nrm, sensor = _box_scan()
    keep = pts[:, 0] <= 8.0
    slide = make_transform(np.eye(3), [-3.0, 0.0, 0.0])
    off = make_transform(axis_angle_to_matrix(np.array([0.0, 0.0, 1.0]), 0.03), [0.15, -0.1, 0.05])
    sizes = []
    step = V._Icp.step

    def spy(self, T, radius, iterations):
        sizes.append((round(radius, 6), len(self.t.points)))
        return step(self, T, radius, iterations)

    V._Icp.step = spy
    try:
        runs = {n: verify_hypotheses([off, slide], pts, nrm, sensor, pts[keep], nrm[keep], sensor,
                                     VerifyOptions(threshold=0.1, icp_scales=(4.0, 1.0), coarse_target_points=n))
                for n in (0, int(keep.sum()), 500)}
    finally:
        V._Icp.step = step
    n_tgt = int(keep.sum())
    assert set(sizes) == {(0.4, n_tgt), (0.1, n_tgt), (0.4, 500)}  # the 0.1 (last) radius always all
    same = runs[0].scores, runs[n_tgt].scores
    assert all(np.abs(a.transformation - b.transformation).max() < 1e-9 for a, b in zip(*same))  # to rounding
    sparse = runs[500]
    assert sparse.index == 0 and np.abs(sparse.scores[0].transformation - np.eye(4)).max() < 0.02  # ICP reached the truth
    assert sparse.scores[1].free_space > 0.02  # the slide stays a slide
    with pytest.raises(InputError, match="coarse_target_points"):
        VerifyOptions(coarse_target_points=-1)
