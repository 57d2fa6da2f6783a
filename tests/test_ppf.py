"""Point pair features against a hand-worked example (paper Eq. 2–3, 6)."""

import math

import numpy as np
import pytest
import torch

from riga.geometry.ppf import (
    global_partner_index,
    global_ppf_signature,
    local_ppf_signature,
    nearest_partner_index,
    point_pair_features,
    vector_angle,
)


def test_ppf_hand_worked_example():
    # x_i = origin with normal +z; x_u = (1, 0, 1) with normal +x.
    # d = (1, 0, 1), |d| = sqrt(2); angle(n_i, d) = 45°, angle(n_u, d) = 45°, angle(n_i, n_u) = 90°.
    p_i = torch.tensor([0.0, 0.0, 0.0], dtype=torch.float64)
    n_i = torch.tensor([0.0, 0.0, 1.0], dtype=torch.float64)
    p_u = torch.tensor([1.0, 0.0, 1.0], dtype=torch.float64)
    n_u = torch.tensor([1.0, 0.0, 0.0], dtype=torch.float64)
    f = point_pair_features(p_i, n_i, p_u, n_u)
    assert f.tolist() == pytest.approx([math.sqrt(2), math.pi / 4, math.pi / 4, math.pi / 2], abs=1e-12)
    # second example: x_u = (0, 2, 0), n_u = -z: d ⟂ n_i, anti-parallel normals
    f2 = point_pair_features(p_i, n_i, torch.tensor([0.0, 2.0, 0.0], dtype=torch.float64), -n_i)
    assert f2.tolist() == pytest.approx([2.0, math.pi / 2, math.pi / 2, math.pi], abs=1e-12)


def test_angles_in_range_and_self_pairs_finite():
    g = torch.Generator().manual_seed(0)
    a = torch.randn(1000, 3, generator=g, dtype=torch.float64)
    b = torch.randn(1000, 3, generator=g, dtype=torch.float64)
    ang = vector_angle(a, b)
    assert (ang >= 0).all() and (ang <= math.pi).all()
    # atan2 agrees with arccos of the normalised dot product
    ref = torch.arccos((a * b).sum(-1) / a.norm(dim=-1) / b.norm(dim=-1))
    assert torch.allclose(ang, ref, atol=1e-6)
    pts = torch.randn(50, 3, generator=g, dtype=torch.float64)
    nrm = torch.nn.functional.normalize(torch.randn(50, 3, generator=g, dtype=torch.float64), dim=-1)
    f = point_pair_features(pts, nrm, pts, nrm)  # every point paired with itself
    assert torch.isfinite(f).all()
    assert torch.all(f[:, :3] == 0)  # zero distance, atan2(0, 0) = 0


def test_ppf_invariant_to_rigid_motion():
    rng = np.random.default_rng(1)
    from riga.geometry.se3 import random_rotation

    R = torch.as_tensor(random_rotation(rng))
    t = torch.as_tensor(rng.normal(size=3))
    p = torch.as_tensor(rng.normal(size=(100, 3)))
    n = torch.nn.functional.normalize(torch.as_tensor(rng.normal(size=(100, 3))), dim=-1)
    f = point_pair_features(p[:1], n[:1], p, n)
    g = point_pair_features(p[:1] @ R.T + t, n[:1] @ R.T, p @ R.T + t, n @ R.T)
    assert torch.allclose(f, g, atol=1e-10)


def test_local_and_global_signature_shapes():
    pts = torch.randn(30, 3, dtype=torch.float64)
    nrm = torch.nn.functional.normalize(torch.randn(30, 3, dtype=torch.float64), dim=-1)
    node = torch.tensor([0, 5, 9])
    sup = torch.randint(0, 30, (3, 7))
    assert local_ppf_signature(pts, nrm, node, sup).shape == (3, 7, 4)
    full = global_partner_index(6, None)
    assert full.shape == (6, 5)
    for i in range(6):  # all other nodes, never the node itself
        assert sorted(full[i].tolist()) == [j for j in range(6) if j != i]
    cheap = global_partner_index(10, 4)
    assert cheap.shape == (10, 4)
    for i in range(10):
        row = cheap[i].tolist()
        assert i not in row and len(set(row)) == 4 and max(row) <= 4  # from the FPS prefix
    sig = global_ppf_signature(pts[:10], nrm[:10], cheap)
    assert sig.shape == (10, 4, 4) and torch.isfinite(sig).all()
    assert (sig[..., 0] > 0).all()  # no self pair


def test_coincident_pair_is_exactly_zero_despite_rounding():
    """A point paired with a copy of itself that differs by rounding noise (1e-16) gets
    the self-pair PPF (0, 0, 0, angle of the normals), not angles of the noise direction."""
    p = torch.tensor([[1.0, 2.0, 3.0]], dtype=torch.float64)
    n = torch.nn.functional.normalize(torch.tensor([[0.3, -0.2, 0.9]], dtype=torch.float64), dim=-1)
    q = p + torch.tensor([[2.2e-16, -4.4e-16, 0.0]], dtype=torch.float64)
    f = point_pair_features(p, n, q, n)
    assert torch.equal(f[0, :3], torch.zeros(3, dtype=torch.float64))
    assert abs(float(f[0, 3])) < 1e-12  # identical normals
    # a real neighbour 1e-6 away keeps its geometry
    g = point_pair_features(p, n, p + torch.tensor([[1e-6, 0.0, 0.0]], dtype=torch.float64), n)
    assert abs(float(g[0, 0]) - 1e-6) < 1e-12 and float(g[0, 1]) > 0.1


def test_nearest_partners_are_the_k_nearest_other_nodes_and_move_with_the_frame():
    from riga.errors import InputError
    from riga.geometry.se3 import random_rotation

    rng = np.random.default_rng(3)
    x = rng.normal(size=(40, 3))
    idx = nearest_partner_index(torch.as_tensor(x), 5).numpy()
    d = np.linalg.norm(x[:, None] - x[None], axis=-1)
    np.fill_diagonal(d, np.inf)
    assert idx.shape == (40, 5)
    assert np.array_equal(idx, np.argsort(d, axis=1)[:, :5])  # brute force, nearest first
    assert not np.any(idx == np.arange(40)[:, None])
    moved = x @ random_rotation(rng).T + rng.normal(size=3)
    assert np.array_equal(nearest_partner_index(torch.as_tensor(moved), 5).numpy(), idx)
    for k in (0, 40):
        with pytest.raises(InputError, match="nearest partners"):
            nearest_partner_index(torch.as_tensor(x), k)
