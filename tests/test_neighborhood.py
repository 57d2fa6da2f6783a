"""Ψn, the neighbourhood descriptor (``network.neighborhood_nodes``): PPFs of each node to its
k nearest nodes, added to d0 = g + s. It starts as the paper's model, is invariant to rigid
motion, grows from weights without it, and a file with it refuses a model without it."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from riga.errors import InputError, WeightsError
from riga.geometry.se3 import random_rotation
from riga.model.frame import group
from riga.model.inputs import neighborhood_inputs
from riga.model.riga import RIGA
from riga.model.weights import load_weights, save_weights

from _shapes import bumpy_sphere, tiny_config


def test_neighborhood_nodes_is_validated():
    base = tiny_config()
    for bad in (-1, 2.5, True):
        with pytest.raises(InputError, match="neighborhood_nodes"):
            base.replace(network={"neighborhood_nodes": bad}).validate()


def test_neighborhood_inputs_read_the_k_nearest_nodes():
    base = tiny_config()
    cfg = base.replace(network={"neighborhood_nodes": 6}).validate()
    pts, nrm = bumpy_sphere()
    f = group(pts, nrm, cfg.sampling, cfg.matching, dtype=torch.float64)
    assert neighborhood_inputs(f, base.network) is None  # off in the paper's model
    x = neighborhood_inputs(f, cfg.network)
    n = len(f.node_points)
    assert x.shape == (n, 6, 4)
    # the encoded distances are the 6 smallest node-to-node distances, nearest first
    d = torch.cdist(f.node_points, f.node_points)
    d.fill_diagonal_(float("inf"))
    nearest = torch.sort(d, 1).values[:, :6] / cfg.network.global_distance_scale
    assert torch.allclose(x[..., 0], nearest, atol=1e-12)


def test_neighborhood_starts_as_the_paper_model_and_is_invariant():
    base = tiny_config()
    cfg = base.replace(network={"neighborhood_nodes": 8}).validate()
    torch.manual_seed(0)
    paper = RIGA.from_config(base).double()
    model = RIGA.from_config(cfg).double()
    model.load_state_dict(paper.state_dict(), strict=False)
    pts, nrm = bumpy_sphere()
    f = group(pts, nrm, cfg.sampling, cfg.matching, dtype=torch.float64)
    with torch.no_grad():
        a, _ = paper.describe(f, f)
        b, _ = model.describe(f, f)
        assert a.neighborhood is None and b.neighborhood is not None
        assert torch.equal(b.neighborhood, torch.zeros_like(b.neighborhood))  # zero last layer
        assert torch.equal(a.node_proj, b.node_proj)
        torch.nn.init.normal_(model.neighborhood_net.out.weight, std=0.3)
        c, _ = model.describe(f, f)
        assert float((c.node_proj - a.node_proj).abs().max()) > 1e-3  # now it acts
        R = random_rotation(np.random.default_rng(3))
        g = group(pts @ R.T + np.array([0.7, -0.2, 1.1]), nrm @ R.T, cfg.sampling, cfg.matching, dtype=torch.float64)
        d, _ = model.describe(g, g)
    assert torch.allclose(c.neighborhood, d.neighborhood, atol=1e-8)
    assert torch.allclose(c.node_proj, d.node_proj, atol=1e-8)


def test_weights_without_neighborhood_grow_into_it(tmp_path):
    base = tiny_config()
    cfg = base.replace(network={"neighborhood_nodes": 8}).validate()
    torch.manual_seed(0)
    paper = RIGA.from_config(base)
    path = save_weights(paper, tmp_path / "paper.safetensors", base)
    grown = RIGA.from_config(cfg)
    with pytest.raises(WeightsError, match="neighborhood_nodes"):
        load_weights(grown, path, cfg)  # not without asking (training only)
    load_weights(grown, path, cfg, allow_new_blocks=True)
    pts, nrm = bumpy_sphere()
    f = group(pts, nrm, cfg.sampling, cfg.matching)
    with torch.no_grad():
        assert torch.equal(paper.describe(f, f)[0].node_proj, grown.describe(f, f)[0].node_proj)
    torch.nn.init.normal_(grown.neighborhood_net.out.weight)
    own = save_weights(grown, tmp_path / "near.safetensors", cfg)
    load_weights(RIGA.from_config(cfg), own, cfg)
    # a file with Ψn is refused by a model without it, and by one that reads another k
    with pytest.raises(WeightsError, match="neighborhood"):
        load_weights(RIGA.from_config(base), own, base)
    other = base.replace(network={"neighborhood_nodes": 16}).validate()
    with pytest.raises(WeightsError, match="neighborhood_nodes"):
        load_weights(RIGA.from_config(other), own, other, allow_new_blocks=True)
