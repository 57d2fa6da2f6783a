"""``base:``, the one inheritance key: a YAML config builds on a preset or on another YAML file
(riga.config.read_config_yaml), for training files (a comparison or a further stage names only
what it changes) and for configs given to the registrator."""

from __future__ import annotations

from pathlib import Path

import pytest

from riga.errors import InputError
from riga.config import RigaConfig, read_config_yaml, yaml_base_presets
from riga.training.config import load_train_config

ROOT = Path(__file__).resolve().parents[1]


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_a_yaml_base_merges_sections_and_replaces_leaves(tmp_path):
    _write(tmp_path / "a.yaml", "base: indoor\nnetwork: {num_blocks: 0, num_heads: 4}\n"
           "data: {kind: synthetic-indoor, seed: 3, options: {overlap_range: [0.3, 1.0]}}\n"
           "run: {out_dir: runs/a, max_steps: 10}\n")
    b = _write(tmp_path / "sub" / "b.yaml", "base: ../a.yaml\nnetwork: {num_blocks: 2}\n"
               "data: {options: {overlap_range: [0.1, 0.5]}}\nrun: {out_dir: runs/b}\n")
    raw = read_config_yaml(b)
    assert "base" not in raw and raw["sampling"]["num_nodes"] == 256  # indoor's, under a.yaml
    assert raw["network"]["num_blocks"] == 2 and raw["network"]["num_heads"] == 4  # merged, not replaced
    assert raw["network"]["descriptor_dim"] == 128  # from indoor, under a.yaml
    assert raw["data"] == {"kind": "synthetic-indoor", "seed": 3, "options": {"overlap_range": [0.1, 0.5]}}
    setup = load_train_config(b)
    assert setup.config.network.num_blocks == 2 and setup.data.seed == 3
    assert setup.run.out_dir == "runs/b" and setup.run.max_steps == 10
    # a chain of three, and overrides applied after it
    c = _write(tmp_path / "c.yaml", "base: sub/b.yaml\ndata: {seed: 9}\n")
    setup = load_train_config(c, ["network.num_heads=2"])
    assert (setup.data.seed, setup.data.options["overlap_range"]) == (9, [0.1, 0.5])
    assert (setup.config.network.num_blocks, setup.config.network.num_heads) == (2, 2)


def test_registration_configs_build_on_files_too(tmp_path):
    _write(tmp_path / "p.yaml", "base: indoor\nmatching: {sinkhorn_iterations: 50}\n")
    q = _write(tmp_path / "q.yaml", "base: p.yaml\nestimator: {inlier_threshold: 0.07}\n")
    cfg = RigaConfig.from_yaml(q)
    assert cfg.matching.sinkhorn_iterations == 50 and cfg.estimator.inlier_threshold == 0.07
    assert cfg.sampling == RigaConfig.preset("indoor").sampling  # the base preset, from p.yaml
    assert yaml_base_presets(q)[0] == "indoor"  # indoor builds on paper-3dmatch


def test_base_refuses_missing_files_loops_non_names_and_the_old_key(tmp_path):
    a = _write(tmp_path / "a.yaml", "base: nowhere.yaml\nnetwork: {num_blocks: 2}\n")
    with pytest.raises(InputError, match=r"a.yaml has base .*nowhere.yaml, which does not exist"):
        load_train_config(a)
    _write(tmp_path / "x.yaml", "base: y.yaml\n")
    y = _write(tmp_path / "y.yaml", "base: x.yaml\n")
    with pytest.raises(InputError, match="loop"):
        load_train_config(y)
    z = _write(tmp_path / "z.yaml", "base: [a.yaml]\n")
    with pytest.raises(InputError, match="base must be a preset name or the path"):
        RigaConfig.from_yaml(z)
    with pytest.raises(InputError, match="unknown preset 'no-such-preset'"):
        RigaConfig.from_yaml(_write(tmp_path / "p.yaml", "base: no-such-preset\n"))
    bad = _write(tmp_path / "bad.yaml", "base: a.yaml\n  : : :\n")
    with pytest.raises(InputError, match="not valid YAML"):
        load_train_config(bad)
    old = _write(tmp_path / "old.yaml", "extends: a.yaml\n")
    with pytest.raises(InputError, match=r"'extends:' is now 'base:'"):
        RigaConfig.from_yaml(old)
