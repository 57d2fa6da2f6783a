"""Pose estimators recover a known pose (RANSAC/LGR with 80 % outliers, SVD clean)."""

import numpy as np
import pytest

from riga.errors import InputError
from riga.geometry.se3 import make_transform, random_rotation, rotation_angle
from riga.registration.estimators import estimate_local_to_global, estimate_ransac, estimate_svd


def _problem(seed=0, n_in=200, n_out=800):
    rng = np.random.default_rng(seed)
    T = make_transform(random_rotation(rng), rng.uniform(-2, 2, 3))
    src_in = rng.uniform(-1.5, 1.5, (n_in, 3))
    tgt_in = src_in @ T[:3, :3].T + T[:3, 3]
    src_out = rng.uniform(-1.5, 1.5, (n_out, 3))
    tgt_out = rng.uniform(-1.5, 1.5, (n_out, 3)) + T[:3, 3]
    return T, src_in, tgt_in, src_out, tgt_out, rng


def _errors(T, E):
    D = np.linalg.inv(T) @ E
    return rotation_angle(D[:3, :3]), np.linalg.norm(T[:3, 3] - E[:3, 3])


def test_ransac_80_percent_outliers():
    T, si, ti, so, to, rng = _problem(0)
    src, tgt = np.vstack([si, so]), np.vstack([ti, to])
    perm = rng.permutation(len(src))
    est = estimate_ransac(src[perm], tgt[perm], distance_threshold=0.05, max_iterations=50000, confidence=0.999)
    r, t = _errors(T, est.transformation)
    assert r < 1e-3 and t < 1e-3
    assert est.num_inliers >= 200


def test_lgr_80_percent_outliers():
    T, si, ti, so, to, rng = _problem(1)
    # 10 correct node pairs of 20 matches each, 40 wrong node pairs of 20 random matches
    src, tgt = np.vstack([si, so]), np.vstack([ti, to])
    groups = np.repeat(np.arange(50), 20)
    perm = rng.permutation(len(src))
    est = estimate_local_to_global(src[perm], tgt[perm], groups[perm], inlier_threshold=0.1)
    r, t = _errors(T, est.transformation)
    assert r < 1e-3 and t < 1e-3
    # and when the correct node pairs also hold 30 % outliers
    mixed_src, mixed_tgt = si.copy(), ti.copy()
    bad = rng.random(len(si)) < 0.3
    mixed_tgt[bad] = rng.uniform(-1.5, 1.5, (bad.sum(), 3))
    est = estimate_local_to_global(np.vstack([mixed_src, so]), np.vstack([mixed_tgt, to]), groups)
    r, t = _errors(T, est.transformation)
    assert r < 1e-3 and t < 1e-3


def test_svd_clean():
    T, si, ti, *_ = _problem(2)
    est = estimate_svd(si, ti)
    r, t = _errors(T, est.transformation)
    assert r < 1e-9 and t < 1e-9
    assert np.isclose(np.linalg.det(est.transformation[:3, :3]), 1.0)


