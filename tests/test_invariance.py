"""Rotation invariance by design (the paper's central claim), for the whole pipeline.

Untrained (seeded random) weights; real data. For random rotations of both inputs,
including near-180° ones, every descriptor and the correspondence set must equal the
unrotated run's. Tolerance: relative difference ≤ 1e-4 in float64 (observed ~1e-12) with identical
correspondence sets; in float32 ≤ 1e-3 with correspondence sets agreeing to a Jaccard
index ≥ 0.98 (float32 rounding can flip a near-tie in a row/column maximum).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from riga.geometry.io import load_cloud
from riga.geometry.se3 import axis_angle_to_matrix, make_transform, random_rotation
from riga.config import RigaConfig
from riga.model.frame import prepare_frame
from riga.model.riga import RIGA


def _run(model, cfg, src, tgt, dtype):
    frames = []
    for cloud, name in ((src, "source"), (tgt, "target")):
        frames.append(prepare_frame(cloud, cfg, name).frame.to(dtype=dtype))
    with torch.no_grad():
        out = model(*frames)
    return out


def _rel(a, b):
    return float((a - b).abs().max() / a.abs().max().clamp_min(1e-30))


def _rotations(seed):
    rng = np.random.default_rng(seed)
    near_pi = axis_angle_to_matrix(rng.normal(size=3), np.pi - 1e-3)
    exact_pi = axis_angle_to_matrix(rng.normal(size=3), np.pi)
    return [random_rotation(rng), near_pi if seed % 2 else exact_pi]


def _check(cfg, src, tgt, dtype, tol, seed=0, min_jaccard=1.0):
    torch.manual_seed(0)
    # random (non-identity) attention residuals, and at least two blocks even where the
    # preset has none, so the attention path always takes part in the check
    cfg = cfg.replace(network={"zero_init_residual": False, "num_blocks": max(cfg.network.num_blocks, 2)})
    model = RIGA.from_config(cfg).to(dtype).eval()
    base = _run(model, cfg, src, tgt, dtype)
    base_corr = set(zip(base.src_rows.tolist(), base.tgt_rows.tolist()))
    assert len(base_corr) > 0
    for Rs, Rt in zip(_rotations(seed), _rotations(seed + 100)[::-1]):
        out = _run(model, cfg, src.transformed(make_transform(Rs, np.zeros(3))),
                   tgt.transformed(make_transform(Rt, np.zeros(3))), dtype)
        for a, b in ((base.src, out.src), (base.tgt, out.tgt)):
            assert _rel(a.local, b.local) <= tol
            assert _rel(a.structural, b.structural) <= tol
            assert _rel(a.node, b.node) <= tol
            assert _rel(a.point, b.point) <= tol
            assert _rel(a.point_proj, b.point_proj) <= tol
        corr = set(zip(out.src_rows.tolist(), out.tgt_rows.tolist()))
        if min_jaccard == 1.0:
            assert corr == base_corr
        else:  # float32: a near-tie in an argmax may flip
            assert len(corr & base_corr) / len(corr | base_corr) >= min_jaccard


@pytest.fixture(scope="module")
def fragments(data_root):
    # every second point of two real fragments (~9.5k points each) keeps the test fast
    d = data_root / "3dmatch" / "fragments" / "7-scenes-redkitchen"
    return tuple(load_cloud(d / f).select(slice(0, None, 2)) for f in ("cloud_bin_0.pth", "cloud_bin_5.pth"))


def _bunny(data_root, seed):
    c = load_cloud(data_root / "objects" / "scanned-and-cad-models" / "stanford-bunny.obj", mesh_samples=2000,
                   seed=seed)
    p = c.points - c.points.mean(0)
    return type(c)(p / np.linalg.norm(p, axis=1).max())


@pytest.mark.slow
def test_fragment_float64(fragments):
    cfg = RigaConfig.preset("indoor").replace(sampling={"voxel_size": 0.0})
    _check(cfg, *fragments, torch.float64, 1e-4)


@pytest.mark.slow
def test_fragment_paper_global_signature_float64(fragments):
    # all other nodes in the global signature (the paper's rule), smaller clouds for speed
    cfg = RigaConfig.preset("indoor").replace(sampling={"voxel_size": 0.0, "global_partners": None,
                                                        "num_nodes": 128})
    src, tgt = (c.select(slice(0, None, 2)) for c in fragments)
    _check(cfg, src, tgt, torch.float64, 1e-4, seed=3)


@pytest.mark.slow
def test_fragment_float32(fragments):
    cfg = RigaConfig.preset("indoor").replace(sampling={"voxel_size": 0.0})
    _check(cfg, *fragments, torch.float32, 1e-3, seed=1, min_jaccard=0.98)


def test_object_float64(data_root):
    # object preset: normals oriented away from the centroid (intrinsic rule); two
    # different surface samples of the bunny, the second one moved
    cfg = RigaConfig.preset("object")
    rng = np.random.default_rng(5)
    other = _bunny(data_root, 1).transformed(make_transform(random_rotation(rng), rng.normal(size=3)))
    _check(cfg, _bunny(data_root, 0), other, torch.float64, 1e-4, seed=2)


def test_orientation_toward_fixed_world_point_would_break_invariance(fragments):
    """Control: the test above can fail. Orienting normals toward a fixed world point
    after rotating (instead of the sensor moved with the cloud) changes descriptors."""
    cfg = RigaConfig.preset("indoor").replace(sampling={"voxel_size": 0.0})
    src = fragments[0]
    torch.manual_seed(0)
    model = RIGA.from_config(cfg).double().eval()

    def local(cloud):
        frame = prepare_frame(cloud, cfg, "source").frame
        with torch.no_grad():
            return model.local_descriptors(frame)

    R = axis_angle_to_matrix(np.array([1.0, 0.0, 0.0]), 2.5)
    moved = src.transformed(make_transform(R, np.array([0.5, -2.0, 1.0])))
    assert _rel(local(src), local(moved)) < 1e-8  # sensor moved with the cloud: invariant
    assert _rel(local(src), local(moved.with_sensor(np.zeros(3)))) > 1e-2  # fixed world point: not
