"""A second pose from FPFH's own matches (``policies.second_pose.enabled``): the supports, the rule that
keeps one of the two poses, the trigger ``policies.second_pose.below`` and the settings' checks.

Tolerances: on a scan against a moved copy of itself, poses within 1 cm / 0.01 of the truth
(the shipped weights and FPFH both register it; tests/test_fusion.py asks the same); the
supports are exact counts.
"""

from __future__ import annotations

import numpy as np
import pytest

from riga.errors import InputError
from riga.geometry.se3 import make_transform, random_rotation, transform_points
from riga.config import RigaConfig
from riga.model.weights import shipped_weights
from riga.registration.arbiter import FpfhSupport, fpfh_choice, fpfh_support, normal_fitness
from riga.registration.estimators import PoseEstimate, PoseProblem
from riga.registration.policies import CorrespondenceSet, Outcome, SecondPose, second_pose_estimator
from riga.pipeline import Registrator


def _second_pose_of_identity(reg, matched, res):
    """The indoor stage's SecondPose policy run as if RIGA's pose were the identity, on RIGA's
    own correspondences of ``res`` -> (second (pose, set) or None, record)."""
    stage, _ = reg.pose_stage()
    policy = stage.policy
    assert isinstance(policy, SecondPose)
    sp, tp = res.prepared
    prob = PoseProblem(res.source_points, res.target_points, res.confidence, res.node_pair,
                       sp.points, tp.points, tp.normals)  # RIGA's correspondences
    out = Outcome(PoseEstimate(np.eye(4), None), CorrespondenceSet(prob, res.correspondences, 0), {})
    second, info, _ = policy._second(matched, out, lambda msg: None)
    return second, info


def test_fpfh_support_counts_each_pose_on_each_set():
    rng = np.random.default_rng(0)
    T = make_transform(random_rotation(rng), rng.uniform(-1, 1, 3))
    a = rng.uniform(-2, 2, (40, 3))
    riga = (a, transform_points(T, a))                    # all 40 right under T
    b = rng.uniform(-2, 2, (25, 3))
    fpfh = (b, np.concatenate([transform_points(T, b[:10]), b[10:]]))  # 10 right under T, 15 under I
    s = fpfh_support(T, np.eye(4), riga, fpfh, 0.05)
    assert s == FpfhSupport(riga_on_riga=40, riga_on_fpfh=10, fpfh_on_riga=0, fpfh_on_fpfh=15,
                            num_riga=40, num_fpfh=25)


def test_fpfh_choice_keeps_rigas_pose_unless_the_fpfh_pose_has_more_inliers_over_both_sets():
    s = FpfhSupport(riga_on_riga=30, riga_on_fpfh=4, fpfh_on_riga=2, fpfh_on_fpfh=60, num_riga=500, num_fpfh=2000)
    assert fpfh_choice(s, agree=False)                               # 62 against 34
    assert not fpfh_choice(s, agree=True)                            # the same pose: RIGA's stays
    assert not fpfh_choice(s._replace(fpfh_on_fpfh=32), agree=False)  # a tie keeps RIGA's
    assert not fpfh_choice(s._replace(riga_on_fpfh=40), agree=False)  # FPFH's matches back RIGA's pose


def _two_planes(rng, n=4000):
    """(points, normals): a floor z = 0 (normal +z) and a wall x = 0 (normal +x), crossing, each 4 m wide."""
    floor = np.c_[rng.uniform(-2, 2, n), rng.uniform(0, 2, n), np.zeros(n)]
    wall = np.c_[np.zeros(n), rng.uniform(0, 2, n), rng.uniform(-2, 2, n)]
    normals = np.r_[np.tile([0.0, 0, 1], (n, 1)), np.tile([1.0, 0, 0], (n, 1))]
    return np.r_[floor, wall], normals


