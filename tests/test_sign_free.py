"""Sign-free PPFs (network.ppf_encoding "sign-free"): blind to every normal's sign, so the
descriptors stay invariant under any rigid motion of a cloud given without its sensor."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from riga.errors import InputError
from riga.geometry.cloud import PointCloud
from riga.geometry.ppf import point_pair_features, sign_free_features
from riga.geometry.se3 import random_rotation
from riga.model.frame import prepare_frame
from riga.model.riga import RIGA

from _shapes import bumpy_sphere

ROOT = Path(__file__).resolve().parents[1]
TINY = ROOT / "tests" / "fixtures" / "train-tiny.yaml"


def _vectors(rng, n):
    v = rng.normal(size=(n, 3))
    return torch.as_tensor(v / np.linalg.norm(v, axis=1, keepdims=True))


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000))
def test_no_flip_of_either_normal_changes_the_features(seed):
    rng = np.random.default_rng(seed)
    p, q = torch.as_tensor(rng.normal(size=(64, 3))), torch.as_tensor(rng.normal(size=(64, 3)))
    n, m = _vectors(rng, 64), _vectors(rng, 64)
    ref = sign_free_features(point_pair_features(p, n, q, m))
    assert ref.shape == (64, 5)
    sx = torch.as_tensor(rng.choice([-1.0, 1.0], size=(64, 1)))
    sy = torch.as_tensor(rng.choice([-1.0, 1.0], size=(64, 1)))
    flipped = sign_free_features(point_pair_features(p, n * sx, q, m * sy))
    assert torch.allclose(ref, flipped, atol=1e-12)
    signed = point_pair_features(p, n * sx, q, m * sy)
    if bool(((sx < 0) | (sy < 0)).any()):  # the paper's angles do change
        assert not torch.allclose(signed, point_pair_features(p, n, q, m), atol=1e-6)


def test_the_cosine_product_keeps_what_folding_drops():
    """Two normal pairs at the same folded angles (60°, 60° to d, 75.5° between them) but
    twisted differently about d, which no flip relates: only c tells them apart, and it does."""
    p = torch.zeros(1, 3, dtype=torch.float64)
    q = torch.tensor([[1.0, 0.0, 0.0]], dtype=torch.float64)
    h = 3 ** 0.5 / 2
    n = torch.tensor([[0.5, h, 0.0]], dtype=torch.float64)
    a = torch.tensor([[0.5, 0.0, h]], dtype=torch.float64)  # cos θ12 = +1/4
    c = -2 / 3
    b = torch.tensor([[0.5, h * c, h * (1 - c * c) ** 0.5]], dtype=torch.float64)  # cos θ12 = -1/4
    fa, fb = sign_free_features(point_pair_features(p, n, q, a)), sign_free_features(point_pair_features(p, n, q, b))
    assert torch.allclose(fa[..., :4], fb[..., :4], atol=1e-12)
    assert abs(float(fa[0, 4]) - 1 / 16) < 1e-12 and abs(float(fb[0, 4]) + 1 / 16) < 1e-12


def _config(encoding: str):
    from riga.training.config import load_train_config

    cfg = load_train_config(TINY).config
    return cfg.replace(network={"ppf_encoding": encoding}, sampling={"normal_orientation": "sensor"}).validate()


def _cloud(n: int = 500, seed: int = 0) -> np.ndarray:
    return bumpy_sphere(n, seed)[0]


def _node_descriptors(model, cfg, points: np.ndarray) -> torch.Tensor:
    f = prepare_frame(PointCloud(points), cfg).frame  # no sensor: the cloud's origin
    with torch.no_grad():
        return model.describe(f, f)[0].node


@pytest.mark.parametrize("shift", [0.7, 1.0])
def test_moved_cloud_without_sensor_keeps_its_sign_free_descriptors(shift):
    """A cloud moved by a rotation and up to 1 m, given without its sensor, gets differently
    signed normals (the origin rule sees it from elsewhere). Sign-free descriptors do not
    change; the paper's signed ones do."""
    pts = 0.5 * _cloud()  # a closed surface of radius 0.5 about its origin
    R = random_rotation(np.random.default_rng(4))
    t = np.array([1.0, -0.5, 0.8])
    moved = pts @ R.T + shift * t / np.linalg.norm(t)  # the origin now lies outside it
    change = {}
    for enc in ("signed", "sign-free"):
        cfg = _config(enc)
        torch.manual_seed(0)
        model = RIGA.from_config(cfg).double().eval()
        a, b = _node_descriptors(model, cfg, pts), _node_descriptors(model, cfg, moved)
        change[enc] = float((a - b).norm() / a.norm())
    assert change["sign-free"] < 1e-6, change
    assert change["signed"] > 0.05, change


def test_unknown_encoding_is_refused():
    with pytest.raises(InputError, match="ppf_encoding"):
        _config("unsigned")
