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


@pytest.fixture(scope="module")
def pair():
    from riga.demo import demo_pair

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p, _ = demo_pair("indoor", 0, True)
    return p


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
