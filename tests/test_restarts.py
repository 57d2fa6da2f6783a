"""``policies.restarts``: register R times, each with its own node sampling, and keep the
result with most inlier correspondences."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from riga.errors import InputError
from riga.config import RigaConfig
from riga.model.weights import shipped_weights
from riga.pipeline import Registrator, register, restart_seed

# the restarts alone, without indoor's second pose from FPFH (tests/test_fpfh_pose.py)
RIGA_ONLY = str(Path(__file__).resolve().parents[1] / "configs" / "indoor-riga-only.yaml")


def _riga_only(**kw) -> Registrator:
    cfg = RigaConfig.preset("indoor").replace(matching={"fpfh_pose": False})
    return Registrator(cfg, weights=shipped_weights("indoor"), **kw)


def _demo(preset: str):
    from riga.demo import demo_pair

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p, _ = demo_pair(preset, 0, True)
    return p


@pytest.fixture(scope="module")
def pair():
    return _demo("indoor")


def test_restarts_are_validated():
    with pytest.raises(InputError, match="policies.restarts"):
        RigaConfig.preset("indoor").replace(estimator={"restarts": 0}).validate()
    with pytest.raises(InputError, match="restarts"):
        Registrator("indoor", restarts=1.5)
    assert restart_seed(7, 0) == 7 and len({restart_seed(7, k) for k in range(5)}) == 5


@pytest.mark.slow
def test_restarts_keep_the_run_with_most_inliers(pair):
    one = _riga_only(seed=3).register(pair.source, pair.target)
    reg = _riga_only(seed=3, restarts=3)
    assert reg.config.policies.restarts == 3
    many = reg.register(pair.source, pair.target)
    runs = many.info["restarts"]
    assert [r["seed"] for r in runs] == [restart_seed(3, k) for k in range(3)]
    # restart 0 is the plain registration
    assert runs[0]["num_inliers"] == one.num_inliers
    k = many.info["restart_chosen"]
    assert many.num_inliers == max(r["num_inliers"] for r in runs) == runs[k]["num_inliers"]
    assert many.info["seed"] == runs[k]["seed"]
    if k == 0:
        assert np.allclose(many.transformation, one.transformation, atol=1e-6)  # Open3D ICP: threads
    # the chosen run's own result: its correspondences, re-estimated, give its inliers
    again = reg.reestimate(many, "sc2")
    assert again.num_inliers > 0
    # the timings add up over the runs
    assert many.timings.description_s > one.timings.description_s
    assert many.timings.stages["network_s"] > one.timings.stages["network_s"]


@pytest.mark.slow
def test_restarts_from_the_one_call_api_and_the_cli(pair, tmp_path, capsys):
    res = register(pair.source, pair.target, preset=RIGA_ONLY, seed=1, restarts=2)
    assert len(res.info["restarts"]) == 2
    from riga.cli import main
    from riga.geometry.io import save_cloud

    save_cloud(tmp_path / "s.ply", pair.source)
    save_cloud(tmp_path / "t.ply", pair.target)
    assert main(["register", str(tmp_path / "s.ply"), str(tmp_path / "t.ply"), "--restarts", "2", "--json",
                 "--preset", RIGA_ONLY, "--quiet"]) == 0
    assert '"restarts"' in capsys.readouterr().out
    assert main(["register", str(tmp_path / "s.ply"), str(tmp_path / "t.ply"), "--restarts", "0", "--quiet"]) == 2
    assert "--restarts must be an integer in [1, 64], got 0" in capsys.readouterr().err


# ---------------------------------------------------------------- policies.restart_below


@pytest.fixture(scope="module")
def object_pair():
    return _demo("object")


def _object(**policies) -> Registrator:
    cfg = RigaConfig.preset("object").replace(policies=policies).validate()
    return Registrator(cfg, weights=shipped_weights("object"), seed=2)


def test_restart_below_is_validated():
    with pytest.raises(InputError, match=r"policies.restart_below must be a number in \[-2, 2\] or null"):
        RigaConfig.preset("outdoor").replace(policies={"restart_below": 5.0}).validate()
    for bad in ("low", True):
        with pytest.raises(InputError, match="policies.restart_below has the wrong type"):
            RigaConfig.preset("outdoor").replace(policies={"restart_below": bad}).validate()
    with pytest.raises(InputError, match="restart_below needs policies.verify.enabled"):
        RigaConfig.preset("indoor").replace(policies={"restart_below": 0.2}).validate()
    out = RigaConfig.preset("outdoor").policies
    assert out.restarts == 3 and out.restart_below == 0.25  # the outdoor preset restarts only where unsure


def test_verified_score_and_when_restarts_settle():
    from types import SimpleNamespace as NS

    from riga.registration.policies import restarts_settled, verified_score

    def run(score, T=np.eye(4)):
        return NS(info={"verification": {"index": 1, "scores": [{"score": -1.0}, {"score": score}]}}, transformation=T)

    assert verified_score(run(0.3)) == 0.3
    assert verified_score(NS(info={"verification": {"skipped_inliers": 40}})) == np.inf  # kept on its support
    assert verified_score(NS(info={})) == -np.inf
    pts = np.random.default_rng(0).uniform(-5, 5, (3000, 3))
    moved = np.eye(4)
    moved[:3, 3] = [2.0, 0, 0]
    assert restarts_settled([run(0.3)], 0.25, pts, 0.6)  # verified well enough
    assert not restarts_settled([run(0.1)], 0.25, pts, 0.6)
    assert not restarts_settled([run(0.1), run(0.2, moved)], 0.25, pts, 0.6)  # 2 m apart: another pose
    nearly = moved.copy()
    nearly[0, 3] = 2.3
    assert restarts_settled([run(0.1), run(0.2, moved), run(0.15, nearly)], 0.25, pts, 0.6)  # two runs agree


def test_the_restart_policy_of_a_config():
    """Restarts.of: the config's runs, seeds and rule; without restart_below every run is made."""
    from types import SimpleNamespace as NS

    from riga.registration.policies import Restarts

    out = Restarts.of(RigaConfig.preset("outdoor"), seed=4)
    assert (out.runs, out.below, out.tolerance) == (3, 0.25, 0.6)
    assert out.seeds() == [restart_seed(4, k) for k in range(3)] and out.seeds()[0] == 4
    sure = NS(info={"verification": {"index": 0, "scores": [{"score": 0.4}]}}, transformation=np.eye(4))
    pts = np.random.default_rng(1).uniform(-5, 5, (500, 3))
    assert out.settled([sure], pts)
    every = Restarts.of(RigaConfig.preset("indoor").replace(policies={"restarts": 2}).validate())
    assert every.below is None and not every.settled([sure], pts) and every.seeds() == [0, restart_seed(0, 1)]
    assert out.best([sure]) is sure  # one run stands as it is


