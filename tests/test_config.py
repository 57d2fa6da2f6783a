"""riga.config and riga.paths: typed YAML configuration and the data root."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import pytest

import riga
from riga.errors import InputError
from riga.config import RigaConfig


def test_float_lists_keep_their_fractions():
    cfg = RigaConfig.from_dict({"estimator": {"icp_scales": [4, 2, 1.5]}})
    assert cfg.estimator.icp.scales == (4.0, 2.0, 1.5)
    assert all(isinstance(x, float) for x in cfg.estimator.icp.scales)
    assert RigaConfig.from_dict({"estimator": {"icp_scales": [1, 0.5]}}).estimator.icp.scales == (1.0, 0.5)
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
    assert RigaConfig.from_yaml(path).estimator.icp.scales == (4.0, 2.0, 1.5)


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


def test_a_yaml_names_its_weights_by_shipped_name_or_relative_path(tmp_path):
    """A top-level ``weights:`` key: a bare name is a file in riga/weights/, anything else a path
    relative to the YAML; `register`'s Registrator and the batch worker (with a voxel override,
    which once dropped a YAML's weights for untrained ones) both load it."""
    import shutil

    from riga.batch.executors import RegistrationSettings, _Worker
    from riga.model.weights import WEIGHTS_DIR, yaml_weights

    shipped = WEIGHTS_DIR / "riga-object.safetensors"  # a shipped file by name, under another base
    named = tmp_path / "named.yaml"
    named.write_text("base: object\nweights: riga-object\nsampling: {num_nodes: 160}\n")
    assert yaml_weights(named) == shipped
    assert RigaConfig.from_yaml(named).sampling.num_nodes == 160  # the key is not a config field
    (tmp_path / "w").mkdir()
    shutil.copy(shipped, tmp_path / "w" / "mine.safetensors")
    relative = tmp_path / "relative.yaml"
    relative.write_text("base: named.yaml\nweights: w/mine.safetensors\n")
    assert yaml_weights(relative) == tmp_path / "w" / "mine.safetensors"
    reg = riga.Registrator(str(relative))
    assert reg.weights_path == tmp_path / "w" / "mine.safetensors" and reg.config.sampling.num_nodes == 160
    inherited = tmp_path / "sub" / "inherited.yaml"  # the parent's relative path stays the parent's
    inherited.parent.mkdir()
    inherited.write_text("base: ../relative.yaml\n")
    assert yaml_weights(inherited) == tmp_path / "w" / "mine.safetensors"
    plain = tmp_path / "plain.yaml"
    plain.write_text("base: indoor\n")
    assert yaml_weights(plain) is None
    worker = _Worker(RegistrationSettings(preset=str(relative), voxel_size=0.03))
    assert worker.registrator.weights_path == tmp_path / "w" / "mine.safetensors"
    assert worker.registrator.config.sampling.voxel_size == 0.03
    assert _Worker(RegistrationSettings(preset="indoor", voxel_size=0.03)).registrator.weights_path == \
        WEIGHTS_DIR / "riga-indoor.safetensors"


@pytest.mark.parametrize("value, message", [
    ("no-such-file", "shipped weights 'no-such-file'.*does not exist"),
    ("w/missing.safetensors", "missing.safetensors, which does not exist"),
    ("[1, 2]", "weights must be a file name or path"),
])
def test_a_yaml_naming_missing_weights_is_refused_not_run_untrained(tmp_path, value, message):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(f"base: indoor\nweights: {value}\n")
    with pytest.raises(InputError, match=message):
        riga.Registrator(str(cfg))
