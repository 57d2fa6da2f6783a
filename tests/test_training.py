"""Training: losses, ground-truth targets, trainer steps, resume, DDP (tiny sizes, CPU)."""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from riga.data.pair import RegistrationPair
from riga.errors import InputError
from riga.geometry.cloud import PointCloud
from riga.geometry.se3 import random_rotation
from riga.model.frame import group
from riga.model.matching import NodePairs
from riga.training.losses import circle_loss, coarse_loss, fine_nll, node_global_softmax_loss, node_softmax_loss, total_loss
from riga.model.targets import fine_targets, node_overlap, sample_node_pairs

ROOT = Path(__file__).resolve().parents[1]
TINY = ROOT / "tests" / "fixtures" / "train-tiny.yaml"


# ----------------------------------------------------------------------------- toy data


def shape_points(rng: np.random.Generator, n: int = 600) -> np.ndarray:
    """Points on the surfaces of two boxes and a sphere (about unit size)."""
    parts = []
    for lo, size in (((-0.6, -0.4, -0.3), (0.7, 0.5, 0.4)), ((0.15, -0.1, -0.3), (0.35, 0.45, 0.7))):
        m = n // 3
        u = rng.random((m, 3))
        f = rng.integers(0, 3, m)
        u[np.arange(m), f] = rng.integers(0, 2, m)
        parts.append(np.asarray(lo) + u * np.asarray(size))
    d = rng.normal(size=(n - 2 * (n // 3), 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    parts.append(np.array([-0.2, 0.45, 0.3]) + 0.25 * d)
    return np.concatenate(parts)


def make_pair(seed: int, n: int = 600, keep: float = 0.8) -> RegistrationPair:
    """Two overlapping crops of one cloud; the source is expressed in its own moved frame."""
    rng = np.random.default_rng(seed)
    P = shape_points(rng, n)
    a, b = rng.normal(size=3), rng.normal(size=3)
    src = P[P @ a > np.quantile(P @ a, 1 - keep)]
    tgt = P[P @ b > np.quantile(P @ b, 1 - keep)]
    T = np.eye(4)
    T[:3, :3] = random_rotation(rng)
    T[:3, 3] = rng.normal(size=3) * 0.3
    Ti = np.linalg.inv(T)
    src_local = src @ Ti[:3, :3].T + Ti[:3, 3]
    return RegistrationPair(PointCloud(src_local, sensor=Ti[:3, 3]), PointCloud(tgt, sensor=np.zeros(3)), T,
                            name=f"toy-{seed}")


class Toy:
    """A deterministic indexable data set of toy pairs."""

    def __init__(self, n: int, seed: int = 0):
        self.n, self.seed = n, seed

    def __len__(self) -> int:
        return self.n

    def __getitem__(self, i: int) -> RegistrationPair:
        if not 0 <= int(i) < self.n:
            raise IndexError(i)
        return make_pair(self.seed * 1000 + int(i))


def tiny_setup():
    from riga.training.config import load_train_config

    return load_train_config(TINY)


def frame_of(points: np.ndarray, cfg, seed: int = 0):
    normals = np.tile([0.0, 0.0, 1.0], (len(points), 1))
    return group(points, normals, cfg.sampling, cfg.matching, seed=seed)


# ----------------------------------------------------------------------------- losses


def _unit(angle: float) -> list[float]:
    return [math.cos(angle), math.sin(angle)]


def test_circle_loss_hand_value_one_row_two_columns():
    a, b, r, gamma, dp, dn = 0.6, 1.2, 0.5, 24.0, 0.1, 1.4
    x = torch.tensor([[1.0, 0.0]], dtype=torch.float64)
    y = torch.tensor([_unit(a), _unit(b)], dtype=torch.float64)
    overlap = torch.tensor([[r, 0.0]], dtype=torch.float64)
    d_p, d_n = 2 * math.sin(a / 2), 2 * math.sin(b / 2)  # chord lengths on the unit circle
    assert d_n < dn
    # L^X = log(1 + exp(r γ (d_p − Δp)^2) · exp(γ (Δn − d_n)^2)); no column has both a
    # positive and a negative, so L^Y = 0 and L_c = ½ L^X.
    lx = math.log(1 + math.exp(r * gamma * (d_p - dp) ** 2) * math.exp(gamma * (dn - d_n) ** 2))
    got = circle_loss(x, y, overlap, positive_overlap=0.1, margin_pos=dp, margin_neg=dn, gamma=gamma)
    assert got.item() == pytest.approx(0.5 * lx, rel=1e-9)
    # with a second source row the columns get anchors too: symmetric 2x2 case
    x2 = torch.tensor([[1.0, 0.0], _unit(a + b)], dtype=torch.float64)
    y2 = torch.tensor([_unit(a), _unit(b)], dtype=torch.float64)
    ov2 = torch.tensor([[r, 0.0], [0.0, r]], dtype=torch.float64)
    got2 = circle_loss(x2, y2, ov2, gamma=gamma).item()
    assert math.isfinite(got2) and got2 > 0


def test_circle_loss_gradient_pulls_positive_closer():
    x = torch.tensor([[1.0, 0.0]], dtype=torch.float64)
    overlap = torch.tensor([[0.7, 0.0]], dtype=torch.float64)

    def loss(a):
        y = torch.tensor([_unit(a), _unit(1.0)], dtype=torch.float64, requires_grad=True)
        return circle_loss(x, y, overlap), y

    far, y = loss(0.8)
    near, _ = loss(0.5)
    assert near.item() < far.item()
    far.backward()
    toward_x = x[0] - y.detach()[0]
    assert float(y.grad[0] @ toward_x) < 0  # descending the gradient moves the positive toward x
    assert float(y.grad[1] @ (x[0] - y.detach()[1])) > 0  # and pushes the negative away


@pytest.mark.parametrize("ratio", [0.0, 0.5, 0.05])
def test_circle_loss_empty_sets_are_zero_with_finite_gradients(ratio):
    # 0.0: no positives; 0.5: no negatives; 0.05: neither (0 < r <= positive_overlap)
    x = torch.nn.functional.normalize(torch.randn(4, 8), dim=1).requires_grad_()
    y = torch.nn.functional.normalize(torch.randn(5, 8), dim=1).requires_grad_()
    loss = circle_loss(x, y, torch.full((4, 5), ratio))
    assert loss.item() == 0.0
    loss.backward()
    assert torch.isfinite(x.grad).all() and torch.isfinite(y.grad).all()
    # identical descriptors (distance 0) keep finite gradients too
    z = torch.nn.functional.normalize(torch.randn(3, 8), dim=1).requires_grad_()
    ov = torch.tensor([[0.9, 0, 0], [0, 0.9, 0], [0, 0, 0.9]])
    l2 = circle_loss(z, z, ov)
    l2.backward()
    assert torch.isfinite(l2) and torch.isfinite(z.grad).all()


def _one_anchor(tau: float = 0.1):
    """One anchor, positives at angles a (r=0.6) and b (r=0.2), a negative at c, an excluded
    target (0 < r <= 0.1) at angle 0 that must not enter a softmax: (x, y, overlap, the anchor
    row's cross-entropy by hand)."""
    a, b, c = 0.3, 0.9, 2.0
    x = torch.tensor([[1.0, 0.0]], dtype=torch.float64)
    y = torch.tensor([_unit(a), _unit(b), _unit(c), _unit(0.0)], dtype=torch.float64)
    ov = torch.tensor([[0.6, 0.2, 0.0, 0.05]], dtype=torch.float64)
    d2 = [(2 * math.sin(t / 2)) ** 2 for t in (a, b, c)]
    lse = math.log(sum(math.exp(-v / tau) for v in d2))
    return x, y, ov, -(0.75 * (-d2[0] / tau - lse) + 0.25 * (-d2[1] / tau - lse))


def test_node_softmax_loss_hand_value_and_exclusions():
    tau = 0.1
    x, y, ov, lx = _one_anchor(tau)
    # columns: target 0 and 1 each have one positive (row 0) and a one-entry softmax: 0
    got = node_softmax_loss(x, y, ov, positive_overlap=0.1, temperature=tau)
    assert got.item() == pytest.approx(0.5 * lx, rel=1e-9)


def test_node_softmax_loss_ignores_what_circle_loss_rewards():
    # The circle loss with fixed margins falls when all negatives move beyond Δn even if the
    # positive moves away too; the softmax loss ranks the positive among the other frame's
    # nodes and rises when the positive loses its lead.
    torch.manual_seed(0)
    n = 12
    x = torch.nn.functional.normalize(torch.randn(n, 16, dtype=torch.float64), dim=1)
    noise = torch.nn.functional.normalize(torch.randn(n, 16, dtype=torch.float64), dim=1)
    ov = torch.eye(n, dtype=torch.float64) * 0.8
    good = torch.nn.functional.normalize(x + 0.3 * noise, dim=1)  # each partner close to its anchor
    bad = torch.nn.functional.normalize(x + 3.0 * noise, dim=1)  # partners lost among the rest
    assert node_softmax_loss(x, good, ov) < node_softmax_loss(x, bad, ov) - 1.0
    # a permutation of the targets' identities (same distances, wrong partners) is worse
    perm = torch.roll(torch.arange(n), 1)
    assert node_softmax_loss(x, good[perm], ov) > node_softmax_loss(x, good, ov) + 1.0
    # no positive anywhere: exactly 0 with finite gradients
    z = x.clone().requires_grad_()
    zero = node_softmax_loss(z, good, torch.zeros(n, n, dtype=torch.float64))
    zero.backward()
    assert zero.item() == 0.0 and torch.isfinite(z.grad).all()
    with pytest.raises(ValueError, match="temperature"):
        node_softmax_loss(x, good, ov, temperature=0.0)


def test_global_softmax_sees_the_pairs_outside_the_overlap_the_row_softmax_does_not():
    # Nodes 0-3 of each frame overlap (partners on the diagonal); nodes 4-11 of each lie outside.
    # A pair of two outside nodes is in no row's or column's softmax: moving their descriptors
    # onto each other leaves the row softmax exactly as it was, while the global softmax, which
    # ranks the true pairs among all pairs as the test-time top-K does, rises.
    # The outside nodes live in dimensions orthogonal to the inside ones, so every inside-outside
    # distance is sqrt(2) whatever the outside nodes do.
    torch.manual_seed(1)
    n, inside = 12, 4
    unit = lambda t: torch.nn.functional.normalize(t, dim=1)  # noqa: E731
    x = torch.zeros(n, 16, dtype=torch.float64)
    x[:inside, :8] = unit(torch.randn(inside, 8, dtype=torch.float64))
    x[inside:, 8:] = unit(torch.randn(n - inside, 8, dtype=torch.float64))
    y = x.clone()
    y[:inside, :8] = unit(x[:inside, :8] + 0.3 * torch.randn(inside, 8, dtype=torch.float64))
    ov = torch.zeros(n, n, dtype=torch.float64)
    ov[range(inside), range(inside)] = 0.8
    y_far = y.clone()
    y_far[inside:] = -x[inside:]  # each outside target node opposite its outside source node
    y_near = y  # ... and on top of it
    row_far, row_near = node_softmax_loss(x, y_far, ov), node_softmax_loss(x, y_near, ov)
    assert row_near.item() == pytest.approx(row_far.item(), rel=1e-12)
    g_far, g_near = node_global_softmax_loss(x, y_far, ov), node_global_softmax_loss(x, y_near, ov)
    assert g_near.item() > g_far.item() + 1.0
    # hand value on one row (the whole matrix): -sum_P w log softmax, excluded entries left out
    xs, ys, ovs, want = _one_anchor(0.1)
    assert node_global_softmax_loss(xs, ys, ovs, 0.1, 0.1).item() == pytest.approx(want, rel=1e-9)
    # no positive: exactly 0 with finite gradients; the temperature is checked
    z = x.clone().requires_grad_()
    zero = node_global_softmax_loss(z, y, torch.zeros(n, n, dtype=torch.float64))
    zero.backward()
    assert zero.item() == 0.0 and torch.isfinite(z.grad).all()
    with pytest.raises(ValueError, match="temperature"):
        node_global_softmax_loss(x, y, ov, temperature=-1.0)


def test_coarse_global_weight_adds_the_global_term():
    from riga.errors import InputError
    from riga.config import RigaConfig

    torch.manual_seed(2)
    x = torch.nn.functional.normalize(torch.randn(10, 8, dtype=torch.float64), dim=1)
    y = torch.nn.functional.normalize(x + 0.5 * torch.randn(10, 8, dtype=torch.float64), dim=1)
    ov = torch.eye(10, dtype=torch.float64) * 0.7
    base = RigaConfig().training
    off = base.__class__(**{**base.__dict__, "coarse_loss": "softmax"})
    on = base.__class__(**{**base.__dict__, "coarse_loss": "softmax", "coarse_global_weight": 0.5})
    row = node_softmax_loss(x, y, ov, off.positive_overlap, off.coarse_temperature)
    glob = node_global_softmax_loss(x, y, ov, off.positive_overlap, off.coarse_temperature)
    assert coarse_loss(x, y, ov, off).item() == pytest.approx(row.item(), rel=1e-12)
    assert coarse_loss(x, y, ov, on).item() == pytest.approx(row.item() + 0.5 * glob.item(), rel=1e-12)
    for bad in (-0.1, float("inf")):
        with pytest.raises(InputError, match="coarse_global_weight"):
            RigaConfig().replace(training={"coarse_global_weight": bad}).validate()


def test_coarse_loss_switch_in_training(tmp_path):
    from riga.errors import InputError
    from riga.training.trainer import Trainer

    s = tiny_setup()
    cfg = s.config.replace(training={"learning_rate": 3e-3, "coarse_loss": "softmax", "coarse_temperature": 0.2})
    tr = Trainer(cfg, Toy(2), None, out_dir=tmp_path / "sm", run=s.run, augment=False, quiet=True)
    src, tgt, T, rng = tr._train_frames(0, 0)
    terms = tr.pair_loss(src, tgt, T, rng)[0]
    circle = Trainer(s.config.replace(training={"learning_rate": 3e-3}), Toy(2), None, out_dir=tmp_path / "c",
                     run=s.run, augment=False, quiet=True)
    src2, tgt2, T2, rng2 = circle._train_frames(0, 0)
    c_terms = circle.pair_loss(src2, tgt2, T2, rng2)[0]
    assert math.isfinite(terms.coarse.item()) and terms.coarse.item() > 0
    assert abs(terms.coarse.item() - c_terms.coarse.item()) > 1e-3  # a different term, same fine term
    assert terms.fine.item() == pytest.approx(c_terms.fine.item(), rel=1e-5)
    for bad in ({"coarse_loss": "infonce"}, {"coarse_temperature": 0.0}, {"coarse_temperature": float("nan")}):
        with pytest.raises(InputError, match="coarse_"):
            s.config.replace(training=bad).validate()


def test_fine_nll_value_and_empty():
    log_z = torch.log(torch.tensor([[[0.5, 0.2, 0.3], [0.1, 0.6, 0.3], [0.4, 0.2, 0.0 + 1e-9]]]))
    t = torch.zeros(1, 3, 3, dtype=torch.bool)
    t[0, 0, 0] = True  # matched pair
    t[0, 1, 2] = True  # source slot 1 -> slack column
    t[0, 2, 1] = True  # target slot 1 -> slack row
    assert fine_nll(log_z, t).item() == pytest.approx(-(math.log(0.5) + math.log(0.3) + math.log(0.2)))
    empty = torch.zeros(0, 3, 3, requires_grad=True)
    v = fine_nll(empty, torch.zeros(0, 3, 3, dtype=torch.bool))
    v.backward()
    assert v.item() == 0.0
    terms = total_loss(torch.eye(2), torch.eye(2), torch.zeros(2, 2), log_z, t, fine_weight=2.0)
    assert terms.total.item() == pytest.approx(terms.coarse.item() + 2 * terms.fine.item())


# ----------------------------------------------------------------------------- targets


def _brute_overlap(fx, fy, T, tau):
    X = fx.points.double().numpy() @ T[:3, :3].T + T[:3, 3]
    Y = fy.points.double().numpy()
    N, M = fx.num_nodes, fy.num_nodes
    r = np.zeros((N, M))
    for i in range(N):
        xi = X[fx.vicinity_index[i][fx.vicinity_mask[i]].numpy()]
        for j in range(M):
            yj = Y[fy.vicinity_index[j][fy.vicinity_mask[j]].numpy()]
            d = np.linalg.norm(xi[:, None] - yj[None], axis=2) < tau
            r[i, j] = 0.5 * (d.any(1).mean() + d.any(0).mean())
    return r


def test_node_overlap_matches_brute_force_and_identity():
    cfg = tiny_setup().config
    pair = make_pair(3, n=400)
    fx = frame_of(pair.source.points, cfg)
    fy = frame_of(pair.target.points, cfg)
    ov = node_overlap(fx, fy, pair.transform, 0.08)
    np.testing.assert_allclose(ov.ratio, _brute_overlap(fx, fy, pair.transform, 0.08), atol=1e-12)
    assert ov.ratio.max() > 0.5 and (ov.ratio == 0).any()
    # identical clouds: every node overlaps itself completely
    same = node_overlap(fx, fx, np.eye(4), 0.05)
    np.testing.assert_allclose(np.diag(same.ratio), 1.0)
    assert same.positive.any(1).all()


def test_targets_identity_and_disjoint():
    cfg = tiny_setup().config
    pts = make_pair(4, n=400).target.points
    f = frame_of(pts, cfg)
    n = f.num_nodes
    diag = NodePairs(torch.arange(n), torch.arange(n), torch.ones(n))
    ft = fine_targets(f, f, diag, np.eye(4), 1e-6)  # below the point spacing: exactly identity
    V = f.vicinity_index.shape[1]
    A = ft.assignment
    assert A.shape == (n, V + 1, V + 1)
    for p in range(n):
        m = f.vicinity_mask[p]
        expect = torch.zeros(V + 1, V + 1, dtype=torch.bool)
        expect[:V, :V] = torch.diag(m)
        assert torch.equal(A[p], expect)
    # the disjoint half: moved far away, nothing overlaps, valid slots go to the slacks
    far = np.eye(4)
    far[:3, 3] = [10.0, 0, 0]
    ov = node_overlap(f, f, far, 0.05)
    assert (ov.ratio == 0).all()
    assert len(sample_node_pairs(ov, 16, 0).src) == 0
    ft2 = fine_targets(f, f, diag, far, 0.05)
    assert ft2.num_matches.sum() == 0
    assert torch.equal(ft2.num_unmatched_src, f.vicinity_mask.sum(1))
    assert torch.equal(ft2.assignment[:, :V, V], f.vicinity_mask)
    assert torch.equal(ft2.assignment[:, V, :V], f.vicinity_mask)
    assert not ft2.assignment[:, V, V].any()


def test_sample_node_pairs_only_overlapping_and_deterministic():
    ratio = np.zeros((10, 12))
    rng = np.random.default_rng(0)
    ratio[rng.random((10, 12)) < 0.4] = rng.random(1) + 0.01
    a = sample_node_pairs(ratio, 8, rng=1)
    b = sample_node_pairs(ratio, 8, rng=1)
    assert len(a.src) == 8 and torch.equal(a.src, b.src) and torch.equal(a.tgt, b.tgt)
    assert (ratio[a.src.numpy(), a.tgt.numpy()] > 0).all()
    every = sample_node_pairs(ratio, 1000, rng=0, weighting="overlap")
    assert len(every.src) == int((ratio > 0).sum())


# ----------------------------------------------------------------------------- trainer


def _trainer(tmp_path, name="run", n_train=4, n_val=1, **over):
    from riga.training.trainer import Trainer

    s = tiny_setup()
    run = s.run
    over.setdefault("quiet", True)
    return Trainer(s.config, Toy(n_train), Toy(n_val, seed=7) if n_val else None, out_dir=tmp_path / name,
                   run=run, **over)


def test_steps_reduce_the_loss_on_a_fixed_batch(tmp_path):
    from riga.training.trainer import Trainer

    s = tiny_setup()
    cfg = s.config.replace(training={"learning_rate": 3e-3})
    tr = Trainer(cfg, Toy(2), None, out_dir=tmp_path / "fixed", run=s.run, augment=False, quiet=True)

    def batch_loss():
        with torch.no_grad():
            tot = 0.0
            for i in (0, 1):
                src, tgt, T, rng = tr._train_frames(i, 0)
                tot += tr.pair_loss(src, tgt, T, rng)[0].total.item()
        return tot / 2

    before = batch_loss()
    for _ in range(6):
        stats = tr.train_step([0, 1], 0)
        assert math.isfinite(stats["loss"])
    after = batch_loss()
    assert after < before - 1e-3, (before, after)


def test_resume_reproduces_the_uninterrupted_run(tmp_path):
    # 4 pairs, batch 2: step 3 is the first of epoch 1 (after the lr decay and a validation)
    full = _trainer(tmp_path, "full", max_steps=3, checkpoint_every=0)
    ref = [r for r in full.fit() if r["kind"] == "train"]
    assert [r["step"] for r in ref] == [1, 2, 3]

    part = _trainer(tmp_path, "part", max_steps=2, checkpoint_every=0)
    part.fit()
    ck = part.latest_checkpoint()
    assert ck is not None and ck.name == "step-000002"
    state = torch.load(ck / "state.pt", weights_only=True)  # plain containers only
    assert state["step"] == 2 and state["epoch"] == 1 and state["batch_in_epoch"] == 0

    again = _trainer(tmp_path, "part", max_steps=3, checkpoint_every=0)
    again.resume()
    assert again.step == 2 and again.optimizer.param_groups[0]["lr"] == pytest.approx(ref[2]["lr"])
    rows = [r for r in again.fit() if r["kind"] == "train"]
    assert rows[0]["step"] == 3
    for k in ("loss", "coarse", "fine"):
        assert rows[0][k] == pytest.approx(ref[2][k], abs=1e-6, rel=1e-6)
    log = (tmp_path / "part" / "train_log.csv").read_text().splitlines()
    assert log[0].startswith("kind,step,epoch,loss,coarse,fine,lr")
    assert sum(1 for line in log if line.startswith("train,")) == 3
    assert any(line.startswith("val,") for line in log)
    w = again.export_weights(tmp_path / "final.safetensors")
    from riga.model.riga import RIGA
    from riga.model.weights import load_weights

    load_weights(RIGA.from_config(again.config), w, again.config)


def test_lr_decay_every_steps_decays_within_an_epoch_and_resumes(tmp_path):
    # 8 pairs, batch 1: one epoch is 8 steps; with lr_decay_every 3 the rate drops after steps
    # 3 and 6 (the logged lr is the one the step used), and not again at the epoch's end
    s = tiny_setup()
    lr0 = s.config.training.learning_rate
    cfg = s.config.replace(training={"batch_size": 1, "lr_decay": 0.5, "lr_decay_every": 3})
    from riga.training.trainer import Trainer

    def trainer(name, steps):
        return Trainer(cfg, Toy(8), None, out_dir=tmp_path / name, run=s.run, quiet=True,
                       max_steps=steps, checkpoint_every=0)

    rows = [r for r in trainer("full", 9).fit() if r["kind"] == "train"]
    lrs = [r["lr"] / lr0 for r in rows]
    assert lrs == pytest.approx([1, 1, 1, 0.5, 0.5, 0.5, 0.25, 0.25, 0.25])
    trainer("part", 4).fit()
    again = trainer("part", 9)
    again.resume()
    assert again.step == 4 and again.optimizer.param_groups[0]["lr"] == pytest.approx(0.5 * lr0)
    tail = [r for r in again.fit() if r["kind"] == "train"]
    assert [r["lr"] for r in tail] == pytest.approx([r["lr"] for r in rows[4:]])
    for a, b in zip(tail, rows[4:]):
        assert a["loss"] == pytest.approx(b["loss"], abs=1e-6, rel=1e-6)


def test_keyboard_interrupt_writes_a_checkpoint(tmp_path):
    calls = {"n": 0}

    def hook(src, tgt, T, rng):
        calls["n"] += 1
        if calls["n"] == 3:  # first pair of the second step
            raise KeyboardInterrupt
        return src, tgt, T

    tr = _trainer(tmp_path, "intr", n_val=0, augment=hook, checkpoint_every=0)
    with pytest.raises(KeyboardInterrupt):
        tr.fit()
    ck = tr.latest_checkpoint()
    assert ck is not None and ck.name == "step-000001"
    assert (ck / "model.safetensors").is_file() and (ck / "state.pt").is_file()


def test_cli_glue(tmp_path, monkeypatch):
    from riga.training import command as T, datasets
    from riga.training.config import DataConfig, load_train_config

    p = argparse.ArgumentParser()
    T.add_train_arguments(p)
    args = p.parse_args(["--config", str(TINY), "--out", str(tmp_path / "cli"), "--max-steps", "1", "--quiet"])
    original = datasets.build_datasets
    monkeypatch.setattr(datasets, "build_datasets", lambda data: (Toy(2), None))
    assert T.run_train(args) == 0
    assert (tmp_path / "cli" / "riga-final.safetensors").is_file()
    assert (tmp_path / "cli" / "checkpoints" / "step-000001" / "state.pt").is_file()
    args = p.parse_args(["--config", str(TINY), "--out", str(tmp_path / "cli"), "--max-steps", "2", "--quiet",
                         "--resume"])
    assert T.run_train(args) == 0
    assert (tmp_path / "cli" / "checkpoints" / "step-000002").is_dir()
    with pytest.raises(InputError, match="needs data.root"):
        original(DataConfig(kind="modelnet"))
    bad = tmp_path / "bad.yaml"
    bad.write_text("base: object\ndata: {kind: nonsense}\n")
    with pytest.raises(InputError):
        load_train_config(bad)


DDP_SCRIPT = """
import sys
sys.path.insert(0, {tests!r})
from test_training import Toy
from riga.training.config import load_train_config
from riga.training.trainer import Trainer
s = load_train_config({config!r})
tr = Trainer(s.config, Toy(4), Toy(1, seed=7), out_dir={out!r}, run=s.run, quiet=True, max_steps=2,
             checkpoint_every=0)
assert tr.dist.world == 2, tr.dist
tr.fit()
tr.export_weights()
tr.close()
"""


@pytest.mark.slow
def test_ddp_two_processes(tmp_path):
    out = tmp_path / "ddp"
    script = tmp_path / "ddp_train.py"
    script.write_text(DDP_SCRIPT.format(tests=str(Path(__file__).parent), config=str(TINY), out=str(out)))
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONWARNINGS": "ignore"}
    proc = subprocess.run(
        [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2",
         str(script)],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert (out / "checkpoints" / "step-000002" / "model.safetensors").is_file()
    assert (out / "riga-final.safetensors").is_file()
    import csv

    with open(out / "train_log.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["kind"] == "train"]
    assert [r["step"] for r in rows] == ["1", "2"]
    assert all(r["num_pairs"] == "4" for r in rows)  # 2 pairs per rank x 2 ranks
    assert all(math.isfinite(float(r["loss"])) for r in rows)


@pytest.mark.slow
def test_two_identical_runs_are_bit_identical_and_resume_is_exact(tmp_path):
    """Deterministic algorithms + per-(seed, epoch, pair) generators: same weights to the bit,
    with two intra-op threads (they differed by 1.4e-5 before), also across a resume."""
    threads = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        a = _trainer(tmp_path, "a", max_steps=3, checkpoint_every=0)
        a.fit()
        b = _trainer(tmp_path, "b", max_steps=3, checkpoint_every=0)
        b.fit()
        part = _trainer(tmp_path, "c", max_steps=2, checkpoint_every=0)
        part.fit()
        c = _trainer(tmp_path, "c", max_steps=3, checkpoint_every=0)
        c.resume()
        c.fit()
    finally:
        torch.set_num_threads(threads)
    sa, sb, sc = (t.model.state_dict() for t in (a, b, c))
    for k in sa:
        assert torch.equal(sa[k], sb[k]), k
        assert torch.equal(sa[k], sc[k]), k


def test_max_minutes_ends_a_time_boxed_run_with_weights(tmp_path, monkeypatch):
    """run.max_minutes stops fit() after that much wall time (a clock that moves 30 s per
    reading, so a 1-minute box ends after a step or two of the 4) and the weights are written."""
    import riga.training.loop as trainer_mod
    from riga.training.trainer import Trainer

    s = tiny_setup()
    s.run.max_minutes = 1.0
    s.run.val_every = 0
    tr = Trainer(s.config, Toy(4), None, out_dir=tmp_path / "boxed", run=s.run, augment=False, quiet=True)
    assert tr.total_steps() == 4
    clock = iter(range(0, 10_000, 30))
    monkeypatch.setattr(trainer_mod.time, "perf_counter", lambda: float(next(clock)))
    tr.fit()
    monkeypatch.undo()
    assert 1 <= tr.step < 4, tr.step
    assert tr.export_weights().is_file()
    tr.close()


@pytest.mark.slow
def test_sigterm_stops_riga_train_at_a_step_with_a_checkpoint(tmp_path):
    """`kill PID` on `riga train`: the handler only notes it, the step in hand finishes, a
    checkpoint is written and the exit code is 143 (128 + SIGTERM)."""
    import signal
    import time

    import yaml

    raw = yaml.safe_load(TINY.read_text())
    raw["training"]["epochs"] = 100
    raw["run"].update(val_every=0, checkpoint_every=0, out_dir=str(tmp_path / "run"))
    cfg = tmp_path / "long.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), RIGA_THREADS="1")
    p = subprocess.Popen([sys.executable, "-m", "riga.cli", "train", "--config", str(cfg), "--quiet"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    log = tmp_path / "run" / "train_log.csv"
    t0 = time.time()
    while time.time() - t0 < 240 and not (log.is_file() and len(log.read_text().splitlines()) >= 3):
        assert p.poll() is None, p.communicate()
        time.sleep(0.2)
    p.send_signal(signal.SIGTERM)
    assert p.wait(120) == 143, p.communicate()  # 128 + SIGTERM, the command line's signal policy
    cks = sorted((tmp_path / "run" / "checkpoints").glob("step-*"))
    assert cks and (cks[-1] / "model.safetensors").is_file()
