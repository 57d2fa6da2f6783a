"""The on-disk pair pool: exact round trip, shared between runs, filled by worker processes."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from riga.training.pool import main as pool_main, open_pool, pool_key
from riga.training.config import load_train_config
from riga.training.datasets import build_datasets, prepare_training_pair
from riga.training.trainer import Trainer

ROOT = Path(__file__).resolve().parents[1]
TINY = ROOT / "tests" / "fixtures" / "train-tiny.yaml"


def _config(tmp_path: Path, **run) -> Path:
    raw = yaml.safe_load(TINY.read_text())
    raw["data"]["train_pairs"] = 3
    raw["run"].update(out_dir=str(tmp_path / "run"), pool_dir=str(tmp_path / "pool"), **run)
    p = tmp_path / "train.yaml"
    p.write_text(yaml.safe_dump(raw))
    return p


def test_pool_round_trip_is_exact(tmp_path):
    setup = load_train_config(_config(tmp_path))
    train, _ = build_datasets(setup.data)
    src, tgt, T = prepare_training_pair(train[0], 0, setup.config, setup.run)
    pool = open_pool(setup)
    assert pool.get("train", 0) is None
    pool.put("train", 0, src, tgt, T)
    back = pool.get("train", 0)
    for f in dataclasses.fields(src):
        a, b = getattr(src, f.name), getattr(back.src, f.name)
        if a is None:  # point neighbourhoods (sampling.point_neighbors 0): not computed, not stored
            assert b is None and getattr(back.tgt, f.name) is None, f.name
            continue
        assert a.dtype == b.dtype and torch.equal(a, b), f.name
        assert torch.equal(getattr(tgt, f.name), getattr(back.tgt, f.name)), f.name
    assert np.array_equal(back.T, T)
    # a corrupt entry is dropped and reported absent, never trusted
    pool.path("train", 0).write_bytes(b"\x00" * 40)
    assert pool.get("train", 0) is None and not pool.path("train", 0).exists()


def test_pool_key_ignores_set_sizes_but_not_what_decides_a_pair(tmp_path):
    setup = load_train_config(_config(tmp_path))
    d, s = dataclasses.asdict(setup.data), dataclasses.asdict(setup.config.sampling)
    k = pool_key(d, s, 0, False)
    assert pool_key({**d, "train_pairs": 999}, s, 0, False) == k
    assert pool_key({**d, "seed": d["seed"] + 1}, s, 0, False) != k
    assert pool_key(d, {**s, "num_nodes": s["num_nodes"] + 1}, 0, False) != k
    assert pool_key(d, s, 1, False) != k


@pytest.mark.slow
def test_filled_pool_gives_the_same_training_step(tmp_path):
    """Workers fill the pool; a trainer reading it takes exactly the step it would take
    preparing the pairs itself."""
    cfg = _config(tmp_path)
    assert pool_main(["--config", str(cfg), "--workers", "2"]) == 0
    setup = load_train_config(cfg)
    pool = open_pool(setup)
    assert pool.count("train") == 3

    def first_loss(pool_dir):
        setup = load_train_config(cfg)
        setup.run.pool_dir = pool_dir
        train, val = build_datasets(setup.data)
        t = Trainer(setup.config, train, val, run=setup.run, data=setup.data, out_dir=tmp_path / f"r{pool_dir is None}")
        st = t.train_step([0, 1], 0)
        t.close()
        return st["loss"]

    assert first_loss(str(tmp_path / "pool")) == first_loss(None)


def test_fill_refuses_a_config_without_pool(tmp_path, capsys):
    raw = yaml.safe_load(TINY.read_text())
    p = tmp_path / "t.yaml"
    p.write_text(yaml.safe_dump(raw))
    assert pool_main(["--config", str(p)]) == 2
    assert "pool_dir" in capsys.readouterr().err


def test_pool_recomputes_point_neighbourhoods_on_load(tmp_path):
    """Entries store no point neighbourhoods; a run with sampling.point_neighbors reads the same
    pool (same key) and gets exactly the neighbourhoods it would have computed itself."""
    setup = load_train_config(_config(tmp_path))
    train, _ = build_datasets(setup.data)
    src, tgt, T = prepare_training_pair(train[0], 0, setup.config, setup.run)
    open_pool(setup).put("train", 0, src, tgt, T)
    setup.config = setup.config.replace(sampling={"point_neighbors": 6})
    assert open_pool(setup).dir == open_pool(load_train_config(_config(tmp_path))).dir
    own, _, _ = prepare_training_pair(train[0], 0, setup.config, setup.run)
    back = open_pool(setup).get("train", 0)
    assert own.point_neighbor_index is not None
    assert torch.equal(back.src.point_neighbor_index, own.point_neighbor_index)
