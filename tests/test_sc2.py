"""SC² consensus: known poses from 95 % and 99 % outliers, clear errors for unusable input,
the same pose for the same seed, bounded memory at and above the correspondence cap."""

import tracemalloc

import numpy as np
import pytest
import torch

from riga.errors import RigaError
from riga.geometry.se3 import make_transform, random_rotation, rotation_angle
from riga.config import RigaConfig
from riga.model.matching import mutual_max_matches, row_topk_matches
from riga.registration.estimators import estimate_sc2
from riga.registration.sc2 import MAX_CORRESPONDENCES, sc2_consensus


def _problem(seed: int, n: int, outlier_ratio: float, noise: float = 0.005, extent: float = 2.0):
    """n correspondences in a room-sized box, a fraction ``outlier_ratio`` with random targets."""
    rng = np.random.default_rng(seed)
    T = make_transform(random_rotation(rng), rng.uniform(-2, 2, 3))
    src = rng.uniform(-extent, extent, (n, 3)) * [1.0, 1.0, 0.6]
    tgt = src @ T[:3, :3].T + T[:3, 3] + rng.normal(0, noise, (n, 3))
    bad = rng.permutation(n)[: int(round(outlier_ratio * n))]
    tgt[bad] = rng.uniform(-extent, extent, (len(bad), 3)) + T[:3, 3]
    good = np.ones(n, dtype=bool)
    good[bad] = False
    return T, src, tgt, good


def _errors(T, E):
    D = np.linalg.inv(T) @ E
    return np.degrees(rotation_angle(D[:3, :3])), float(np.linalg.norm(T[:3, 3] - E[:3, 3]))


@pytest.mark.parametrize("n, outliers", [(1000, 0.95), (2500, 0.99)])
def test_recovers_pose_from_mostly_outliers(n, outliers):
    T, src, tgt, good = _problem(3, n, outliers)
    r = sc2_consensus(src, tgt, inlier_threshold=0.05)
    rre, rte = _errors(T, r.transformation)
    assert rre < 1.0 and rte < 0.01, (rre, rte)
    # the inliers are the true correspondences (a random outlier lands within 5 cm rarely)
    assert r.inliers[good].mean() > 0.95 and r.inliers[~good].mean() < 0.01
    assert r.consensus_size >= 0.9 * good.sum()


def test_estimate_sc2_is_a_pose_estimate():
    T, src, tgt, good = _problem(4, 600, 0.9)
    est = estimate_sc2(src, tgt, inlier_threshold=0.05)
    assert est.transformation.shape == (4, 4) and est.inliers.shape == (600,)
    assert est.num_inliers >= 0.9 * good.sum()
    rre, rte = _errors(T, est.transformation)
    assert rre < 1.0 and rte < 0.01


def test_refuses_too_few_and_collinear():
    rng = np.random.default_rng(0)
    p = rng.normal(size=(2, 3))
    with pytest.raises(RigaError, match="at least 3"):
        sc2_consensus(p, p)
    line = np.outer(np.linspace(0, 1, 50), [1.0, 2.0, -0.5]) + [0.3, 0.1, 0.2]
    other = rng.normal(size=(50, 3))
    with pytest.raises(RigaError, match="source points .* collinear"):
        sc2_consensus(line, other)
    with pytest.raises(RigaError, match="target points .* collinear"):
        sc2_consensus(other, line)
    with pytest.raises(RigaError, match="NaN"):
        sc2_consensus(np.full((5, 3), np.nan), other[:5])
    with pytest.raises(RigaError, match=r"\(C, 3\)"):
        sc2_consensus(other, other[:, :2])
    with pytest.raises(RigaError, match="k1 >= k2"):
        sc2_consensus(other, other, k1=5, k2=10)


def test_same_seed_same_pose_and_draw_by_confidence():
    # 20000 correspondences, 0.5 % right: above the cap, a seeded draw ∝ confidence keeps
    # 2500, and the right ones (confidence 1 against 0.01) survive it
    T, src, tgt, good = _problem(5, 20000, 0.995)
    conf = np.where(good, 1.0, 0.01)
    a = sc2_consensus(src, tgt, conf, inlier_threshold=0.05, max_correspondences=2500, seed=7)
    b = sc2_consensus(src, tgt, conf, inlier_threshold=0.05, max_correspondences=2500, seed=7)
    c = sc2_consensus(src, tgt, conf, inlier_threshold=0.05, max_correspondences=2500, seed=8)
    assert np.array_equal(a.transformation, b.transformation) and np.array_equal(a.used, b.used)
    assert len(a.used) == 2500 and not np.array_equal(a.used, c.used)
    assert good[a.used].sum() >= 0.6 * good.sum()  # 100 right ones; a uniform draw would keep 12
    rre, rte = _errors(T, a.transformation)
    assert rre < 1.0 and rte < 0.01
    assert a.inliers.shape == (20000,)  # inliers are counted over all input correspondences


@pytest.mark.parametrize("n", [MAX_CORRESPONDENCES, 3 * MAX_CORRESPONDENCES])
def test_memory_bounded_by_the_cap(n):
    """NumPy allocations (traced) stay within the two (C, C) float32 matrices plus 25 %, C the cap;
    the torch temporaries of the distance blocks are (1024, C) and not traced."""
    cap = MAX_CORRESPONDENCES  # the default, the largest count the estimator takes as it is
    T, src, tgt, _ = _problem(6, n, 0.9)
    tracemalloc.start()
    try:
        r = sc2_consensus(src, tgt, inlier_threshold=0.05)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    c = min(n, cap)
    assert peak < 1.25 * 8 * c**2 + 64 * n + 2**20, (peak, c)
    assert len(r.used) == c
    rre, rte = _errors(T, r.transformation)
    assert rre < 1.0 and rte < 0.01


