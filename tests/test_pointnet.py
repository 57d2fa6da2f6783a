"""PointNet Ψ: order invariance, blindness to padding, and what max+mean pooling adds."""

from __future__ import annotations

import pytest
import torch

from riga.model.pointnet import PointNet


@pytest.mark.parametrize("norm", ["instance", "layer"])
@pytest.mark.parametrize("pool", ["max", "max+mean"])
def test_order_invariant_and_blind_to_padding(norm, pool):
    torch.manual_seed(0)
    net = PointNet(4, (16, 32), 8, norm, pool=pool).double().eval()
    x = torch.randn(3, 10, 4, dtype=torch.float64)
    mask = torch.ones(3, 10, dtype=torch.bool)
    mask[1, 7:] = False
    x[1, 7:] = x[1, 0]  # padding repeats a member, as the neighbourhood code does
    ref = net(x, mask)
    perm = torch.randperm(7)
    x2 = x.clone()
    x2[1, :7] = x[1, perm]
    x2[1, 7:] = 123.0  # whatever sits in padded slots must not matter
    out = net(x2, mask)
    assert torch.allclose(out, ref, atol=1e-12)
    assert torch.allclose(out.norm(dim=1), torch.ones(3, dtype=torch.float64))
    # and the padded set equals the same set given without padding
    alone = net(x[1:2, :7], None)
    assert torch.allclose(alone, ref[1:2], atol=1e-12)


def test_mean_pooling_sees_frequencies_that_max_cannot():
    # two sets with the same distinct members in different proportions: with a per-point
    # (layer) norm a max-pool gives identical descriptors, max+mean tells them apart
    torch.manual_seed(1)
    a, b = torch.randn(2, 4, dtype=torch.float64)
    mostly_b = torch.stack([a, b, b, b]).unsqueeze(0)
    mostly_a = torch.stack([a, a, a, b]).unsqueeze(0)
    for pool, differs in (("max", False), ("max+mean", True)):
        torch.manual_seed(2)
        net = PointNet(4, (16, 32), 8, "layer", pool=pool).double().eval()
        with torch.no_grad():
            gap = float((net(mostly_b) - net(mostly_a)).abs().max())
        assert (gap > 1e-3) == differs, (pool, gap)


def test_unknown_pool_is_refused():
    with pytest.raises(ValueError, match="pool"):
        PointNet(4, (8,), 4, pool="sum")


@pytest.mark.parametrize("norm", ["layer", "instance"])
@pytest.mark.parametrize("pool", ["max", "max+mean"])
def test_no_mask_equals_an_all_true_mask_bit_for_bit(norm, pool):
    """mask=None (the global signature's sets, all valid) skips the masking in the pooling:
    the descriptors must equal those with an explicit all-True mask exactly."""
    torch.manual_seed(0)
    net = PointNet(4, (32, 64), 16, norm=norm, pool=pool)
    x = torch.randn(7, 33, 4)
    with torch.no_grad():
        assert torch.equal(net(x), net(x, torch.ones(7, 33, dtype=torch.bool)))
