"""The training recipes of experiments/indoor-training/: they load, build on each other as they say,
and the 768 recipe is the config its weights file stores."""

from __future__ import annotations

from pathlib import Path

import pytest

from riga.training.config import load_train_config

HERE = Path(__file__).resolve().parent


@pytest.mark.parametrize("child,parent", [
    ("compare-attention-k2c", "compare-attention-k0"),
    ("train-indoor-cpu-lo-ft", "train-indoor-cpu-lo"),
    ("train-indoor-stage6-neighborhood", "train-indoor-stage5"),
])
def test_configs_on_a_parent_file_differ_from_it_only_where_they_say(child, parent):
    import yaml

    own = yaml.safe_load((HERE / f"{child}.yaml").read_text())
    assert own.pop("base") == f"{parent}.yaml"
    a = load_train_config(HERE / f"{parent}.yaml").to_dict()
    b = load_train_config(HERE / f"{child}.yaml").to_dict()
    changed = {(s, k) for s in b if isinstance(b[s], dict) for k in b[s] if b[s][k] != a[s].get(k)}
    named = {(s, k) for s in own if isinstance(own[s], dict) for k in own[s]}
    assert changed and changed <= named


def test_the_768_recipe_is_the_config_its_shipped_file_was_trained_with():
    """train-indoor-768.yaml (the recipe on riga-indoor-768's card) loads, and its method
    config is the one stored in the shipped file, field for field."""
    from riga.model.weights import weights_config

    setup = load_train_config(HERE / "train-indoor-768.yaml")
    stored = weights_config(HERE.parent / "indoor-presets" / "riga-indoor-768.safetensors")
    assert setup.config.sampling.num_nodes == 768 and setup.data.seed == 71
    assert setup.config.to_dict() == stored.to_dict()
