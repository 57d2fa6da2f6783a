"""Test-time node-pair selection (``matching.node_selection``): the paper's distance ranking
and the hub-corrected (CSLS) ranking."""

from __future__ import annotations

import pytest
import torch

from riga.errors import InputError
from riga.model.config import RigaConfig
from riga.model.matching import hub_corrected_node_pairs, select_node_pairs, top_node_pairs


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
    cfg = RigaConfig.preset("indoor").replace(matching={"node_selection": "distance"})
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