def test_row_topk_matches_contain_the_mutual_maxima():
    g = torch.Generator().manual_seed(0)
    log_z = torch.randn(4, 7, 6, generator=g, dtype=torch.float64) - 2
    mx = torch.ones(4, 6, dtype=torch.bool)
    mx[1, 4:] = False
    my = torch.ones(4, 5, dtype=torch.bool)
    my[2, 3:] = False
    mm = mutual_max_matches(log_z, mx, my)
    k2 = row_topk_matches(log_z, mx, my, 2)
    assert len(k2.pair) == 2 * int(mx.sum())  # two per valid row
    got = set(zip(k2.pair.tolist(), k2.row.tolist(), k2.col.tolist()))
    assert set(zip(mm.pair.tolist(), mm.row.tolist(), mm.col.tolist())) <= got
    assert all(my[p, c] for p, _, c in got)  # never a padded column
    z = log_z.exp()
    assert torch.allclose(k2.confidence, z[k2.pair, k2.row, k2.col])
    floor = float(k2.confidence.median())
    hi = row_topk_matches(log_z, mx, my, 2, floor)
    assert len(hi.pair) == int((k2.confidence > floor).sum())


def test_config_accepts_sc2_and_refuses_bad_sizes():
    cfg = RigaConfig.preset("indoor").replace(estimator={"method": "sc2"}, matching={"matches_per_row": 1})
    assert cfg.validate().estimator.method == "sc2"
    with pytest.raises(RigaError, match="sc2"):
        RigaConfig.preset("indoor").replace(estimator={"sc2_k2": 2}).validate()
    with pytest.raises(RigaError, match="matches_per_row"):
        RigaConfig.preset("indoor").replace(matching={"matches_per_row": -1}).validate()


def test_node_pairs_as_groups_outvote_a_dense_wrong_cluster():
    """30 right correspondences from 10 node pairs, against 60 from 5 node pairs that agree on
    one wrong pose (a wrong node pair yields several mutually consistent correspondences).
    Counted by correspondences the wrong pose wins; counted by node pairs the right one does."""
    rng = np.random.default_rng(7)
    T = make_transform(random_rotation(rng), rng.uniform(-1, 1, 3))
    W = make_transform(random_rotation(rng), rng.uniform(-1, 1, 3))
    centres = rng.uniform(-2, 2, (15, 3)) * [1.0, 1.0, 0.6]
    src, tgt, groups = [], [], []
    for g, c in enumerate(centres):
        k, pose = (3, T) if g < 10 else (12, W)
        p = c + rng.normal(0, 0.05, (k, 3))
        src.append(p)
        tgt.append(p @ pose[:3, :3].T + pose[:3, 3] + rng.normal(0, 0.003, (k, 3)))
        groups += [g] * k
    out = rng.uniform(-2, 2, (200, 3))
    src = np.vstack(src + [out])
    tgt = np.vstack(tgt + [rng.uniform(-2, 2, (200, 3))])
    groups = np.asarray(groups + list(range(100, 300)))
    plain = sc2_consensus(src, tgt, inlier_threshold=0.05, k1=12, k2=6)
    grouped = sc2_consensus(src, tgt, inlier_threshold=0.05, k1=12, k2=6, groups=groups)
    assert _errors(W, plain.transformation)[0] < 1.0  # the dense wrong cluster wins by count
    rre, rte = _errors(T, grouped.transformation)
    assert rre < 1.0 and rte < 0.02, (rre, rte)
    with pytest.raises(RigaError, match="groups"):
        sc2_consensus(src, tgt, groups=groups[:-1])


def test_sc2_products_on_torch_equal_numpys():
    """SC²'s products run on torch's thread pool (riga.registration.sc2._matmul): on 0/1
    compatibility matrices they are integer counts, equal to NumPy's to the bit; batched and
    non-contiguous inputs (fancy-indexed sets, a power-iteration vector) work as NumPy's `@`."""
    from riga.registration.sc2 import _matmul, leading_eigenvector

    rng = np.random.default_rng(3)
    hard = (rng.random((700, 700)) < 0.3).astype(np.float32)
    rows = hard[rng.choice(700, 40, replace=False)]
    assert np.array_equal(_matmul(rows, hard), rows @ hard)
    idx = rng.choice(700, (40, 60))
    local = hard[idx[:, :, None], idx[:, None, :]]  # (S, k1, k1)
    assert np.array_equal(_matmul(local, local), local @ local)
    sym = local * _matmul(local, local)
    sym = np.maximum(sym, sym.transpose(0, 2, 1))
    v = leading_eigenvector(sym)
    ref = np.linalg.eigh(sym.astype(np.float64))[1][..., -1]
    ref = ref * np.sign(ref.sum(-1, keepdims=True))
    cos = np.abs((v * ref).sum(-1)) / np.linalg.norm(v, axis=-1)
    assert v.shape == (40, 60) and (v >= 0).all() and cos.min() > 0.9999  # 10 power iterations: 1 − 1e-7 measured
