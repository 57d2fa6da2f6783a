"""FPFH fused with RIGA's descriptors (riga.registration.fusion) and its switches
``policies.fpfh_matches.fusion``, ``policies.fpfh_matches.points`` and ``matching.coarse_to_fine``.

Tolerances: the chunked mutual nearest neighbours must equal SciPy's KD-tree matches exactly
(rows) and their Lowe ratios to 1e-5 (float32 products against float64 distances); the fused
matches of a scan against a moved copy of itself are invariant, so more than half land within
one voxel of the truth (FPFH alone: ~0.9 in tests/test_fpfh.py); λ = 0 shares at least 98 %
of the matches of unit-length FPFH by SciPy's KD-tree (float32 near-ties).
"""

from __future__ import annotations


import numpy as np
import pytest
import torch

from riga.errors import InputError
from riga.geometry.fpfh import fpfh_features, mutual_matches
from riga.geometry.se3 import transform_points
from riga.config import RigaConfig
from riga.model.weights import shipped_weights
from riga.registration.fusion import fused_features, mutual_nearest
from riga.pipeline import Registrator


def test_mutual_nearest_equals_the_kd_tree_matches():
    rng = np.random.default_rng(0)
    fs = rng.normal(size=(700, 12))
    ft = np.concatenate([fs[:300] + 0.05 * rng.normal(size=(300, 12)), rng.normal(size=(450, 12))])
    si, ti, ratio = mutual_matches(fs, ft)
    a, b, r = mutual_nearest(torch.as_tensor(fs, dtype=torch.float32), torch.as_tensor(ft, dtype=torch.float32),
                             chunk=128)  # several chunks, and a last one that is short
    assert len(si) > 250
    assert np.array_equal(a.numpy(), si) and np.array_equal(b.numpy(), ti)
    assert np.allclose(r.numpy(), ratio, atol=1e-5)


def test_one_way_nearest_gives_every_source_row_its_nearest_target():
    rng = np.random.default_rng(1)
    fs, ft = torch.as_tensor(rng.normal(size=(300, 6))), torch.as_tensor(rng.normal(size=(200, 6)))
    a, b, r = mutual_nearest(fs, ft, chunk=64, mutual=False)
    d = torch.cdist(fs, ft)
    two = d.topk(2, dim=1, largest=False).values
    assert torch.equal(a, torch.arange(300)) and torch.equal(b, d.argmin(1))
    assert torch.allclose(r, 1 - two[:, 0] / two[:, 1], atol=1e-9)
    assert len(mutual_nearest(fs, ft)[0]) < 300  # the mutual ones are fewer


def test_mutual_nearest_of_too_few_rows_is_empty_and_bad_shapes_are_refused():
    a, b, r = mutual_nearest(torch.zeros(0, 4), torch.ones(5, 4))
    assert len(a) == len(b) == len(r) == 0
    assert len(mutual_nearest(torch.ones(3, 4), torch.ones(1, 4))[0]) == 0
    with pytest.raises(InputError, match="features"):
        mutual_nearest(torch.ones(3, 4), torch.ones(3, 5))


def test_fused_features_weight_the_riga_block():
    f = torch.tensor([[3.0, 4.0], [0.0, 0.0]])
    r = torch.tensor([[0.0, 2.0, 0.0], [1.0, 0.0, 0.0]])
    x = fused_features(f, r, 0.5)
    assert x.shape == (2, 5)
    assert torch.allclose(x[0], torch.tensor([0.6, 0.8, 0.0, 0.5, 0.0]))
    assert torch.allclose(x[1], torch.tensor([0.0, 0.0, 0.5, 0.0, 0.0]))  # a zero FPFH row stays zero
    assert torch.equal(fused_features(f, r, 0.0)[:, 2:], torch.zeros(2, 3))
    with pytest.raises(InputError, match=">= 0"):
        fused_features(f, r, -1.0)
    with pytest.raises(InputError, match="rows"):
        fused_features(f, r[:1], 1.0)