def test_normal_fitness_tells_a_surface_from_its_back():
    from riga.geometry.overlap import overlap_ratio

    rng = np.random.default_rng(1)
    pts, nrm = _two_planes(rng)
    tgt, tgt_n = _two_planes(rng)  # another sampling of the same planes
    # right: all but the points whose nearest target point lies across the planes' crossing line
    assert 0.95 < normal_fitness(np.eye(4), pts, nrm, tgt, tgt_n) < 1.0
    # a half turn about the y axis lays each plane on itself seen from behind: every point lies near
    # the target (plain fitness ~1), no normal agrees
    flip = make_transform(np.diag([-1.0, 1, -1]), [0.0, 0, 0])
    assert overlap_ratio(pts, tgt, flip, 0.05) > 0.95
    assert normal_fitness(flip, pts, nrm, tgt, tgt_n) == 0.0
    # target normals turned 90° (floor's to +x, wall's to +y): near, and none agrees but for wall points
    # whose nearest target point lies across the crossing line, on the floor
    assert normal_fitness(np.eye(4), pts, nrm, tgt, np.roll(tgt_n, 1, axis=1)) < 0.01
    far = make_transform(np.eye(3), [0.0, 0, 0.2])  # the floor lifted 20 cm: only the wall stays near
    assert 0.45 < normal_fitness(far, pts, nrm, tgt, tgt_n) < 0.55 < normal_fitness(far, pts, nrm, tgt, tgt_n, 0.25)
    assert normal_fitness(np.eye(4), pts[:0], nrm[:0], tgt, tgt_n) == 0.0


def test_the_normals_rule_keeps_rigas_pose_when_fpfhs_lays_surfaces_on_their_backs():
    """``policies.second_pose.choice: inliers+normals``: FPFH's pose needs more inliers over both
    sets, and at least half of RIGA's normal fitness; the inlier rule alone keeps FPFH's here (the
    supports of a tuning pair where that was wrong)."""
    s = FpfhSupport(riga_on_riga=4, riga_on_fpfh=12, fpfh_on_riga=2, fpfh_on_fpfh=15, num_riga=382, num_fpfh=4914)
    assert fpfh_choice(s, agree=False)                                   # 17 against 16
    assert not fpfh_choice(s, False, "inliers+normals", (0.19, 0.0))     # FPFH's pose: a surface's back
    assert not fpfh_choice(s, False, "inliers+normals", (0.19, 0.094))   # under half
    assert fpfh_choice(s, False, "inliers+normals", (0.19, 0.095))       # half
    assert fpfh_choice(s, False, "inliers+normals", (0.166, 0.152))      # a right FPFH pose of the tuning pairs
    assert fpfh_choice(s, False, "inliers+normals", (0.0, 0.0))          # no normal agrees anywhere: the inliers
    assert not fpfh_choice(s, True, "inliers+normals", (0.0, 0.5))        # the same pose: RIGA's stays
    assert not fpfh_choice(s._replace(fpfh_on_fpfh=14), False, "inliers+normals", (0.0, 0.5))
    with pytest.raises(InputError, match="unknown second-pose choice"):
        fpfh_choice(s, False, "normals")
    with pytest.raises(InputError, match="needs the normal fitness"):
        fpfh_choice(s, False, "inliers+normals")


def _registrator(**m):
    cfg = RigaConfig.preset("indoor").replace(policies={"second_pose": {"enabled": True, "below": 0, **m}})
    return Registrator(cfg, weights=shipped_weights("indoor"))


@pytest.mark.slow
def test_both_poses_are_estimated_and_agree_on_a_moved_copy(moved_scan):
    src, tgt, T = moved_scan
    res = _registrator().register(src, tgt)
    info = res.info["fpfh_pose"]
    assert info["estimated"] and not info["chosen"]
    assert info["apart_m"] < 0.01
    for key in ("transformation", "riga_transformation"):
        assert np.abs(np.asarray(info[key]) - T).max() < 0.01
    s = info["support"]
    assert s["riga_on_riga"] == res.num_inliers == info["riga_inliers"] >= 12
    assert s["num_fpfh"] > 200 and s["fpfh_on_fpfh"] > 0.5 * s["num_fpfh"]  # FPFH of a moved copy: mostly right
    assert "fpfh_pose_s" in res.timings.stages
    assert np.abs(res.transformation - T).max() < 0.01


