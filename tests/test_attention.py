"""Attention blocks (paper Eq. 8-11): zero-initialised residuals start as the identity and still learn."""

import torch

from riga.model.attention import GlobalContext


def _inputs(seed=0):
    g = torch.Generator().manual_seed(seed)
    return torch.randn(30, 32, generator=g, dtype=torch.float64), torch.randn(25, 32, generator=g, dtype=torch.float64)


def test_zero_init_residual_is_identity_and_has_gradient():
    torch.manual_seed(0)
    ctx = GlobalContext(32, blocks=3, heads=4, zero_init=True).double()
    dx, dy = _inputs()
    ox, oy = ctx(dx, dy)
    assert torch.equal(ox, dx) and torch.equal(oy, dy)
    (ox.square().sum() + oy.square().sum()).backward()
    last = ctx.blocks[-1].inter.mlp[-1].weight.grad
    assert last is not None and float(last.abs().max()) > 1e-3  # the residual can grow from zero


def test_random_init_residual_changes_descriptors_and_mixes_frames():
    torch.manual_seed(0)
    ctx = GlobalContext(32, blocks=2, heads=4, zero_init=False).double()
    dx, dy = _inputs()
    with torch.no_grad():
        ox, oy = ctx(dx, dy)
        ox2, _ = ctx(dx, dy + 1.0)
    assert float((ox - dx).abs().max()) > 1e-2
    # inter-frame attention: changing Y changes X's output
    assert float((ox2 - ox).abs().max()) > 1e-3