def _fused(**m):
    cfg = RigaConfig.preset("indoor").replace(matching={"fpfh_matches": 400, "consensus_candidates": 0, **m})
    return Registrator(cfg, weights=shipped_weights("indoor"))


@pytest.mark.slow
def test_fused_matches_of_a_moved_copy_are_mostly_right(moved_scan):
    src, tgt, T = moved_scan
    res = _fused(fpfh_fusion=0.5, coarse_to_fine=False).register(src, tgt, icp=False)
    assert res.info["fpfh_matches"] == len(res.correspondences) <= 400
    assert len(res.correspondences) > 200
    a, b = src.points[res.correspondences[:, 0]], tgt.points[res.correspondences[:, 1]]
    right = np.linalg.norm(transform_points(T, a) - b, axis=1) < 0.025
    assert right.mean() > 0.5
    assert np.abs(res.transformation - T).max() < 0.02
    assert "fpfh_s" in res.timings.stages


@pytest.mark.slow
def test_fusion_weight_zero_is_normalised_fpfh_and_a_weight_changes_the_matches(moved_scan):
    src, tgt, _ = moved_scan
    every = {"coarse_to_fine": False, "fpfh_matches": 100000, "fpfh_points": 100000}  # all matches, all points
    zero = _fused(**every).register(src, tgt, icp=False)
    fused = _fused(**every, fpfh_fusion=2.0).register(src, tgt, icp=False)
    sp, tp = zero.prepared
    unit = lambda f: f / np.maximum(np.linalg.norm(f, axis=1, keepdims=True), 1e-12)  # noqa: E731
    si, ti, _ = mutual_matches(unit(fpfh_features(sp.points, sp.normals, 0.025)),
                               unit(fpfh_features(tp.points, tp.normals, 0.025)))
    key = lambda c: set(map(tuple, np.asarray(c).tolist()))  # noqa: E731
    kd = key(np.stack([sp.rows[si], tp.rows[ti]], 1))
    # λ = 0 is mutual nearest neighbours of unit FPFH, up to float32 near-ties
    assert len(kd & key(zero.correspondences)) >= 0.98 * len(kd)
    assert len(key(fused.correspondences) & key(zero.correspondences)) < 0.8 * len(fused.correspondences)


@pytest.mark.slow
def test_fpfh_points_bounds_the_matched_rows_and_is_deterministic(moved_scan):
    src, tgt, _ = moved_scan
    reg = _fused(coarse_to_fine=False, fpfh_fusion=0.5, fpfh_points=1500)
    a, b = reg.register(src, tgt, icp=False), reg.register(src, tgt, icp=False)
    assert np.array_equal(a.correspondences, b.correspondences)
    sp, _ = a.prepared
    assert len(np.unique(a.correspondences[:, 0])) <= 1500 < len(sp.points)


@pytest.mark.slow
def test_coarse_to_fine_on_keeps_rigas_matches_first(moved_scan):
    src, tgt, _ = moved_scan
    riga = Registrator(RigaConfig.preset("indoor").replace(matching={"consensus_candidates": 0}),
                       weights=shipped_weights("indoor")).register(src, tgt, icp=False)
    both = _fused(fpfh_fusion=0.5).register(src, tgt, icp=False)
    k = len(riga.correspondences)
    assert np.array_equal(both.correspondences[:k], riga.correspondences)
    assert both.info["fpfh_matches"] == len(both.correspondences) - k > 0


@pytest.mark.parametrize("m, msg", [
    ({"fusion": 0.5}, "fpfh_matches.fusion > 0 needs count > 0"),
    ({"count": 10, "fusion": -1.0}, "fpfh_matches.fusion must be a number >= 0"),
    ({"count": 10, "points": -5}, "fpfh_matches.points must be an integer >= 0"),
    ({"only": True}, "fpfh_matches.only needs count > 0"),
    ({"count": 10, "only": "no"}, "fpfh_matches.only has the wrong type"),
])
def test_fusion_settings_are_checked(m, msg):
    with pytest.raises(InputError, match=msg):
        RigaConfig.preset("indoor").replace(policies={"fpfh_matches": m}).validate()
