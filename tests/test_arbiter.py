"""The consensus arbiter (``policies.arbiter``, :mod:`riga.registration.arbiter`):
two node-pair sets, a pose from each, the one with more cross support kept."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from riga.errors import InputError
from riga.geometry.overlap import correspondence_inliers
from riga.geometry.se3 import make_transform, random_rotation, transform_points
from riga.config import RigaConfig
from riga.registration.arbiter import arbitrate

REPO = Path(__file__).resolve().parents[1]


def _set(T: np.ndarray, right: int, wrong: int, rng: np.random.Generator):
    """``right`` correspondences under ``T`` (1 cm noise) and ``wrong`` random ones in a 3 m box."""
    src = 3.0 * rng.random((right + wrong, 3))
    tgt = transform_points(T, src) + 0.01 * rng.standard_normal(src.shape)
    tgt[right:] = 3.0 * rng.random((wrong, 3))
    return src, tgt


def _poses(seed: int):
    rng = np.random.default_rng(seed)
    true = make_transform(random_rotation(rng), rng.normal(size=3))
    wrong = make_transform(random_rotation(rng), rng.normal(size=3))
    return rng, true, wrong


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_cross_support_sees_through_a_consistent_wrong_motion(seed):
    """The consensus set holds 60 correspondences of a wrong motion, the ranking's 12 of the
    true one among 200 outliers. Counted on its own set the wrong pose wins (60 against 12);
    counted on the other set it has none of the ranking's correspondences, and the true pose
    keeps the ranking's answer."""
    rng, true, wrong = _poses(seed)
    ranked = _set(true, 12, 200, rng)
    consensus = _set(wrong, 60, 40, rng)
    own = (int(correspondence_inliers(true, *ranked, 0.1).sum()), int(correspondence_inliers(wrong, *consensus, 0.1).sum()))
    assert own[1] > own[0]  # the biased count would pick the wrong motion
    choice = arbitrate(true, wrong, ranked, consensus, 0.1)
    assert not choice.use_consensus
    assert choice.consensus_support <= 2  # random hits of the wrong pose among the ranking's
    # and the other way round: a right consensus pose is backed by the ranking's right ones
    consensus = _set(true, 60, 40, rng)
    ranked = _set(wrong, 20, 200, rng)
    ranked = (np.concatenate([ranked[0], consensus[0][:15]]), np.concatenate([ranked[1], consensus[1][:15]]))
    choice = arbitrate(wrong, true, ranked, consensus, 0.1)
    assert choice.use_consensus
    assert choice.consensus_support >= 15


def test_arbiter_ties_go_to_the_ranking_and_counts_are_the_cross_inliers():
    rng, true, _ = _poses(3)
    ranked = _set(true, 30, 50, rng)
    consensus = _set(true, 30, 50, rng)
    choice = arbitrate(true, true, ranked, ranked, 0.1)
    assert not choice.use_consensus and choice.ranked_support == choice.consensus_support == 30
    choice = arbitrate(true, true, ranked, consensus, 0.1)
    assert choice.ranked_support == int(correspondence_inliers(true, *consensus, 0.1).sum())
    assert choice.consensus_support == int(correspondence_inliers(true, *ranked, 0.1).sum())


def test_arbiter_switch_and_its_validation():
    assert RigaConfig().policies.arbiter is False  # the paper's path
    c = RigaConfig.preset("indoor")  # measured: docs/presets.md, "Node consensus"
    m = c.matching
    assert (m.consensus_candidates, m.consensus_share, c.policies.arbiter) == (1024, 0.5, True)
    for preset in ("outdoor", "object"):
        assert RigaConfig.preset(preset).matching.consensus_candidates == 0
    with pytest.raises(InputError, match="policies.arbiter"):
        RigaConfig.preset("indoor").replace(policies={"arbiter": 1}).validate()


def _RANKING():
    """indoor with the ranking's node pairs alone (no node consensus)."""
    return RigaConfig.preset("indoor").replace(matching={"consensus_candidates": 0})


def _CONSENSUS():
    """indoor's node consensus without the arbiter."""
    return RigaConfig.preset("indoor").replace(policies={"arbiter": False})


