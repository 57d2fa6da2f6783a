"""The fine level's per-point PPF features (network.point_features "interpolated+ppf"):
point neighbourhoods, invariance, growing from weights without Ψf, fine-only training,
and what it learns."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from riga.errors import InputError, WeightsError
from riga.geometry.se3 import random_rotation
from riga.config import RigaConfig
from riga.model.frame import group, point_neighbors
from riga.model.riga import RIGA
from riga.model.weights import load_weights, save_weights

from _shapes import TINY, bumpy_sphere, tiny_config


def _ppf_config(base: RigaConfig, k: int = 8) -> RigaConfig:
    return base.replace(sampling={"point_neighbors": k}, network={"point_features": "interpolated+ppf"}).validate()


def test_point_neighbors_exclude_self_and_move_with_the_cloud():
    pts, _ = bumpy_sphere(300)
    idx = point_neighbors(pts, 8)
    assert idx.shape == (300, 8)
    assert not (idx == np.arange(300)[:, None]).any()
    d = np.linalg.norm(pts[idx] - pts[:, None], axis=2)
    brute = np.sort(np.linalg.norm(pts[:, None] - pts[None], axis=2), 1)[:, 1:9]
    assert np.allclose(d, brute)
    # a voxel grid is full of exact ties; a rotated, translated copy gets the same rows
    g = np.stack(np.meshgrid(*[np.arange(7.0)] * 3, indexing="ij"), -1).reshape(-1, 3) * 0.025
    R = random_rotation(np.random.default_rng(1))
    moved = g @ R.T + np.array([0.4, -1.0, 2.0])
    assert np.array_equal(point_neighbors(g, 10), point_neighbors(moved, 10))
    # duplicates of a point may push it out of its own k + 1: still k other rows
    dup = np.concatenate([pts[:20], pts[:20], pts[:20]])
    idx = point_neighbors(dup, 4)
    assert idx.shape == (60, 4) and not (idx == np.arange(60)[:, None]).any()


def test_point_features_need_neighbourhoods():
    base = tiny_config()
    with pytest.raises(InputError, match="point_neighbors"):
        base.replace(network={"point_features": "interpolated+ppf"}).validate()
    with pytest.raises(InputError, match="point_features"):
        base.replace(network={"point_features": "ppf-only"}).validate()
    cfg = _ppf_config(base)
    model = RIGA.from_config(cfg)
    pts, nrm = bumpy_sphere()
    bare = group(pts, nrm, base.sampling, base.matching)  # grouped without point neighbours
    with pytest.raises(InputError, match="point_neighbors"):
        model.describe(bare, bare)


def test_point_features_are_invariant_and_start_as_the_paper_path():
    base = tiny_config()
    cfg = _ppf_config(base)
    torch.manual_seed(0)
    paper = RIGA.from_config(base).double()
    torch.manual_seed(0)
    model = RIGA.from_config(cfg).double()
    model.load_state_dict(paper.state_dict(), strict=False)
    pts, nrm = bumpy_sphere()
    f = group(pts, nrm, cfg.sampling, cfg.matching, dtype=torch.float64)
    assert f.point_neighbor_index is not None and f.point_neighbor_index.shape == (len(pts), 8)
    with torch.no_grad():
        a, _ = paper.describe(f, f)
        b, _ = model.describe(f, f)
        assert torch.equal(a.point_proj, b.point_proj)  # Ψf's last layer starts at zero
        torch.nn.init.normal_(model.point_net.out.weight, std=0.3)
        c, _ = model.describe(f, f)
        assert float((c.point_proj - a.point_proj).abs().max()) > 1e-3  # now it acts
        R = random_rotation(np.random.default_rng(3))
        g = group(pts @ R.T + 0.7, nrm @ R.T, cfg.sampling, cfg.matching, dtype=torch.float64)
        d, _ = model.describe(g, g)
    assert torch.allclose(c.point_proj, d.point_proj, atol=1e-9)


def test_weights_without_point_net_grow_into_it(tmp_path):
    base = tiny_config()
    cfg = _ppf_config(base)
    torch.manual_seed(0)
    paper = RIGA.from_config(base)
    path = save_weights(paper, tmp_path / "paper.safetensors", base)
    grown = RIGA.from_config(cfg)
    with pytest.raises(WeightsError):
        load_weights(grown, path, cfg)  # not without asking
    load_weights(grown, path, cfg, allow_new_blocks=True)
    pts, nrm = bumpy_sphere()
    f = group(pts, nrm, cfg.sampling, cfg.matching)
    with torch.no_grad():
        assert torch.equal(paper.describe(f, f)[0].point_proj, grown.describe(f, f)[0].point_proj)
    # weights with Ψf read point neighbourhoods of their own size: another size is refused
    torch.nn.init.normal_(grown.point_net.out.weight)
    own = save_weights(grown, tmp_path / "ppf.safetensors", cfg)
    load_weights(RIGA.from_config(cfg), own, cfg)
    other = _ppf_config(base, k=12)
    with pytest.raises(WeightsError, match="point_neighbors"):
        load_weights(RIGA.from_config(other), own, other)


def _tiny_setup(tmp_path: Path, features: str, steps: int):
    from riga.training.config import load_train_config

    raw = yaml.safe_load(TINY.read_text())
    raw["sampling"]["point_neighbors"] = 8
    raw["network"].update(point_features=features, num_blocks=0)
    raw["training"].update(trainable="fine", learning_rate=3e-3, batch_size=1)
    raw["data"].update(train_pairs=1, val_pairs=0)
    raw["run"].update(out_dir=str(tmp_path / features), max_steps=steps, val_every=0, checkpoint_every=0,
                      augment_rotation=False, quiet=True)
    p = tmp_path / f"{features}.yaml"
    p.write_text(yaml.safe_dump(raw))
    return load_train_config(p)


@pytest.mark.slow
def test_fine_only_training_leaves_the_node_descriptors_alone(tmp_path):
    from riga.training.datasets import build_datasets
    from riga.training.trainer import Trainer

    setup = _tiny_setup(tmp_path, "interpolated+ppf", 2)
    train, _ = build_datasets(setup.data)
    tr = Trainer(setup.config, train, None, run=setup.run, data=setup.data)
    before = {k: v.clone() for k, v in tr.model.state_dict().items()}
    for _ in range(2):
        tr.train_step([0], 0)
    after = tr.model.state_dict()
    changed = {k for k in before if not torch.equal(before[k], after[k])}
    tr.close()
    assert changed and all(k.startswith(("point_net.", "point_head.", "matcher.")) for k in changed), changed
    assert any(k.startswith("point_net.") for k in changed)


class _Crops:
    """One pair: two overlapping crops of one bumpy sphere, the source moved (shared points,
    so the fine level has exact answers)."""

    def __len__(self) -> int:
        return 1

    def __getitem__(self, i: int):
        from riga.data.pair import RegistrationPair
        from riga.geometry.cloud import PointCloud

        if i != 0:
            raise IndexError(i)
        rng = np.random.default_rng(5)
        P, _ = bumpy_sphere(1500, seed=5)
        src, tgt = P[P[:, 0] > -0.4], P[P[:, 0] < 0.4]
        T = np.eye(4)
        T[:3, :3] = random_rotation(rng)
        T[:3, 3] = [0.2, -0.1, 0.3]
        Ti = np.linalg.inv(T)
        return RegistrationPair(PointCloud(src @ Ti[:3, :3].T + Ti[:3, 3]), PointCloud(tgt), T, name="crops")


STEPS = 150
