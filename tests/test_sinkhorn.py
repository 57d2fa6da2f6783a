"""Log-domain Sinkhorn with slack (paper Sec. 3.6): marginals and padding."""

import pytest
import torch

from riga.model.matching import SlackMatcher, log_sinkhorn, mutual_max_matches, sinkhorn_scaling


def _scores(P, R, C, seed=0):
    g = torch.Generator().manual_seed(seed)
    return torch.randn(P, R + 1, C + 1, generator=g, dtype=torch.float64) * 3


def test_marginals_after_100_iterations_with_padding():
    P, R, C = 4, 6, 5
    scores = _scores(P, R, C)
    row_mask = torch.ones(P, R, dtype=torch.bool)
    col_mask = torch.ones(P, C, dtype=torch.bool)
    row_mask[1, 4:] = False  # pair 1: 4 valid rows
    col_mask[2, 3:] = False  # pair 2: 3 valid columns
    row_mask[3, 1:] = False  # pair 3: a single valid row
    z = log_sinkhorn(scores, row_mask, col_mask, 100).exp()
    for p in range(P):
        m, n = int(row_mask[p].sum()), int(col_mask[p].sum())
        rows = z[p].sum(1)
        cols = z[p].sum(0)
        # every valid row and column sums to 1, the slack row to n and slack column to m;
        # the last update is the column one, so columns are exact and rows converged
        assert torch.allclose(cols[:C][col_mask[p]], torch.ones(n, dtype=torch.float64), atol=1e-9)
        assert abs(cols[C] - m) < 1e-9
        assert torch.allclose(rows[:R][row_mask[p]], torch.ones(m, dtype=torch.float64), atol=1e-5)
        assert abs(rows[R] - n) < 1e-5
        # padded rows/columns carry exactly zero mass
        assert torch.all(z[p, :R][~row_mask[p]] == 0)
        assert torch.all(z[p, :, :C][:, ~col_mask[p]] == 0)


def test_slack_matcher_gradients_finite_and_matches_valid():
    P, R, C, D = 3, 8, 8, 16
    g = torch.Generator().manual_seed(1)
    fx = torch.randn(P, R, D, generator=g, requires_grad=True)
    fy = torch.randn(P, C, D, generator=g)
    mx = torch.ones(P, R, dtype=torch.bool)
    my = torch.ones(P, C, dtype=torch.bool)
    mx[0, 5:] = False
    my[1, 2:] = False
    m = SlackMatcher(1.0, 100)
    log_z = m(fx, fy, mx, my)
    log_z[:, :R, :C][mx.unsqueeze(2) & my.unsqueeze(1)].sum().backward()
    assert torch.isfinite(fx.grad).all() and torch.isfinite(m.alpha.grad)
    matches = mutual_max_matches(log_z.detach(), mx, my)
    assert len(matches.pair) > 0
    assert mx[matches.pair, matches.row].all() and my[matches.pair, matches.col].all()
    # mutual: no row or column of a pair is used twice
    keys_r = set(zip(matches.pair.tolist(), matches.row.tolist()))
    keys_c = set(zip(matches.pair.tolist(), matches.col.tolist()))
    assert len(keys_r) == len(keys_c) == len(matches.pair)


def test_identical_descriptors_match_themselves():
    g = torch.Generator().manual_seed(2)
    f = torch.randn(1, 20, 32, generator=g, dtype=torch.float64) * 3
    mask = torch.ones(1, 20, dtype=torch.bool)
    log_z = SlackMatcher(1.0, 100).double()(f, f, mask, mask)
    m = mutual_max_matches(log_z, mask, mask)
    assert len(m.row) > 0 and torch.equal(m.row, m.col)


def test_fast_inference_path_equals_log_domain():
    P, R, C = 5, 9, 7
    scores = _scores(P, R, C, seed=3)
    row_mask = torch.rand(P, R, generator=torch.Generator().manual_seed(4)) > 0.3
    col_mask = torch.rand(P, C, generator=torch.Generator().manual_seed(5)) > 0.3
    row_mask[:, 0] = True
    col_mask[:, 0] = True
    a = log_sinkhorn(scores, row_mask, col_mask, 100).exp()
    b = sinkhorn_scaling(scores, row_mask, col_mask, 100).exp()
    assert torch.allclose(a, b, atol=1e-9)


def test_scaling_gradients_equal_log_domain():
    P, R, C = 3, 6, 5
    base = _scores(P, R, C, seed=7)
    row_mask = torch.ones(P, R, dtype=torch.bool)
    col_mask = torch.ones(P, C, dtype=torch.bool)
    row_mask[0, 4:] = False
    col_mask[1, 3:] = False
    w = torch.randn(P, R + 1, C + 1, generator=torch.Generator().manual_seed(8), dtype=torch.float64)
    grads = []
    for fn in (log_sinkhorn, sinkhorn_scaling):
        s = base.clone().requires_grad_(True)
        valid = torch.cat([row_mask, torch.ones(P, 1, dtype=torch.bool)], 1).unsqueeze(2) & \
            torch.cat([col_mask, torch.ones(P, 1, dtype=torch.bool)], 1).unsqueeze(1)
        (fn(s, row_mask, col_mask, 100) * w * valid).sum().backward()
        grads.append(s.grad)
    assert torch.allclose(grads[0], grads[1], atol=1e-7)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("scale, seed", [(0.5, 11), (0.5, 29), (4.0, 11)])
def test_stop_at_a_cycle_gives_every_iteration_exactly(dtype, scale, seed, monkeypatch):
    """Without a gradient the scaling loop stops once v repeats after one or two steps; the
    result must be bit for bit that of all the iterations (run with a graph, which never
    stops early), for both parities of the iteration count. Scores of spread 1.5 (the real
    pairs' Sinkhorn inputs stopped after 26-37 steps) must stop early in float32 (observed
    47 steps; seed 29 ends in a 2-cycle after 42); spread 12 converges too slowly to cycle
    within 100 (it runs them all)."""
    import riga.model.matching as matching

    P, R, C = 64, 20, 18
    scores = _scores(P, R, C, seed=seed).to(dtype) * scale
    gen = torch.Generator().manual_seed(12)
    row_mask, col_mask = torch.rand(P, R, generator=gen) > 0.2, torch.rand(P, C, generator=gen) > 0.2
    row_mask[:, 0] = col_mask[:, 0] = True
    checks = []
    real_cycle = matching._cycle
    monkeypatch.setattr(matching, "_cycle", lambda *a: checks.append(1) or real_cycle(*a))
    for iterations in (99, 100):
        checks.clear()
        with torch.no_grad():
            fast = sinkhorn_scaling(scores, row_mask, col_mask, iterations)
        steps = len(checks)
        full = sinkhorn_scaling(scores.clone().requires_grad_(True), row_mask, col_mask, iterations).detach()
        assert len(checks) == steps  # the graph-recording call checks nothing
        assert torch.equal(fast, full), iterations
        if dtype == torch.float32 and scale < 1:
            assert steps < 60, steps