def _riga_only(cfg):
    """A Registrator of ``cfg`` with the shipped indoor weights and without the second pose from FPFH
    (``policies.second_pose.enabled``, tests/test_fpfh_pose.py): the node-pair arbiter alone."""
    from riga.model.weights import shipped_weights
    from riga.pipeline import Registrator

    return Registrator(cfg.replace(matching={"fpfh_pose": False}), weights=shipped_weights("indoor"))


@pytest.mark.slow
def test_arbiter_in_the_pipeline_returns_the_pose_and_correspondences_it_chose():
    """The ``indoor`` preset against the two registrations it chooses between
    (the ranking's node pairs alone and node consensus without the arbiter), shipped weights,
    demo pairs 0 and 1.
    On pair 0 the two SC² poses disagree, so both are refined and cross support decides; on
    pair 1 they agree, so ICP runs once. (Which of pair 0's poses wins depends on the library
    versions that generate the pair: in a fresh setup of 2026-12-18, evening (numpy 2.4.6,
    scipy 1.17.1, Open3D 0.20.0) both are right and the ranking's wins, 33 against 23; in the
    setup before it the ranking's was wrong and the consensus's won. The test asserts the
    rule, not the winner.)"""
    from riga.demo import demo_pair
    from riga.evaluation.metrics import rmse_rms

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plain = _riga_only(_RANKING())
        cons = _riga_only(_CONSENSUS())
        arb = _riga_only(RigaConfig.preset("indoor"))
    assert arb.weights_sha256 == plain.weights_sha256
    arbitrated = []
    for seed in (0, 1):
        pair, _ = demo_pair("indoor", seed, True)
        p, c, a = (r.register(pair.source, pair.target) for r in (plain, cons, arb))
        want = {"ranking": p, "consensus": c}[a.info["node_pairs"]]
        assert np.allclose(a.transformation, want.transformation, atol=1e-9)
        assert np.array_equal(a.correspondences, want.correspondences)
        assert a.num_inliers == want.num_inliers
        # the two SC² poses, then ICP: refined once when they agree, else both and cross support
        sc2_p = plain.reestimate(p, "sc2", icp=False).transformation
        sc2_c = cons.reestimate(c, "sc2", icp=False).transformation
        d = p.prepared[0].points @ (sc2_p - sc2_c)[:3, :3].T + (sc2_p - sc2_c)[:3, 3]
        agree = float(np.sqrt((d * d).sum(1).mean())) < 0.05
        assert a.info["arbiter"] == ("poses agree" if agree else "cross support")
        support = a.info["arbiter_support"]
        if agree:
            assert support is None and a.info["node_pairs"] == "ranking"
        else:
            assert support["ranking"] == int(correspondence_inliers(p.transformation, c.source_points, c.target_points,
                                                                    0.1).sum())
            assert support["consensus"] == int(correspondence_inliers(c.transformation, p.source_points,
                                                                      p.target_points, 0.1).sum())
            assert (a.info["node_pairs"] == "consensus") == (support["consensus"] > support["ranking"])
        arbitrated.append(a.info["arbiter"])
        ok = lambda r: rmse_rms(pair.source.points, pair.transform, r.transformation) < 0.2  # noqa: E731
        assert ok(a) == (ok(p) or ok(c))  # on these two pairs it picks a right pose whenever one exists
        assert a.timings.registration_s >= a.timings.stages["matching_s"]
    assert arbitrated == ["cross support", "poses agree"]


@pytest.mark.slow
def test_without_icp_the_arbiter_keeps_the_rankings_pose():
    """Cross support on unrefined SC² poses chose right on 2 of 8 disagreeing tuning pairs, so
    with ``icp=False`` the arbiter hands back the ranking's pose and correspondences."""
    from riga.demo import demo_pair

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plain = _riga_only(_RANKING())
        arb = _riga_only(RigaConfig.preset("indoor"))
    pair, _ = demo_pair("indoor", 0, True)
    p = plain.register(pair.source, pair.target, icp=False)
    a = arb.register(pair.source, pair.target, icp=False)
    assert a.info["arbiter"] == "no ICP" and a.info["node_pairs"] == "ranking"
    assert np.allclose(a.transformation, p.transformation, atol=1e-9)
    assert np.array_equal(a.correspondences, p.correspondences)