@pytest.mark.slow
def test_the_trigger_skips_the_fpfh_pose_when_riga_has_enough_inliers(moved_scan):
    src, tgt, _ = moved_scan
    n = _registrator().register(src, tgt).num_inliers
    skipped = _registrator(below=n).register(src, tgt)
    assert skipped.info["fpfh_pose"] == {"estimated": False, "riga_inliers": n}
    assert _registrator(below=n + 1).register(src, tgt).info["fpfh_pose"]["estimated"]


@pytest.mark.slow
def test_the_fpfh_pose_replaces_a_wrong_riga_pose(moved_scan):
    """RIGA's pose replaced by the identity (wrong by the scan's motion): the FPFH pose is right,
    RIGA's own correspondences lie near it and FPFH's matches do not lie near the identity."""
    src, tgt, T = moved_scan
    reg = _registrator()
    matched = reg.match_pair(src, tgt)
    second, info = _second_pose_of_identity(reg, matched, reg.estimate_matched(matched))
    assert info["chosen"] and second is not None
    pose, fset = second
    assert np.abs(pose.transformation - T).max() < 0.01
    assert info["support"]["fpfh_on_riga"] > info["support"]["riga_on_fpfh"]
    assert fset.rows.shape == (fset.problem.num_correspondences, 2) and fset.num_fpfh == len(fset.rows)


def test_the_normals_rule_records_both_normal_fitnesses_and_replaces_a_wrong_riga_pose(moved_scan):
    """With ``choice: inliers+normals`` the identity (wrong) is replaced by the FPFH pose (right), and
    the record holds each pose's normal fitness at the finest ICP threshold (5 cm), as computed alone."""
    src, tgt, T = moved_scan
    reg = _registrator(choice="inliers+normals")
    matched = reg.match_pair(src, tgt)
    res = reg.estimate_matched(matched)
    second, info = _second_pose_of_identity(reg, matched, res)
    assert info["chosen"] and info["choice"] == "inliers+normals" and second is not None
    assert np.abs(second[0].transformation - T).max() < 0.01
    sp, tp = matched.source_frame, matched.target_frame
    nf = info["normal_fitness"]
    assert nf["fpfh"] == normal_fitness(second[0].transformation, sp.points, sp.normals, tp.points, tp.normals, 0.05)
    assert nf["riga"] == normal_fitness(np.eye(4), sp.points, sp.normals, tp.points, tp.normals, 0.05)
    assert nf["fpfh"] > 0.5 > nf["riga"]
    assert "normal_fitness" not in reg.register(src, tgt).info["fpfh_pose"]  # the poses agree: nothing to weigh


@pytest.mark.slow
@pytest.mark.parametrize("scales, thresholds", [(None, (0.2, 0.1, 0.05)), ([1], (0.05,)), ([2, 1], (0.1, 0.05)),
                                               ([], None)])
def test_the_fpfh_pose_is_refined_at_its_own_icp_scales(moved_scan, scales, thresholds):
    """``policies.second_pose.icp_scales``: the second pose's ICP runs at those multiples of the
    preset's ICP threshold (indoor: 5 cm), at the preset's own without it, and not at all for
    []: then the second pose is SC²'s pose of the FPFH matches, exactly."""
    src, tgt, T = moved_scan
    reg = _registrator(icp_scales=scales)
    est = second_pose_estimator(reg.estimator, reg.config)
    assert reg.estimator.then.thresholds == pytest.approx((0.2, 0.1, 0.05))  # RIGA's own ICP is unchanged
    if thresholds is None:
        assert est is reg.estimator.first
    else:
        assert est.first is reg.estimator.first and est.then.thresholds == pytest.approx(thresholds)
    matched = reg.match_pair(src, tgt)
    second, info = _second_pose_of_identity(reg, matched, reg.estimate_matched(matched))
    pose, fset = second
    fproblem = fset.problem
    assert np.abs(pose.transformation - T).max() < 0.01
    if thresholds is None:
        np.testing.assert_array_equal(pose.transformation, reg.estimator.first(fproblem).transformation)
        assert "icp_s" not in (pose.stages or {})
    else:
        assert "icp_s" in pose.stages


