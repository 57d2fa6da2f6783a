"""Test-time node-pair selection (``matching.node_selection``): the paper's distance ranking,
the hub-corrected (CSLS) ranking, and the node consensus (``matching.consensus_candidates``)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from riga.errors import InputError
from riga.geometry.se3 import random_rotation
from riga.config import RigaConfig
from riga.model.matching import NodePairs, hub_corrected_node_pairs, node_consensus, select_node_pairs, top_node_pairs



def _with_hub(n: int = 40, c: int = 16, seed: int = 0):
    """n source nodes, their true partners (target node i + 1 for source i, noise 1.0), and
    target node 0, a hub at the centre of the source descriptors: nearer to many of them
    than their own partners are."""
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(n, c, generator=g, dtype=torch.float64)
    y = torch.cat([x.mean(0, keepdim=True), x + 1.0 * torch.randn(n, c, generator=g, dtype=torch.float64)])
    return x, y


def test_hub_correction_gives_the_hubs_pairs_back_to_true_partners():
    x, y = _with_hub()
    k = 40
    plain = top_node_pairs(x, y, k)
    hub = hub_corrected_node_pairs(x, y, k, neighbors=5)
    right = lambda p: float((p.tgt == p.src + 1).double().mean())  # noqa: E731
    # measured (seeds 0-2): the hub takes 13-19 of the 40 plain pairs and 2-4 of the corrected
    # ones; right pairs 0.43-0.50 plain, 0.73-0.80 corrected
    assert int((plain.tgt == 0).sum()) >= 10
    assert int((hub.tgt == 0).sum()) <= 5
    assert right(hub) >= right(plain) + 0.2
    assert bool((hub.score[:-1] >= hub.score[1:]).all())  # best first


def test_hub_correction_is_the_distance_ranking_when_every_node_is_alike():
    """Nodes at the vertices of a regular simplex, partners equal: every node has the same
    neighbour distances, so the correction is a constant and the ranking is the distance's."""
    x = torch.eye(6, dtype=torch.float64)
    perm = torch.tensor([3, 0, 5, 1, 4, 2])
    y = x[perm]
    hub = hub_corrected_node_pairs(x, y, 6, neighbors=3)
    plain = top_node_pairs(x, y, 6)
    assert sorted(zip(hub.src.tolist(), hub.tgt.tolist())) == sorted(zip(plain.src.tolist(), plain.tgt.tolist()))
    assert all(int(perm[j]) == i for i, j in zip(hub.src.tolist(), hub.tgt.tolist()))


def test_hub_correction_follows_a_permutation_of_the_nodes():
    x, y = _with_hub(seed=1)
    px, py = torch.randperm(len(x)), torch.randperm(len(y))
    a = hub_corrected_node_pairs(x, y, 30, 7)
    b = hub_corrected_node_pairs(x[px], y[py], 30, 7)
    assert sorted(zip(a.src.tolist(), a.tgt.tolist())) == sorted(zip(px[b.src].tolist(), py[b.tgt].tolist()))
    assert torch.allclose(a.score, b.score, atol=1e-12)


def test_node_selection_switch_and_its_validation():
    x, y = _with_hub()
    assert RigaConfig().matching.node_selection == "distance"  # the paper's, the default
    assert RigaConfig.preset("paper-3dmatch").matching.node_selection == "distance"
    assert RigaConfig.preset("indoor").matching.node_selection == "hub"  # measured: docs/presets.md
    assert RigaConfig.preset("object").matching.node_selection == "hub"
    cfg = RigaConfig.preset("indoor").replace(matching={"node_selection": "distance", "consensus_candidates": 0})
    d = select_node_pairs(x, y, cfg.matching)
    assert torch.equal(d.tgt, top_node_pairs(x, y, cfg.matching.num_node_pairs).tgt)
    hub_cfg = cfg.replace(matching={"node_selection": "hub", "hub_neighbors": 5}).validate()
    h = select_node_pairs(x, y, hub_cfg.matching)
    assert torch.equal(h.tgt, hub_corrected_node_pairs(x, y, hub_cfg.matching.num_node_pairs, 5).tgt)
    for bad in ({"node_selection": "csls"}, {"hub_neighbors": 0}, {"hub_neighbors": 2.5}):
        with pytest.raises(InputError, match="matching"):
            cfg.replace(matching=bad).validate()


def test_a_yaml_on_a_shipped_preset_gets_its_weights_when_they_fit(tmp_path):
    """``weights="default"`` with a YAML: the weights of its base preset when they fit the
    network, else untrained with a warning that says why."""
    import warnings

    import riga
    from riga.model.weights import shipped_weights

    ok = tmp_path / "distance.yaml"
    ok.write_text("name: indoor\nbase: indoor\nmatching: {node_selection: distance}\n")
    assert riga.Registrator(ok).weights_path == shipped_weights("indoor")
    other = tmp_path / "k0.yaml"
    other.write_text("name: indoor\nbase: indoor\nnetwork: {num_blocks: 0}\n")
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        reg = riga.Registrator(other)
    assert reg.weights_path is None
    assert any("num_blocks: file 2 vs config 0" in str(m.message) for m in w)
    # and the fallback says no shipped weights fit this file, not that none are shipped for 'indoor'
    assert any(f"no shipped weights fit {other}: using untrained" in str(m.message) for m in w)
    assert not any("no trained weights are shipped" in str(m.message) for m in w)


