"""Sinkhorn with slack (paper Sec. 3.6): marginals and padding, bad inputs, shapes, gradients."""

import pytest
import torch

from riga.errors import InputError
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


# ---------------------------------------------------------------- Kornia's template: smoke, exception,
# cardinality, gradcheck; over both Sinkhorn implementations and the two dtypes the network runs in

SINKHORNS = pytest.mark.parametrize("sinkhorn", [log_sinkhorn, sinkhorn_scaling], ids=["log", "scaling"])
DTYPES = pytest.mark.parametrize("dtype", [torch.float32, torch.float64], ids=["float32", "float64"])


def _masks(P, R, C, seed, keep=0.7):
    """Random padding with at least one valid row and column per pair."""
    g = torch.Generator().manual_seed(seed)
    row_mask, col_mask = torch.rand(P, R, generator=g) < keep, torch.rand(P, C, generator=g) < keep
    row_mask[:, 0] = col_mask[:, 0] = True
    return row_mask, col_mask


def _check_marginals(z, row_mask, col_mask, atol):
    """Valid rows and columns of Z sum to 1, the slack row to n and the slack column to m;
    padded rows and columns carry no mass."""
    R, C = row_mask.shape[1], col_mask.shape[1]
    for p in range(z.shape[0]):
        m, n = int(row_mask[p].sum()), int(col_mask[p].sum())
        rows, cols = z[p].sum(1), z[p].sum(0)
        assert torch.allclose(rows[:R][row_mask[p]], torch.ones(m, dtype=z.dtype), atol=atol), p
        assert torch.allclose(cols[:C][col_mask[p]], torch.ones(n, dtype=z.dtype), atol=atol), p
        assert abs(float(rows[R]) - n) < atol * max(n, 1) and abs(float(cols[C]) - m) < atol * max(m, 1), p
        assert torch.all(z[p, :R][~row_mask[p]] == 0) and torch.all(z[p, :, :C][:, ~col_mask[p]] == 0), p


@SINKHORNS
@DTYPES
def test_smoke_keeps_the_dtype_and_gives_a_transport_plan(sinkhorn, dtype):
    scores = _scores(3, 6, 5, seed=21).to(dtype)
    row_mask, col_mask = torch.ones(3, 6, dtype=torch.bool), torch.ones(3, 5, dtype=torch.bool)
    log_z = sinkhorn(scores, row_mask, col_mask, 100)
    assert log_z.dtype == dtype and log_z.shape == scores.shape and torch.isfinite(log_z).all()
    _check_marginals(log_z.exp().double(), row_mask, col_mask, atol=1e-4 if dtype == torch.float32 else 1e-8)


_GOOD = (_scores(2, 3, 4, seed=0), torch.ones(2, 3, dtype=torch.bool), torch.ones(2, 4, dtype=torch.bool), 10)


@SINKHORNS
@pytest.mark.parametrize("which, bad, message", [
    (0, _GOOD[0][0], r"scores must be a \(P, R\+1, C\+1\) floating-point tensor, got a \(4, 5\) float64"),
    (0, _GOOD[0].long(), r"floating-point tensor, got a \(2, 4, 5\) int64"),
    (0, _GOOD[0].numpy(), r"floating-point tensor, got an object of type ndarray"),
    (0, torch.zeros(2, 0, 5, dtype=torch.float64), r"floating-point tensor, got a \(2, 0, 5\)"),
    (1, torch.ones(2, 4, dtype=torch.bool), r"row_mask must be a \(2, 3\) bool tensor .* got a \(2, 4\) bool"),
    (1, torch.ones(3, 3, dtype=torch.bool), r"row_mask must be a \(2, 3\) bool tensor"),
    (1, torch.ones(2, 3), r"row_mask must be a \(2, 3\) bool tensor .* got a \(2, 3\) float32"),
    (2, torch.ones(2, 5, dtype=torch.bool), r"col_mask must be a \(2, 4\) bool tensor .* got a \(2, 5\) bool"),
    (2, torch.ones(2, 4, dtype=torch.uint8), r"col_mask must be a \(2, 4\) bool tensor .* uint8"),
    (3, -1, r"iterations must be an integer >= 0, got -1"),
    (3, 2.5, r"iterations must be an integer >= 0, got 2.5"),
    (3, True, r"iterations must be an integer >= 0, got True"),
])
def test_bad_inputs_raise_input_error(sinkhorn, which, bad, message):
    args = list(_GOOD)
    args[which] = bad
    with pytest.raises(InputError, match=message):
        sinkhorn(*args)


def test_slack_matcher_refuses_bad_descriptors_and_modes():
    with pytest.raises(InputError, match="sinkhorn_mode must be 'scaling' or 'log', got 'exp'"):
        SlackMatcher(1.0, 10, mode="exp")
    m = SlackMatcher(1.0, 10)
    mask = torch.ones(2, 5, dtype=torch.bool)
    with pytest.raises(InputError, match=r"descriptors \(P, R, C\) and \(P, Cy, C\), got a \(2, 5, 8\) float32 "
                                         r"tensor and a \(2, 5, 6\) float32"):
        m(torch.randn(2, 5, 8), torch.randn(2, 5, 6), mask, mask)
    with pytest.raises(InputError, match=r"got a \(5, 8\) float32 tensor"):
        m(torch.randn(5, 8), torch.randn(2, 5, 8), mask, mask)
    with pytest.raises(InputError, match=r"row_mask must be a \(2, 5\) bool tensor .* got a \(2, 4\) bool"):
        m(torch.randn(2, 5, 8), torch.randn(2, 5, 8), mask[:, :4], mask)