@pytest.mark.slow
def test_the_fpfh_pose_can_match_among_fewer_points(moved_scan):
    """``policies.second_pose.points``: the second pose matches among that many points of each
    cloud (fewer FPFH matches, the Registrator's seed draws them) and still finds the motion."""
    src, tgt, T = moved_scan
    full = _registrator().register(src, tgt).info["fpfh_pose"]["support"]["num_fpfh"]
    res = _registrator(points=len(src.points) // 2).register(src, tgt)
    info = res.info["fpfh_pose"]
    assert 0 < info["support"]["num_fpfh"] < 0.75 * full
    assert np.abs(np.asarray(info["transformation"]) - T).max() < 0.01


@pytest.mark.slow
def test_the_fpfh_pose_can_take_only_the_most_distinctive_matches(moved_scan):
    """``policies.second_pose.max_matches``: the estimator sees at most that many FPFH matches,
    those with the best Lowe ratio, and still finds the motion."""
    src, tgt, T = moved_scan
    full = _registrator().register(src, tgt).info["fpfh_pose"]["support"]["num_fpfh"]
    keep = full // 3
    info = _registrator(max_matches=keep).register(src, tgt).info["fpfh_pose"]
    assert info["support"]["num_fpfh"] == keep
    assert np.abs(np.asarray(info["transformation"]) - T).max() < 0.01


@pytest.mark.parametrize("m, msg", [
    ({"max_matches": -5}, "second_pose.max_matches must be an integer >= 0"),
    ({"icp_scales": [0]}, "second_pose.icp_scales must be a list of numbers|second_pose.icp_scales must be null"),
    ({"icp_scales": 1}, "second_pose.icp_scales must be a list"),
    ({"points": -1}, "second_pose.points must be an integer >= 0"),
    ({"points": 1.5}, "second_pose.points has the wrong type"),
    ({"enabled": "yes"}, "second_pose.enabled has the wrong type"),
    ({"enabled": True, "below": -1}, "second_pose.below must be an integer >= 0"),
    ({"below": 2.5}, "second_pose.below has the wrong type"),
    ({"choice": "normals"}, "second_pose.choice must be one of inliers, inliers\\+normals, got 'normals'"),
])
def test_second_pose_settings_are_checked(m, msg):
    with pytest.raises(InputError, match=msg):
        RigaConfig.preset("indoor").replace(policies={"second_pose": m}).validate()


def test_the_older_matching_spellings_still_switch_the_second_pose():
    """``base: indoor`` with ``matching: {fpfh_pose: false}`` keeps meaning "every pose from RIGA's
    own correspondences" (configs and weights written before the policies section)."""
    off = RigaConfig.preset("indoor").replace(matching={"fpfh_pose": False, "fpfh_pose_below": 7})
    assert not off.policies.second_pose.enabled and off.policies.second_pose.below == 7
    assert not isinstance(Registrator(off, weights=None).pose_stage()[0].policy, SecondPose)


def test_a_yaml_on_indoor_with_fpfh_pose_false_takes_every_pose_from_rigas_own_correspondences(
        moved_scan, tmp_path, monkeypatch):
    """``base: indoor`` + ``matching: {fpfh_pose: false}`` (the older spelling, in a file, beside
    the newer ``policies.second_pose`` options): no FPFH match is computed, the result records no
    second pose, its correspondences are all RIGA's, and the benchmark's "own pose" of such a row is
    its final pose."""
    import riga.registration.policies as policies
    from riga.data.pair import RegistrationPair
    from riga.evaluation.methods import RigaMethod

    path = tmp_path / "riga-only.yaml"
    path.write_text("base: indoor\nmatching: {fpfh_pose: false}\npolicies: {second_pose: {below: 0, icp_scales: [1]}}\n")
    reg = Registrator(path)
    assert reg.weights_path == shipped_weights("indoor")  # the base preset's weights
    assert not reg.config.policies.second_pose.enabled and reg.config.policies.arbiter
    calls = []
    monkeypatch.setattr(policies, "fpfh_correspondences", lambda *a, **k: calls.append(1))
    src, tgt, T = moved_scan
    res = reg.register(src, tgt)
    assert calls == [] and "fpfh_pose" not in res.info and res.info["fpfh_matches"] == 0
    assert np.abs(res.transformation - T).max() < 0.01
    out = RigaMethod(reg, "sc2").run(RegistrationPair(src, tgt, T, name="moved"))
    assert "poses" not in out.extra and "choice" not in out.extra
    np.testing.assert_array_equal(out.extra["own_pose"], out.transformation)


@pytest.mark.parametrize("rows, reason", [(2, "fpfh_matches"), (3, "error")])
def test_too_few_or_degenerate_fpfh_matches_leave_rigas_pose(moved_scan, monkeypatch, rows, reason):
    """Two FPFH matches make no pose; three copies of one match are degenerate: RIGA's pose stands."""
    import riga.registration.policies as policies

    src, tgt, T = moved_scan
    same = lambda *a, **k: (np.zeros(rows, np.int64), np.zeros(rows, np.int64), np.ones(rows))  # noqa: E731
    monkeypatch.setattr(policies, "fpfh_correspondences", same)
    res = _registrator().register(src, tgt)
    info = res.info["fpfh_pose"]
    assert not info["estimated"] and reason in info
    assert np.abs(res.transformation - T).max() < 0.01


def test_only_indoor_estimates_the_second_pose():
    """Measured indoors only (docs/presets.md): outdoor (indoor's model at 12x) and object keep it off."""
    m = RigaConfig.preset("indoor").policies.second_pose
    assert m.enabled and m.below == 50
    # the normals veto ships: it registered as many rotated real pairs as the inlier rule alone
    # (experiments/judge-own-pose/README.md, seeds 0-2 and 30-32); the dataclass default stays the old rule
    assert m.choice == "inliers+normals" and RigaConfig().policies.second_pose.choice == "inliers"
    assert not RigaConfig.preset("outdoor").policies.second_pose.enabled
    assert not RigaConfig.preset("object").policies.second_pose.enabled


@pytest.mark.slow
def test_estimators_sharing_one_matched_pair_give_what_register_gives(moved_scan, monkeypatch):
    """`match_pair` once, then `estimate_matched` per estimator (the benchmark's RIGA rows): each
    result is that estimator's `register` (the same correspondences, second-pose record and
    support; the pose to 1e-9, as far as Open3D's threaded ICP repeats itself), every estimator
    runs its own second pose, and the FPFH matches are computed once, their seconds charged to
    each estimator."""
    import riga.registration.policies as policies

    src, tgt, _ = moved_scan
    reg = _registrator()
    calls = []
    real = policies.fpfh_correspondences
    monkeypatch.setattr(policies, "fpfh_correspondences", lambda *a, **k: calls.append(1) or real(*a, **k))
    matched = reg.match_pair(src, tgt, estimator="sc2")
    shared = {e: reg.estimate_matched(matched, e) for e in ("sc2", "ransac")}
    assert len(calls) == 1
    for e, b in shared.items():
        a = reg.register(src, tgt, estimator=e)
        assert a.estimator == b.estimator == f"{e}+icp"
        np.testing.assert_array_equal(a.correspondences, b.correspondences)
        np.testing.assert_allclose(a.transformation, b.transformation, atol=1e-9)
        assert a.num_inliers == b.num_inliers and a.info["fpfh_pose"]["estimated"] and b.info["fpfh_pose"]["estimated"]
        assert a.info["fpfh_pose"]["support"] == b.info["fpfh_pose"]["support"]
        assert b.timings.stages["fpfh_pose_s"] >= matched.memo[next(iter(matched.memo))][1]
    assert len(calls) == 3  # the two registers' own
    with pytest.raises(InputError, match="policies.restarts = 1"):
        Registrator(RigaConfig.preset("indoor").replace(policies={"restarts": 2}), weights=None).match_pair(src, tgt)
    with pytest.raises(InputError, match="matched for an estimator without it"):
        reg.estimate_matched(reg.match_pair(src, tgt, icp=False), "sc2")
    with pytest.raises(InputError, match="matched for an estimator with it"):
        reg.estimate_matched(matched, "sc2", icp=False)
