"""The overlap head (``network.overlap_head``, not in the paper): MLP_o's logits, their loss, the
node-pair ranking that reads them, growing shipped weights into a model with the head, and a tiny
model that learns which nodes overlap."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from riga.errors import InputError, WeightsError
from riga.evaluation.metrics import descriptors_overlap_auc, roc_auc
from riga.model.targets import node_overlap
from riga.config import RigaConfig
from riga.model.matching import hub_corrected_node_pairs, overlap_prior, ranked_node_pairs, top_node_pairs
from riga.model.riga import RIGA
from riga.model.weights import load_weights, shipped_weights
from riga.training.losses import overlap_labels, overlap_loss

from test_training import Toy, tiny_setup


def test_overlap_loss_is_the_mean_bce_against_any_overlap():
    ratio = torch.tensor([[0.0, 0.3, 0.0], [0.0, 0.0, 0.0]])  # node 0 of X overlaps, node 1 does not
    yx, yy = overlap_labels(ratio)
    assert yx.tolist() == [True, False] and yy.tolist() == [False, True, False]
    lx, ly = torch.tensor([2.0, -1.0]), torch.tensor([0.5, 1.5, -3.0])
    want = -(math.log(torch.sigmoid(torch.tensor(2.0)).item()) + math.log(1 - torch.sigmoid(torch.tensor(-1.0)).item())
             + math.log(1 - torch.sigmoid(torch.tensor(0.5)).item()) + math.log(torch.sigmoid(torch.tensor(1.5)).item())
             + math.log(1 - torch.sigmoid(torch.tensor(-3.0)).item())) / 5
    assert overlap_loss(lx, ly, ratio).item() == pytest.approx(want, rel=1e-6)


def test_overlap_prior_lowers_pairs_outside_the_overlap():
    g = torch.Generator().manual_seed(0)
    dx = F.normalize(torch.randn(20, 8, generator=g), dim=1)
    dy = F.normalize(torch.randn(30, 8, generator=g), dim=1)
    assert overlap_prior(None, torch.zeros(30), 0.5) is None and overlap_prior(torch.zeros(20), torch.zeros(30), 0) is None
    ox, oy = torch.full((20,), 5.0), torch.full((30,), 5.0)
    best = top_node_pairs(dx, dy, 1)
    ox[best.src[0]] = -20.0  # the head says the best pair's source node is outside the overlap
    prior = overlap_prior(ox, oy, 0.5)
    assert prior.shape == (20, 30)
    moved = top_node_pairs(dx, dy, 10, prior)
    assert int(best.src[0]) not in moved.src.tolist()
    # a constant prior (every node alike) changes no ranking, and scores stay the descriptors' own
    flat = overlap_prior(torch.full((20,), 1.0), torch.full((30,), -2.0), 0.5)
    for rank in (lambda p: top_node_pairs(dx, dy, 25, p), lambda p: hub_corrected_node_pairs(dx, dy, 25, 5, p)):
        a, b = rank(None), rank(flat)
        assert a.src.tolist() == b.src.tolist() and a.tgt.tolist() == b.tgt.tolist()
    assert torch.allclose(top_node_pairs(dx, dy, 25, flat).score, top_node_pairs(dx, dy, 25).score)


def test_config_checks_name_the_overlap_settings():
    cfg = RigaConfig.preset("indoor")
    for bad, word in (({"matching": {"overlap_weight": 0.2}}, "overlap_head"),
                      ({"training": {"overlap_loss_weight": 1.0}}, "overlap_head"),
                      ({"network": {"overlap_head": True}, "matching": {"overlap_weight": -1.0}}, "overlap_weight"),
                      ({"network": {"overlap_head": True}, "training": {"overlap_head_lr": float("nan")}},
                       "overlap_head_lr")):
        with pytest.raises(InputError, match=word):
            cfg.replace(**bad).validate()


@pytest.mark.skipif(shipped_weights("indoor") is None, reason="no shipped indoor weights")
def test_shipped_weights_grow_a_head_that_changes_nothing_at_first():
    from riga.geometry.cloud import PointCloud
    from riga.model.frame import group

    base = RigaConfig.preset("indoor")
    cfg = base.replace(network={"overlap_head": True}, matching={"overlap_weight": 0.4})
    with pytest.raises(WeightsError, match="missing .* tensors"):
        load_weights(RIGA.from_config(cfg), shipped_weights("indoor"), cfg)  # outside training: refused
    grown, plain = RIGA.from_config(cfg).eval(), RIGA.from_config(base).eval()
    load_weights(grown, shipped_weights("indoor"), cfg, allow_new_blocks=True)
    load_weights(plain, shipped_weights("indoor"), base)
    rng = np.random.default_rng(3)
    pts = rng.random((3000, 3)) * [3.0, 2.0, 0.0] + [0, 0, 0]
    pts = np.concatenate([pts, rng.random((3000, 3)) * [3.0, 0.0, 2.0]])
    nrm = np.where(pts[:, 2:3] == 0, [0, 0, 1.0], [0, 1.0, 0])
    f1 = group(pts, nrm, base.sampling, base.matching, seed=0)
    f2 = group(pts + 0.01, nrm, base.sampling, base.matching, seed=1)
    with torch.no_grad():
        a, b = grown(f1, f2), plain(f1, f2)
    assert torch.all(a.src.overlap == 0) and a.node_pairs.src.tolist() == b.node_pairs.src.tolist()
    assert a.node_pairs.tgt.tolist() == b.node_pairs.tgt.tolist()


@pytest.mark.slow
def test_a_tiny_model_learns_which_nodes_overlap(tmp_path):
    """Trained 60 steps on two toy pairs, the head separates overlap nodes on them (AUC > 0.85 from 0.5)."""
    from riga.training.trainer import Trainer

    s = tiny_setup()
    cfg = s.config.replace(network={"overlap_head": True},
                           training={"learning_rate": 3e-3, "overlap_loss_weight": 1.0, "overlap_head_lr": 1e-2})
    tr = Trainer(cfg, Toy(2, seed=7), None, out_dir=tmp_path / "ov", run=s.run, augment=False, quiet=True)
    frames = [tr._train_frames(i, 0)[:3] for i in (0, 1)]
    before = np.nanmean([overlap_auc(tr.model, *f, cfg.training.overlap_threshold) for f in frames])
    assert before == pytest.approx(0.5)  # the zero-initialised head ranks every node alike
    for _ in range(60):
        stats = tr.train_step([0, 1], 0)
    after = np.nanmean([overlap_auc(tr.model, *f, cfg.training.overlap_threshold) for f in frames])
    assert math.isfinite(stats["overlap"]) and after > 0.85, (before, after)


@torch.no_grad()
def overlap_auc(model, src, tgt, T, overlap_threshold):
    ds, dt = model.describe(src, tgt)
    return descriptors_overlap_auc(ds, dt, node_overlap(src, tgt, T, overlap_threshold))


def test_roc_auc_hand_values():
    assert roc_auc(np.array([0.1, 0.4, 0.35, 0.8]), np.array([0, 0, 1, 1], bool)) == pytest.approx(0.75)
    assert roc_auc(np.array([1.0, 1.0]), np.array([0, 1], bool)) == pytest.approx(0.5)
    assert math.isnan(roc_auc(np.array([1.0, 2.0]), np.array([1, 1], bool)))


def test_trainable_overlap_moves_the_head_alone(tmp_path):
    from riga.training.trainer import Trainer

    s = tiny_setup()
    cfg = s.config.replace(network={"overlap_head": True},
                           training={"learning_rate": 3e-3, "overlap_loss_weight": 1.0, "trainable": "overlap"})
    tr = Trainer(cfg, Toy(2, seed=7), None, out_dir=tmp_path / "head", run=s.run, augment=False, quiet=True)
    before = {k: v.clone() for k, v in tr.model.state_dict().items()}
    for _ in range(3):
        tr.train_step([0, 1], 0)
    after = tr.model.state_dict()
    moved = {k for k in before if not torch.equal(before[k], after[k])}
    assert moved and all(k.startswith("overlap_head.") for k in moved), sorted(moved)[:3]
    with pytest.raises(InputError, match="trainable 'overlap'"):
        s.config.replace(training={"trainable": "overlap"}).validate()


def test_a_log_begun_without_the_overlap_columns_keeps_its_own(tmp_path):
    import csv

    from riga.training.trainer import LOG_FIELDS, Trainer

    s = tiny_setup()
    cfg = s.config.replace(network={"overlap_head": True}, training={"overlap_loss_weight": 1.0})
    out = tmp_path / "old"
    out.mkdir()
    old = [f for f in LOG_FIELDS if f not in ("overlap", "val_overlap_auc")]
    (out / "train_log.csv").write_text(",".join(old) + "\n")
    tr = Trainer(cfg, Toy(2, seed=7), None, out_dir=out, run=s.run, augment=False, quiet=True)
    tr._log({"kind": "train", "step": 1, "loss": 1.5, "overlap": 0.7})
    rows = list(csv.reader(open(out / "train_log.csv")))
    assert rows[0] == old and len(rows[1]) == len(old) and rows[1][old.index("loss")] == "1.5"
