"""Training pairs from real views (data kind real-crops) and mixed data sets, with their pool."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from riga.data.real_crops import DEFAULT_VIEWS, VALIDATION_VIEWS, MixedPairs, RealCropPairs, crop_pair
from riga.errors import InputError
from riga.training.config import DataConfig

TINY = Path(__file__).resolve().parents[1] / "tests" / "fixtures" / "train-tiny.yaml"


def _view(n: int = 20000, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-1.5, 1.5, (n, 2))
    return np.c_[xy, 2.0 + 0.1 * np.sin(3 * xy[:, 0]) + 0.05 * rng.normal(size=n)]


@pytest.mark.parametrize("overlap", [0.3, 0.6, 0.95])
def test_crop_pair_overlap_and_ground_truth(overlap):
    rng = np.random.default_rng(1)
    src, tgt, T = crop_pair(_view(), rng, overlap, region_radius=10.0, jitter=0.0, translation=1.0)
    assert np.linalg.norm(T[:3, 3]) <= 1.0 + 1e-12
    assert np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
    moved = src @ T[:3, :3].T + T[:3, 3]
    d, _ = cKDTree(tgt).query(moved)
    shared = float((d < 1e-9).mean())  # without jitter the shared points land exactly
    assert abs(shared - overlap) < 0.01, (shared, overlap)
    assert abs(len(src) - len(tgt)) <= 2


def test_crop_pair_keep_samples_each_crop_apart_and_keep_one_changes_nothing():
    view = _view()
    full = crop_pair(view, np.random.default_rng(2), 0.5, region_radius=10.0, jitter=0.0)
    same = crop_pair(view, np.random.default_rng(2), 0.5, region_radius=10.0, jitter=0.0, keep=1.0)
    assert all(np.array_equal(a, b) for a, b in zip(full, same))
    src, tgt, T = crop_pair(view, np.random.default_rng(2), 0.5, region_radius=10.0, jitter=0.0, keep=0.5)
    assert np.array_equal(T, full[2])  # the same cut and motion, drawn before the thinning
    assert abs(len(src) / len(full[0]) - 0.5) < 0.03 and abs(len(tgt) / len(full[1]) - 0.5) < 0.03
    d, _ = cKDTree(tgt).query(src @ T[:3, :3].T + T[:3, 3])
    # of the shared half of the points, each crop keeps its own half: a quarter of the source repeats
    assert abs(float((d < 1e-9).mean()) - 0.25) < 0.03
    with pytest.raises(InputError, match="keep"):
        RealCropPairs(root=Path(__file__).parent, views=(Path(__file__).name,), keep=0.0)


def test_crop_pair_refuses_a_view_without_a_dense_region():
    with pytest.raises(InputError, match="region"):
        crop_pair(_view(300), np.random.default_rng(0), 0.5, region_radius=0.1, min_points=1000)
    with pytest.raises(InputError, match="overlap"):
        crop_pair(_view(), np.random.default_rng(0), 0.0)


def test_real_crop_pairs_are_deterministic_and_validate_on_held_out_views(data_root):
    from riga.training.datasets import build_datasets

    train, val = build_datasets(DataConfig(kind="real-crops", root=str(data_root / "train-real"), train_pairs=6,
                                           val_pairs=2, seed=3))
    a, b = train[2], train[2]
    assert np.array_equal(a.source.points, b.source.points) and np.array_equal(a.transform, b.transform)
    # the sensor moves with the source: in the target frame it is the view's origin
    assert np.allclose(a.source.sensor @ a.transform[:3, :3].T + a.transform[:3, 3], 0.0, atol=1e-9)
    assert all(train[i].name.split(":", 1)[1] in DEFAULT_VIEWS for i in range(6))
    assert all(val[i].name.split(":", 1)[1] in VALIDATION_VIEWS for i in range(2))
    assert not set(DEFAULT_VIEWS) & set(VALIDATION_VIEWS)
    with pytest.raises(InputError, match="not found"):
        RealCropPairs(root=data_root / "train-real", views=("no-such-view.pcd",))


class _Named:
    def __init__(self, tag, n):
        self.tag, self.n = tag, n

    def __len__(self):
        return self.n

    def __getitem__(self, i):
        return (self.tag, i)


def test_mixed_pairs_follow_the_shares_deterministically():
    m = MixedPairs([_Named("a", 2000), _Named("b", 2000)], [3, 1], 2000, seed=5)
    tags = [m[i][0] for i in range(2000)]
    assert abs(tags.count("a") / 2000 - 0.75) < 0.04
    assert all(m[i] == (tags[i], i) for i in range(0, 2000, 97))
    assert [MixedPairs([_Named("a", 9), _Named("b", 9)], [3, 1], 9, 5).part_of(i) for i in range(9)] == \
        [m.part_of(i) for i in range(9)]
    with pytest.raises(InputError):
        MixedPairs([_Named("a", 5)], [1.0], 9)
    with pytest.raises(InputError):
        MixedPairs([_Named("a", 9), _Named("b", 9)], [1.0, -1.0], 9)


def test_a_mixed_pool_is_its_parts_pools(tmp_path, data_root):
    """A mixed run's pair i lives in the pool its own part's config names, so pairs prepared by
    a synthetic-only run are reused by the mixed run."""
    from riga.training.config import TrainRunConfig, TrainSetup, load_train_config
    from riga.training.datasets import build_datasets, prepare_training_pair
    from riga.training.pool import open_pool

    base = load_train_config(TINY)
    synth = DataConfig(kind="synthetic-object", train_pairs=6, val_pairs=0, seed=0)
    mixed = DataConfig(kind="mixed", train_pairs=6, val_pairs=0, seed=0, options={"parts": [
        {"kind": "synthetic-object", "share": 1.0},
        {"kind": "real-crops", "share": 1.0, "root": str(data_root / "train-real")}]})
    run = TrainRunConfig(pool_dir=str(tmp_path / "pool"))
    pool_s = open_pool(TrainSetup(base.config, synth, run))
    pool_m = open_pool(TrainSetup(base.config, mixed, run))
    train_m, _ = build_datasets(mixed)
    i = next(k for k in range(6) if train_m.part_of(k) == 0)
    assert pool_m.path("train", i) == pool_s.path("train", i)
    train_s, _ = build_datasets(synth)
    src, tgt, T = prepare_training_pair(train_s[i], i, base.config, run)
    pool_s.put("train", i, src, tgt, T)
    assert ("train", i) in pool_m and pool_m.get("train", i) is not None
    with pytest.raises(InputError, match="parts"):
        build_datasets(dataclasses.replace(mixed, options={}))
    # an option beside the parts (say one a config extended from a single data set) is refused,
    # not silently dropped
    stray = dataclasses.replace(mixed, options={**mixed.options, "overlap_range": [0.1, 0.5]})
    with pytest.raises(InputError, match="only options.parts.*overlap_range"):
        build_datasets(stray)