def test_estimators_refuse_bad_input():
    with pytest.raises(InputError):
        estimate_svd(np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(InputError):
        estimate_ransac(np.zeros((5, 3)), np.zeros((4, 3)))


def _wavy_room(seed=0):
    """An egg-crate floor (structure at 0.5 m wavelength) and a wall, with normals."""
    from riga.geometry.normals import estimate_normals

    rng = np.random.default_rng(seed)
    xy = rng.uniform(-1, 1, (6000, 2))
    floor = np.c_[xy, 0.08 * np.sin(2 * np.pi * xy[:, 0] / 0.5) * np.cos(2 * np.pi * xy[:, 1] / 0.7)]
    w = rng.uniform(-1, 1, (3000, 2))
    pts = np.vstack([floor, np.c_[w[:, 0], np.ones(3000), 0.5 * w[:, 1] + 0.5]])
    return pts, estimate_normals(pts, k=20, radius=0.1)


def test_refine_icp_coarse_to_fine_widens_the_basin():
    from scipy.spatial.transform import Rotation

    from riga.registration.estimators import refine_icp

    tgt, nrm = _wavy_room()
    T = make_transform(Rotation.from_euler("z", 12, degrees=True).as_matrix(), np.array([0.25, -0.2, 0.06]))
    src = (tgt - T[:3, 3]) @ T[:3, :3]  # T maps src onto tgt; start 0.33 m and 12 degrees off
    narrow = refine_icp(src, tgt, nrm, np.eye(4), [0.05])
    _, t_narrow = _errors(T, narrow)
    assert t_narrow > 0.1  # one 5 cm pass stalls far from the answer
    wide = refine_icp(src, tgt, nrm, np.eye(4), [0.2, 0.1, 0.05])
    r, t = _errors(T, wide)
    assert r < 1e-4 and t < 1e-4
    with pytest.raises(InputError, match="positive"):
        refine_icp(src, tgt, nrm, np.eye(4), [])
    with pytest.raises(InputError, match="positive"):
        refine_icp(src, tgt, nrm, np.eye(4), [0.1, -0.05])


def test_refine_icp_coarse_passes_on_fewer_points_reach_the_same_pose():
    """estimator.icp.coarse_points: the wide passes on 1500 of the 9000 source points, the last
    on all of them, end where all-point ICP ends (within 0.01° and 1 mm)."""
    from scipy.spatial.transform import Rotation

    from riga.registration.estimators import refine_icp

    tgt, nrm = _wavy_room()
    T = make_transform(Rotation.from_euler("z", 12, degrees=True).as_matrix(), np.array([0.25, -0.2, 0.06]))
    src = (tgt - T[:3, 3]) @ T[:3, :3]
    full = refine_icp(src, tgt, nrm, np.eye(4), [0.2, 0.1, 0.05])
    sub = refine_icp(src, tgt, nrm, np.eye(4), [0.2, 0.1, 0.05], coarse_points=1500)
    r, t = _errors(full, sub)
    assert r < np.radians(0.01) and t < 1e-3, (r, t)
    r, t = _errors(T, sub)
    assert r < 1e-4 and t < 1e-4


def test_icp_schedule_from_the_config():
    from riga.config import RigaConfig
    from riga.pipeline import Registrator

    cfg = RigaConfig.preset("indoor").replace(estimator={"icp": {"scales": [4, 2, 1]}})
    reg = Registrator(cfg, weights=None)
    assert np.allclose(reg.icp_thresholds, [0.2, 0.1, 0.05])  # 2 x 2.5 cm voxel, coarse to fine
    for bad in ([], [1, -2], "4,2,1"):
        with pytest.raises(InputError, match="icp.scales"):
            RigaConfig.preset("indoor").replace(estimator={"icp": {"scales": bad}}).validate()


def test_local_hypotheses_ranked_by_inliers():
    from riga.registration.estimators import local_hypotheses

    T, si, ti, so, to, rng = _problem(3)
    # 10 correct node pairs of 20 matches each, 40 wrong ones: the best poses are the correct ones
    src, tgt = np.vstack([si, so]), np.vstack([ti, to])
    groups = np.repeat(np.arange(50), 20)
    hyps = local_hypotheses(src, tgt, groups, inlier_threshold=0.1, top=3)
    assert len(hyps) == 3
    for H in hyps:
        r, t = _errors(T, H)
        assert r < 1e-6 and t < 1e-6
    assert local_hypotheses(src, tgt, groups, top=100).__len__() == 50
    assert local_hypotheses(src, tgt, np.arange(len(src)), top=5) == []  # one match per node pair
    with pytest.raises(InputError, match="groups"):
        local_hypotheses(src, tgt, groups[:-1])


def test_select_refined_keeps_the_candidate_that_refines_best():
    from scipy.spatial.transform import Rotation

    from riga.geometry.overlap import correspondence_inliers
    from riga.registration.estimators import refine_icp, select_refined

    tgt, nrm = _wavy_room(1)
    T = make_transform(Rotation.from_euler("z", 12, degrees=True).as_matrix(), np.array([0.25, -0.2, 0.06]))
    src = (tgt - T[:3, 3]) @ T[:3, :3]
    # correspondences: 40 right ones, and 15 wrong ones that agree with a wrong pose W
    rng = np.random.default_rng(0)
    W = make_transform(Rotation.from_euler("x", 90, degrees=True).as_matrix(), np.array([1.0, 0.0, 0.0]))
    i, j = rng.choice(len(src), 40, replace=False), rng.choice(len(src), 15, replace=False)
    cs = np.vstack([src[i], src[j]])
    ct = np.vstack([tgt[i], src[j] @ W[:3, :3].T + W[:3, 3]])
    rough = np.eye(4)  # 12 degrees and 0.33 m from T: no correspondence within 10 cm
    assert correspondence_inliers(W, cs, ct, 0.1).sum() == 15 > correspondence_inliers(rough, cs, ct, 0.1).sum()
    refine = lambda P: refine_icp(src, tgt, nrm, P, [0.2, 0.1, 0.05])  # noqa: E731
    best, k = select_refined([W, rough], refine, cs, ct, 0.1)
    assert k == 1  # ICP pulls the rough pose onto T, where it has all 40 right matches
    r, t = _errors(T, best)
    assert r < 1e-4 and t < 1e-4
    assert correspondence_inliers(best, cs, ct, 0.1).sum() == 40
    with pytest.raises(InputError, match="candidate"):
        select_refined([], refine, cs, ct, 0.1)


def test_icp_hypotheses_config():
    from riga.config import RigaConfig

    # indoor: sc2 + ICP on its pose alone; outdoor: RANSAC + ICP on its pose alone (its verification
    # scores the node-pair poses); node-pair ICP candidates are an option
    indoor, outdoor = RigaConfig.preset("indoor").estimator, RigaConfig.preset("outdoor").estimator
    assert (indoor.method, indoor.icp.hypotheses) == ("sc2", 0)
    assert (outdoor.method, outdoor.icp.hypotheses) == ("ransac", 0)
    assert RigaConfig.preset("outdoor").replace(estimator={"icp": {"hypotheses": 5}}).estimator.icp.hypotheses == 5
    for bad in (-1, 2.5):
        with pytest.raises(InputError, match="icp.hypotheses"):
            RigaConfig.preset("indoor").replace(estimator={"icp": {"hypotheses": bad}}).validate()


# ------------------------------------------------------------------ estimator objects


def test_estimators_are_built_from_the_config_by_name():
    from riga.config import RigaConfig
    from riga.registration.estimators import ESTIMATORS, Icp, Lgr, Ransac, Refined, Svd, build_estimator

    cfg = RigaConfig.preset("indoor").replace(estimator={"method": "ransac"})
    assert {"ransac", "lgr", "svd"} <= set(ESTIMATORS)
    est = build_estimator(cfg)  # the indoor preset's ICP after RANSAC
    assert isinstance(est, Refined) and est.name == "ransac+icp"
    assert isinstance(est.first, Ransac) and est.first.distance_threshold == cfg.estimator.inlier_threshold
    assert isinstance(est.then, Icp) and est.then.thresholds == tuple(cfg.estimator.icp_thresholds(0.025))
    lgr = build_estimator(cfg, "lgr", icp=False)
    assert isinstance(lgr, Lgr) and lgr.inlier_threshold == cfg.estimator.lgr.inlier_threshold
    assert isinstance(build_estimator(cfg, "svd", icp=False), Svd)
    with pytest.raises(InputError, match="unknown estimator 'sac'; choose lgr, ransac"):
        build_estimator(cfg, "sac")
    with pytest.raises(InputError, match="unknown estimator"):
        from riga.pipeline import Registrator

        Registrator(cfg.replace(estimator={"method": "sac"}), weights=None)


def test_estimator_objects_recover_the_pose_and_refuse_what_they_cannot_use():
    from riga.registration.estimators import Icp, Lgr, PoseProblem, Ransac, Refined, Svd

    T, si, ti, so, to, rng = _problem(4)
    src, tgt = np.vstack([si, so]), np.vstack([ti, to])
    groups = np.repeat(np.arange(50), 20)
    problem = PoseProblem(src, tgt, np.ones(len(src)), groups)
    for est in (Ransac(0.05), Lgr(0.1)):
        pose = est(problem)
        r, t = _errors(T, pose.transformation)
        assert r < 1e-3 and t < 1e-3 and pose.inliers[:200].all(), est.name
        assert pose.stages["estimation_s"] >= 0
    r, _ = _errors(T, Svd()(PoseProblem(si, ti)).transformation)
    assert r < 1e-9
    with pytest.warns(UserWarning, match="only 2 correspondences"):
        few = Ransac()(PoseProblem(si[:2], ti[:2]))
    assert np.array_equal(few.transformation, np.eye(4)) and not few.inliers.any()
    with pytest.raises(InputError, match="prepared clouds"):
        Refined(Svd(), Icp())(PoseProblem(si, ti))


def test_icp_keep_support_keeps_the_pose_the_correspondences_back():
    """estimator.icp.keep_support: the clouds overlap under a pose 8 cm from the one all 300
    correspondences agree on, inside ICP's basin. Plain ICP moves to the clouds' pose and loses
    every correspondence inlier (5 cm); with keep_support the correspondences' pose stands."""
    from riga.config import RigaConfig
    from riga.registration.estimators import Icp, PoseProblem

    tgt, nrm = _wavy_room()
    B = make_transform(np.eye(3), np.array([0.08, 0.0, 0.0]))  # the clouds' own overlap
    src = tgt - B[:3, 3]
    rng = np.random.default_rng(5)
    rows = rng.choice(len(src), 300, replace=False)
    problem = PoseProblem(src[rows], src[rows].copy(), source_points=src, target_points=tgt, target_normals=nrm)
    plain = Icp(thresholds=(0.2, 0.1, 0.05), inlier_threshold=0.05)(problem, np.eye(4))
    r, t = _errors(B, plain.transformation)
    assert r < 1e-3 and t < 1e-3 and plain.inliers.sum() == 0  # ICP slid to the clouds' pose
    kept = Icp(thresholds=(0.2, 0.1, 0.05), inlier_threshold=0.05, keep_support=True)(problem, np.eye(4))
    assert np.allclose(kept.transformation, np.eye(4)) and kept.inliers.sum() == 300
    # where ICP keeps or gains support, keep_support changes nothing
    agree = PoseProblem(src[rows], tgt[rows], source_points=src, target_points=tgt, target_normals=nrm)
    a = Icp(thresholds=(0.2, 0.1, 0.05), inlier_threshold=0.05, keep_support=True)(agree, np.eye(4))
    b = Icp(thresholds=(0.2, 0.1, 0.05), inlier_threshold=0.05)(agree, np.eye(4))
    assert np.allclose(a.transformation, b.transformation) and a.inliers.sum() == 300
    cfg = RigaConfig.preset("indoor").replace(estimator={"icp": {"keep_support": True}}).validate()
    assert Icp.from_config(cfg).keep_support
    with pytest.raises(InputError, match="icp.keep_support"):
        RigaConfig.preset("indoor").replace(estimator={"icp": {"keep_support": "yes"}}).validate()


def test_the_configs_estimator_names_are_the_registrys():
    """riga.config checks estimator.method against ESTIMATOR_NAMES without importing the estimators
    (the config sits below them); the two lists must name the same estimators."""
    from riga.config import ESTIMATOR_NAMES
    from riga.registration.estimators import ESTIMATORS

    assert tuple(sorted(ESTIMATORS)) == ESTIMATOR_NAMES
