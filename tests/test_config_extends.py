"""``extends:``: a YAML config that builds on another one (riga.model.config.read_config_yaml),
for training files (a comparison or a further stage names only what it changes) and for
configs given to the registrator."""

from __future__ import annotations

from pathlib import Path

import pytest

from riga.errors import InputError
from riga.model.config import RigaConfig, read_config_yaml, yaml_base_presets
from riga.training.config import load_train_config

ROOT = Path(__file__).resolve().parents[1]


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_extends_merges_sections_and_replaces_leaves(tmp_path):
    _write(tmp_path / "a.yaml", "base: indoor\nnetwork: {num_blocks: 0, num_heads: 4}\n"
           "data: {kind: synthetic-indoor, seed: 3, options: {overlap_range: [0.3, 1.0]}}\n"
           "run: {out_dir: runs/a, max_steps: 10}\n")
    b = _write(tmp_path / "sub" / "b.yaml", "extends: ../a.yaml\nnetwork: {num_blocks: 2}\n"
               "data: {options: {overlap_range: [0.1, 0.5]}}\nrun: {out_dir: runs/b}\n")
    raw = read_config_yaml(b)
    assert "extends" not in raw and raw["base"] == "indoor"
    assert raw["network"] == {"num_blocks": 2, "num_heads": 4}  # merged, not replaced
    assert raw["data"] == {"kind": "synthetic-indoor", "seed": 3, "options": {"overlap_range": [0.1, 0.5]}}
    setup = load_train_config(b)
    assert setup.config.network.num_blocks == 2 and setup.data.seed == 3
    assert setup.run.out_dir == "runs/b" and setup.run.max_steps == 10
    # a chain of three, and overrides applied after it
    c = _write(tmp_path / "c.yaml", "extends: sub/b.yaml\ndata: {seed: 9}\n")
    setup = load_train_config(c, ["network.num_heads=2"])
    assert (setup.data.seed, setup.data.options["overlap_range"]) == (9, [0.1, 0.5])
    assert (setup.config.network.num_blocks, setup.config.network.num_heads) == (2, 2)


def test_registration_configs_extend_too(tmp_path):
    _write(tmp_path / "p.yaml", "base: indoor\nmatching: {sinkhorn_iterations: 50}\n")
    q = _write(tmp_path / "q.yaml", "extends: p.yaml\nestimator: {inlier_threshold: 0.07}\n")
    cfg = RigaConfig.from_yaml(q)
    assert cfg.matching.sinkhorn_iterations == 50 and cfg.estimator.inlier_threshold == 0.07
    assert cfg.sampling == RigaConfig.preset("indoor").sampling  # the base preset, from p.yaml
    assert yaml_base_presets(q)[0] == "indoor"  # indoor builds on paper-3dmatch


def test_extends_refuses_missing_files_loops_and_non_paths(tmp_path):
    a = _write(tmp_path / "a.yaml", "extends: nowhere.yaml\nnetwork: {num_blocks: 2}\n")
    with pytest.raises(InputError, match=r"a.yaml extends .*nowhere.yaml, which does not exist"):
        load_train_config(a)
    _write(tmp_path / "x.yaml", "extends: y.yaml\nbase: indoor\n")
    y = _write(tmp_path / "y.yaml", "extends: x.yaml\n")
    with pytest.raises(InputError, match="loop"):
        load_train_config(y)
    z = _write(tmp_path / "z.yaml", "extends: [a.yaml]\nbase: indoor\n")
    with pytest.raises(InputError, match="extends must be the path"):
        RigaConfig.from_yaml(z)
    bad = _write(tmp_path / "bad.yaml", "extends: a.yaml\n  : : :\n")
    with pytest.raises(InputError, match="not valid YAML"):
        load_train_config(bad)


@pytest.mark.parametrize("child,parent", [
    ("compare-attention-k2c", "compare-attention-k0"),
    ("train-indoor-cpu-lo-ft", "train-indoor-cpu-lo"),
    ("train-indoor-stage6-neighborhood", "train-indoor-stage5"),
])
def test_shipped_configs_that_extend_differ_from_their_parent_only_where_they_say(child, parent):
    import yaml

    own = yaml.safe_load((ROOT / "configs" / f"{child}.yaml").read_text())
    assert own.pop("extends") == f"{parent}.yaml"
    a = load_train_config(ROOT / "configs" / f"{parent}.yaml").to_dict()
    b = load_train_config(ROOT / "configs" / f"{child}.yaml").to_dict()
    changed = {(s, k) for s in b if isinstance(b[s], dict) for k in b[s] if b[s][k] != a[s].get(k)}
    named = {(s, k) for s in own if isinstance(own[s], dict) for k in own[s]}
    assert changed and changed <= named