# --------------------------------------------------------------------------- node consensus


def _consensus_fixture(seed: int = 0, n: int = 120, right: int = 30, wrong: int = 200):
    """Target nodes are the source nodes under a rigid motion plus 3 cm noise; ``right``
    candidate pairs are true partners, ``wrong`` are random pairs, and the wrong ones hold
    the better descriptor scores (ranked first), as on a low-overlap pair."""
    g = torch.Generator().manual_seed(seed)
    nodes_x = 3.0 * torch.rand(n, 3, generator=g, dtype=torch.float64)
    R = torch.as_tensor(random_rotation(np.random.default_rng(seed)))
    nodes_y = nodes_x @ R.T + torch.tensor([0.5, -1.0, 0.3], dtype=torch.float64)
    nodes_y = nodes_y + 0.03 * torch.randn(n, 3, generator=g, dtype=torch.float64)
    src_r = torch.randperm(n, generator=g)[:right]
    flat = torch.randperm(n * n, generator=g)  # distinct random pairs, none of them a true one
    flat = flat[flat // n != flat % n][:wrong]
    src_w, tgt_w = flat // n, flat % n
    src = torch.cat([src_w, src_r])
    tgt = torch.cat([tgt_w, src_r])
    score = torch.cat([torch.linspace(2.0, 1.0, wrong), torch.linspace(0.9, 0.5, right)]).double()
    return NodePairs(src, tgt, score), nodes_x, nodes_y


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_node_consensus_keeps_the_pairs_of_one_rigid_motion(seed):
    pairs, nx, ny = _consensus_fixture(seed)
    right = lambda p: int((p.src == p.tgt).sum())  # noqa: E731  (partners share the index)
    kept = node_consensus(pairs, nx, ny, 30, radius=0.15)
    assert len(kept.src) == 30
    # by descriptor score the 30 best pairs are all wrong; measured (seeds 0-5): all 30 kept are right
    assert right(NodePairs(*(t[:30] for t in pairs))) == 0
    assert right(kept) >= 27
    # the descriptor scores travel with their pairs
    lookup = {(int(s), int(t)): float(v) for s, t, v in zip(pairs.src, pairs.tgt, pairs.score)}
    assert all(lookup[(int(s), int(t))] == float(v) for s, t, v in zip(kept.src, kept.tgt, kept.score))


def test_node_consensus_follows_a_rigid_motion_of_either_frame():
    pairs, nx, ny = _consensus_fixture(3)
    R = torch.as_tensor(random_rotation(np.random.default_rng(9)))
    a = node_consensus(pairs, nx, ny, 40, radius=0.15)
    b = node_consensus(pairs, nx @ R.T + 2.0, ny, 40, radius=0.15)
    assert torch.equal(a.src, b.src) and torch.equal(a.tgt, b.tgt)


def test_node_consensus_switch_and_its_validation():
    pairs, nx, ny = _consensus_fixture(4)
    # descriptors that rank the fixture's candidates in its order: pair p at distance p
    assert RigaConfig().matching.consensus_candidates == 0  # the paper's top-K, the default
    # on in indoor (with its arbiter), off in the other presets
    for preset in ("outdoor", "object"):
        assert RigaConfig.preset(preset).matching.consensus_candidates == 0
    on = RigaConfig.preset("indoor").matching
    assert (on.consensus_candidates, on.consensus_radius, on.consensus_share) == (1024, 0.15, 0.5)
    on = RigaConfig.preset("indoor").replace(matching={"node_selection": "distance", "num_node_pairs": 30,
                                                         "consensus_candidates": 230,
                                                         "consensus_radius": 0.15,
                                                         "consensus_share": 1.0}).validate().matching
    x = torch.randn(120, 8, dtype=torch.float64)
    y = torch.randn(120, 8, dtype=torch.float64)
    ranked = top_node_pairs(x, y, 230)
    got = select_node_pairs(x, y, on, nx, ny)
    want = node_consensus(ranked, nx, ny, 30, 0.15)
    assert torch.equal(got.src, want.src) and torch.equal(got.tgt, want.tgt)
    off = select_node_pairs(x, y, dataclasses.replace(on, consensus_candidates=0))
    assert torch.equal(off.src, ranked.src[:30])
    with pytest.raises(ValueError, match="node positions"):
        select_node_pairs(x, y, on)
    half = select_node_pairs(x, y, dataclasses.replace(on, consensus_share=0.5), nx, ny)
    assert torch.equal(half.src[:15], ranked.src[:15]) and torch.equal(half.tgt[:15], ranked.tgt[:15])
    rest = node_consensus(NodePairs(*(t[15:] for t in ranked)), nx, ny, 15, 0.15)
    assert torch.equal(half.src[15:], rest.src) and torch.equal(half.tgt[15:], rest.tgt)
    base = RigaConfig.preset("indoor")
    for bad in ({"consensus_candidates": -1}, {"consensus_candidates": 1.5}, {"consensus_candidates": 10 ** 5},
                {"consensus_radius": 0.0}, {"consensus_radius": float("nan")}, {"consensus_share": 0.0},
                {"consensus_share": 1.5}):
        with pytest.raises(InputError, match="consensus"):
            base.replace(matching=bad).validate()
