"""riga.model.config and riga.paths: typed YAML configuration and the data root."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import pytest

import riga
from riga.errors import InputError
from riga.model.config import RigaConfig


def test_float_lists_keep_their_fractions():
    cfg = RigaConfig.from_dict({"estimator": {"icp_scales": [4, 2, 1.5]}})
    assert cfg.estimator.icp_scales == (4.0, 2.0, 1.5)
    assert all(isinstance(x, float) for x in cfg.estimator.icp_scales)
    assert RigaConfig.from_dict({"estimator": {"icp_scales": [1, 0.5]}}).estimator.icp_scales == (1.0, 0.5)
    assert cfg.estimator.icp_thresholds(0.025) == pytest.approx([0.2, 0.1, 0.075])


def test_int_lists_refuse_fractions_with_the_element_named():
    cfg = RigaConfig.from_dict({"network": {"pointnet_widths": [8, 16]}})
    assert cfg.network.pointnet_widths == (8, 16) and isinstance(cfg.network.pointnet_widths[0], int)
    with pytest.raises(InputError, match="pointnet_widths must be a list of integers"):
        RigaConfig.from_dict({"network": {"pointnet_widths": [8, 16.5]}})
    with pytest.raises(InputError, match="must be a list"):
        RigaConfig.from_dict({"network": {"pointnet_widths": 8}})


def test_yaml_round_trip_keeps_float_lists(tmp_path):
    cfg = RigaConfig.preset("indoor").replace(estimator={"icp_scales": [4, 2, 1.5]})
    path = tmp_path / "c.yaml"
    path.write_text(cfg.to_yaml())
    assert RigaConfig.from_yaml(path).estimator.icp_scales == (4.0, 2.0, 1.5)


def test_data_root_fallback_is_beside_the_checkout(tmp_path, monkeypatch):
    from riga.paths import data_root

    monkeypatch.delenv("RIGA_DATA", raising=False)
    monkeypatch.chdir(tmp_path)  # no ../shared/data from here
    checkout = Path(riga.__file__).resolve().parents[2]  # src/riga/__init__.py -> the checkout
    assert (checkout / "pyproject.toml").is_file()
    assert data_root() == (checkout.parent / "shared" / "data").resolve()


def test_data_root_setting_wins(tmp_path, monkeypatch):
    from riga.paths import data_root

    monkeypatch.setenv("RIGA_DATA", str(tmp_path))
    assert data_root() == tmp_path.resolve()


def test_picture_threshold_follows_the_result_then_the_indoor_preset():
    from riga.viz.summary import inlier_threshold as _threshold

    indoor = RigaConfig.preset("indoor").estimator.inlier_threshold
    assert _threshold(SimpleNamespace(info={"config": "custom"}), None) == indoor
    assert _threshold(SimpleNamespace(info={"config": "paper-3dmatch"}), None) == 0.05
    assert _threshold(SimpleNamespace(info={"config": "indoor", "inlier_threshold": 0.3}), None) == 0.3
    assert _threshold(SimpleNamespace(info={}), 0.2) == 0.2