@SINKHORNS
@DTYPES
@pytest.mark.parametrize("P, R, C", [(1, 1, 1), (1, 1, 7), (3, 9, 1), (4, 5, 6), (2, 16, 9), (0, 4, 3)])
def test_cardinality_with_padding(sinkhorn, dtype, P, R, C):
    """(P, R+1, C+1) out for (P, R+1, C+1) in, from one row or one column up, padded rows and
    columns exactly empty, and no node pair at all (P = 0) an empty result."""
    scores = _scores(P, R, C, seed=P * 100 + R * 10 + C).to(dtype)
    row_mask, col_mask = _masks(P, R, C, seed=R + C)
    log_z = sinkhorn(scores, row_mask, col_mask, 100)
    assert log_z.shape == (P, R + 1, C + 1) and log_z.dtype == dtype
    assert not torch.isnan(log_z).any()
    _check_marginals(log_z.exp().double(), row_mask, col_mask, atol=2e-3 if dtype == torch.float32 else 1e-5)


@SINKHORNS
def test_a_pair_with_every_row_padded_sends_all_column_mass_to_the_slack_row(sinkhorn):
    scores = _scores(2, 4, 3, seed=5)
    row_mask, col_mask = torch.ones(2, 4, dtype=torch.bool), torch.ones(2, 3, dtype=torch.bool)
    row_mask[1] = False
    z = sinkhorn(scores, row_mask, col_mask, 100).exp()
    assert not torch.isnan(z).any()
    assert torch.allclose(z[1, 4, :3], torch.ones(3, dtype=torch.float64), atol=1e-9)
    assert float(z[1].sum()) == pytest.approx(3.0, abs=1e-9)  # nothing but the slack row's n = 3
    _check_marginals(z[:1], row_mask[:1], col_mask[:1], atol=1e-5)  # the other pair unaffected


@SINKHORNS
def test_gradcheck(sinkhorn):
    scores = _scores(2, 3, 2, seed=9).requires_grad_(True)
    row_mask = torch.tensor([[True, True, False], [True, True, True]])
    col_mask = torch.tensor([[True, True], [True, False]])
    assert torch.autograd.gradcheck(lambda s: sinkhorn(s, row_mask, col_mask, 10), (scores,))


@pytest.mark.parametrize("mode", ["scaling", "log"])
def test_slack_matcher_gradcheck(mode):
    """Through the similarity, the slack α and the Sinkhorn, with padded rows and columns."""
    g = torch.Generator().manual_seed(13)
    fx = torch.randn(2, 3, 4, generator=g, dtype=torch.float64, requires_grad=True)
    fy = torch.randn(2, 2, 4, generator=g, dtype=torch.float64, requires_grad=True)
    alpha = torch.tensor(0.5, dtype=torch.float64, requires_grad=True)
    m = SlackMatcher(0.5, 10, mode).double()
    mask_x = torch.tensor([[True, True, False], [True, True, True]])
    mask_y = torch.tensor([[True, True], [True, False]])

    def f(a, b, slack):
        return torch.func.functional_call(m, {"alpha": slack}, (a, b, mask_x, mask_y))

    assert torch.autograd.gradcheck(f, (fx, fy, alpha))


def _z_domain_mutual_max(log_z, mask_x, mask_y, min_confidence=0.0, slack_rejects=False):
    """The rule on Z itself (the definition): row and column maxima of exp(log Z)."""
    z = log_z.exp()
    R, C = mask_x.shape[1], mask_y.shape[1]
    real = z[:, :R, :C].masked_fill(~(mask_x.unsqueeze(2) & mask_y.unsqueeze(1)), -1.0)
    best_col, best_row = real.argmax(2), real.argmax(1)
    conf = torch.gather(real, 2, best_col.unsqueeze(2)).squeeze(2)
    mutual = mask_x & (torch.gather(best_row, 1, best_col) == torch.arange(R).unsqueeze(0)) & (conf > min_confidence)
    if slack_rejects:
        mutual &= (conf > z[:, :R, C]) & (conf > torch.gather(z[:, R, :C], 1, best_col))
    p, r = torch.nonzero(mutual, as_tuple=True)
    return p, r, best_col[p, r], conf[p, r]


@pytest.mark.parametrize("slack_rejects", [False, True])
def test_mutual_maxima_of_log_z_are_those_of_z(slack_rejects):
    """The maxima are taken of log Z and only they are exponentiated; the matches are those of
    Z, padded (-1e4) entries, fully padded rows and columns included."""
    from riga.model.matching import row_topk_matches

    g = torch.Generator().manual_seed(0)
    seen = 0
    for _ in range(30):
        P, R, C = 20, 16, 19
        log_z = torch.randn(P, R + 1, C + 1, generator=g) * 3 - 2
        log_z[torch.rand(P, R + 1, C + 1, generator=g) < 0.15] = -1e4
        mx, my = torch.rand(P, R, generator=g) < 0.8, torch.rand(P, C, generator=g) < 0.8
        mx[0], my[1] = False, False
        got = mutual_max_matches(log_z, mx, my, 0.05, slack_rejects)
        want = _z_domain_mutual_max(log_z, mx, my, 0.05, slack_rejects)
        for a, b in zip(got, want):
            assert torch.equal(a, b)
        seen += len(got.pair)
        top = row_topk_matches(log_z, mx, my, 3, 0.05)
        z = log_z.exp()[:, :R, :C].masked_fill(~(mx.unsqueeze(2) & my.unsqueeze(1)), -1.0)
        conf, col = torch.topk(z, 3, dim=2)
        p, r, j = torch.nonzero(mx.unsqueeze(2) & (conf > 0.05), as_tuple=True)
        assert torch.equal(top.pair, p) and torch.equal(top.row, r) and torch.equal(top.col, col[p, r, j])
        assert torch.equal(top.confidence, conf[p, r, j])
    assert seen > 100  # the comparison saw many matches