@pytest.mark.slow
def test_restart_below_restarts_only_an_unsure_registration(object_pair):
    p = object_pair
    plain = _object().register(p.source, p.target)
    sure = _object(restarts=3, restart_below=-2.0).register(p.source, p.target)  # every score reaches -2
    assert "restarts" not in sure.info
    assert np.allclose(sure.transformation, plain.transformation, atol=1e-9)
    unsure = _object(restarts=3, restart_below=2.0).register(p.source, p.target)  # no score reaches 2
    runs = unsure.info["restarts"]
    assert 2 <= len(runs) <= 3  # stopped once two runs agreed, else after the third
    scores = [r["verified_score"] for r in runs]
    assert scores[unsure.info["restart_chosen"]] == max(scores)  # kept by the verified score
    assert runs[0]["seed"] == 2 and runs[0]["num_inliers"] == plain.num_inliers


def test_restarts_reuse_the_preprocessing_and_give_the_same_frames(object_pair, monkeypatch):
    import riga.model.frame as frame

    reg = _object()
    p = object_pair
    first = reg._prepare_both(p.source, p.target, False, 11)
    fresh = reg._prepare_both(p.source, p.target, False, 12)

    def refuse(*a, **k):
        raise AssertionError("preprocessed again")

    monkeypatch.setattr(frame, "preprocess", refuse)
    again = reg._prepare_both(p.source, p.target, False, 12, before=first)
    for a, b in zip(fresh, again):
        assert np.array_equal(a.rows, b.rows) and np.array_equal(a.normals, b.normals)
        for name in ("node_index", "support_index", "vicinity_index", "interp_index"):
            assert torch_equal(getattr(a.frame, name), getattr(b.frame, name))
    assert not torch_equal(first[0].frame.node_index, fresh[0].frame.node_index)  # another node sampling


def torch_equal(a, b) -> bool:
    return a.shape == b.shape and bool((a == b).all())
