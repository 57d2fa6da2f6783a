"""Training pairs from two different real views under self-made labels (data kind real-views)."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from riga.data.real_views import RealViewPairs, cut_view_pair, default_labels, read_labels
from riga.errors import InputError
from riga.training.config import DataConfig


def _min_share(src: np.ndarray, tgt: np.ndarray, T: np.ndarray, radius: float = 0.03) -> float:
    """The overlap cut_view_pair aims at, measured independently: the smaller of the two shares."""
    moved = src @ T[:3, :3].T + T[:3, 3]
    a = np.isfinite(cKDTree(tgt).query(moved, distance_upper_bound=radius)[0]).mean()
    b = np.isfinite(cKDTree(moved).query(tgt, distance_upper_bound=radius)[0]).mean()
    return float(min(a, b))


def _two_views(seed: int = 0):
    """Two samplings of one wavy wall 4 m wide, the second seen in its own frame."""
    rng = np.random.default_rng(seed)
    def wall(n):
        xy = rng.uniform(-2.0, 2.0, (n, 2))
        return np.c_[xy, 2.0 + 0.1 * np.sin(3 * xy[:, 0]) * np.cos(2 * xy[:, 1])]
    a, b = wall(40000), wall(40000)
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec([0.2, -0.4, 0.3]).as_matrix()
    T[:3, 3] = [0.3, -0.2, 0.5]
    a_in_own = (a - T[:3, 3]) @ T[:3, :3]  # a = T a_own
    return a_in_own, b, T


@pytest.mark.parametrize("overlap", [0.15, 0.35, 0.6])
def test_cut_reaches_the_wished_overlap_and_keeps_the_label(overlap):
    src_view, tgt_view, T = _two_views()
    src, tgt, reached = cut_view_pair(src_view, tgt_view, T, np.random.default_rng(3), overlap, region_radius=1.8,
                                      min_points=2000)
    assert -0.005 < reached - overlap < 0.03, (reached, overlap)
    assert abs(_min_share(src, tgt, T) - reached) < 1e-12  # the reported overlap is the pair's own
    # the cut only selects points: every returned point is one of its view's
    assert np.all(cKDTree(src_view).query(src)[0] == 0) and np.all(cKDTree(tgt_view).query(tgt)[0] == 0)
    assert min(len(src), len(tgt)) >= 2000


def test_cut_refuses_views_that_do_not_overlap_and_bad_overlaps():
    src_view, tgt_view, T = _two_views()
    far = T.copy()
    far[:3, 3] += 50.0
    with pytest.raises(InputError, match="do not overlap"):
        cut_view_pair(src_view, tgt_view, far, np.random.default_rng(0), 0.3)
    with pytest.raises(InputError, match="overlap must be"):
        cut_view_pair(src_view, tgt_view, T, np.random.default_rng(0), 0.0)
    with pytest.raises(InputError, match="no cut"):
        cut_view_pair(src_view[:500], tgt_view[:500], T, np.random.default_rng(0), 0.3, min_points=3000)


def test_read_labels_refuses_malformed_files(tmp_path):
    with pytest.raises(InputError, match="not found"):
        read_labels(tmp_path / "none.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(InputError, match="cannot read"):
        read_labels(bad)
    bad.write_text(json.dumps({"pairs": []}))
    with pytest.raises(InputError, match="no 'pairs'"):
        read_labels(bad)
    bad.write_text(json.dumps({"pairs": [{"source": "a.pcd", "target": "b.pcd"}]}))
    with pytest.raises(InputError, match="numeric transform"):
        read_labels(bad)
    scaled = (2.0 * np.eye(4)).tolist()
    scaled[3][3] = 1.0
    bad.write_text(json.dumps({"pairs": [{"source": "a.pcd", "target": "b.pcd", "transform": scaled}]}))
    with pytest.raises(InputError, match="not a 4x4 rigid motion"):
        read_labels(bad)
    mirror = np.diag([-1.0, 1.0, 1.0, 1.0]).tolist()
    bad.write_text(json.dumps({"pairs": [{"source": "a.pcd", "target": "b.pcd", "transform": mirror}]}))
    with pytest.raises(InputError, match="rigid"):
        read_labels(bad)


def test_shipped_labels_close_their_loops():
    """Three views a, b, c of one room: T_ac⁻¹ T_bc T_ab is the identity up to the labels' error.
    Each label was made independently, so this bounds their accuracy (measured: ≤ 0.72°, ≤ 28 mm)."""
    labels = {(p["source"], p["target"]): p["transform"] for p in read_labels(default_labels())}
    assert len(labels) >= 13
    views = sorted({v for k in labels for v in k if v.startswith("pcl-pairwise-kinect/")})
    assert len(views) == 5
    for a, b, c in itertools.combinations(views, 3):
        E = np.linalg.inv(labels[(a, c)]) @ labels[(b, c)] @ labels[(a, b)]
        assert np.degrees(Rotation.from_matrix(E[:3, :3]).magnitude()) < 1.0
        assert np.linalg.norm(E[:3, 3]) < 0.04


@pytest.mark.slow
def test_real_view_pairs_are_deterministic_moved_and_cut_to_their_overlap(data_root):
    from riga.training.datasets import build_datasets

    train, val = build_datasets(DataConfig(kind="real-views", root=str(data_root / "train-real"), train_pairs=5,
                                           val_pairs=2, seed=4, options={"overlap_range": [0.1, 0.6]}))
    assert len(train) == 5 and len(val) == 2
    a, b = train[1], train[1]
    assert np.array_equal(a.source.points, b.source.points) and np.array_equal(a.transform, b.transform)
    named = {v for p in read_labels(default_labels()) for v in (p["source"], p["target"])}
    for i in range(5):
        p = train[i]
        src_name, tgt_name = p.name.split(":", 1)[1].split("->")
        assert src_name in named and tgt_name in named and src_name != tgt_name
        R = p.transform[:3, :3]
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-9)
        # the sensor moves with the source: in the target frame it is the source view's origin,
        # which differs from the target's (two viewpoints)
        s_in_t = p.transform[:3, :3] @ p.source.sensor + p.transform[:3, 3]
        assert np.allclose(p.target.sensor, 0.0)
        assert np.linalg.norm(s_in_t) > 1e-3 or "grabber" in src_name
        reached = _min_share(p.source.points, p.target.points, p.transform)
        assert abs(reached - p.meta["overlap"]) < 1e-9
        assert -0.005 < reached - p.meta["wished"] < 0.05, (i, reached, p.meta)
        assert 0.1 - 0.005 <= reached <= 0.6 + 0.05
    assert not np.array_equal(val[0].source.points, train[0].source.points)
    with pytest.raises(InputError, match="not found"):
        RealViewPairs(root=data_root / "train-real" / "pcl-single-views")
    with pytest.raises(InputError, match="overlap_range"):
        RealViewPairs(root=data_root / "train-real", overlap_range=(0.5, 0.2))
