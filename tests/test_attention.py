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


def test_centering_removes_frame_wide_offset_of_the_update():
    """With centering, d' - d has zero mean over each frame's nodes, so no block can shift a
    whole frame; without it the cross update moves the frame mean (the collapse's lever)."""
    torch.manual_seed(0)
    dx, dy = _inputs()
    for centering, expect_zero in ((True, True), (False, False)):
        torch.manual_seed(1)
        ctx = GlobalContext(32, blocks=2, heads=4, zero_init=False, centering=centering).double()
        with torch.no_grad():
            ox, oy = ctx(dx, dy)
        shift_x = float((ox - dx).mean(0).abs().max())
        shift_y = float((oy - dy).mean(0).abs().max())
        if expect_zero:
            assert shift_x < 1e-12 and shift_y < 1e-12
            # per-node updates are still there: the blocks are not the identity
            assert float((ox - dx).abs().max()) > 1e-2
        else:
            assert shift_x > 1e-3 and shift_y > 1e-3


def test_centering_is_permutation_equivariant_and_frames_still_mix():
    torch.manual_seed(2)
    ctx = GlobalContext(32, blocks=2, heads=4, zero_init=False, centering=True).double()
    dx, dy = _inputs(3)
    perm = torch.randperm(dx.shape[0])
    with torch.no_grad():
        ox, oy = ctx(dx, dy)
        px, py = ctx(dx[perm], dy)
        ox2, _ = ctx(dx, dy * 2.0)
    assert torch.allclose(px, ox[perm], atol=1e-12) and torch.allclose(py, oy, atol=1e-12)
    assert float((ox2 - ox).abs().max()) > 1e-3


def test_k0_weights_grow_into_identity_attention_blocks(tmp_path):
    """A K = 0 checkpoint loads into a K = 2 model with zero-initialised blocks (training
    only), and the grown model gives the same descriptors; other mismatches stay refused."""
    import pytest

    from riga.errors import WeightsError
    from riga.config import RigaConfig
    from riga.model.riga import RIGA
    from riga.model.weights import load_weights, save_weights

    base = RigaConfig.preset("indoor").replace(network={"num_blocks": 0, "attention_centering": False})
    torch.manual_seed(0)
    small = RIGA.from_config(base)
    path = save_weights(small, tmp_path / "k0.safetensors", base)
    grown_cfg = base.replace(network={"num_blocks": 2, "attention_centering": True})
    grown = RIGA.from_config(grown_cfg)
    with pytest.raises(WeightsError):
        load_weights(grown, path, grown_cfg)  # not without asking
    load_weights(grown, path, grown_cfg, allow_new_blocks=True)
    dx, dy = _inputs()
    dx, dy = dx.float()[:, :1].repeat(1, 128), dy.float()[:, :1].repeat(1, 128)
    with torch.no_grad():
        ox, oy = grown.context(dx, dy)
    assert torch.equal(ox, dx) and torch.equal(oy, dy)
    sd_small, sd_grown = small.state_dict(), grown.state_dict()
    assert all(torch.equal(sd_small[k], sd_grown[k]) for k in sd_small)
    wider = base.replace(network={"num_blocks": 2, "descriptor_dim": 64, "pointnet_widths": [16, 32, 64]})
    with pytest.raises(WeightsError):
        load_weights(RIGA.from_config(wider), path, wider, allow_new_blocks=True)


def test_network_mismatch_names_the_settings_that_fit(tmp_path):
    """Weights of K = 2 loaded with a K = 0 config: the error names both values and the
    ``--set`` options that fit the file, and a config with those settings loads it."""
    import pytest

    from riga.errors import WeightsError
    from riga.config import RigaConfig
    from riga.model.riga import RIGA
    from riga.model.weights import load_weights, save_weights
    from riga.training.config import set_option

    k2 = RigaConfig.preset("indoor")
    path = save_weights(RIGA.from_config(k2), tmp_path / "k2.safetensors", k2)
    k0 = k2.replace(network={"num_blocks": 0, "attention_centering": False})
    with pytest.raises(WeightsError) as e:
        load_weights(RIGA.from_config(k0), path, k0)
    msg = str(e.value)
    assert "num_blocks: file 2 vs config 0" in msg
    fixes = msg.split("or set ")[1].split()
    assert fixes == ["network.num_blocks=2", "network.attention_centering=true"]
    raw = k0.to_dict()
    for item in fixes:
        set_option(raw, item)
    fixed = RigaConfig.from_dict(raw)
    load_weights(RIGA.from_config(fixed), path, fixed)
