"""FPFH features and matches (riga.geometry.fpfh) and the ``policies.fpfh_matches.count`` switch.

Tolerances: FPFH of a rigidly moved cloud (normals moved with it) is the same up to
neighbours that move across the radius or the 100-neighbour cut by rounding: at least 60 % of
the rows agree to 1e-6 (observed 74-78 %) and the mean absolute difference is below 0.2 % of
the mean feature (observed 0.03 %); on a virtual
scan matched against a moved copy of itself more than half of the mutual matches land
within one voxel of the truth (observed ~0.9).
"""

from __future__ import annotations

import numpy as np
import pytest

from riga.data import synthetic as S
from riga.errors import InputError
from riga.geometry.fpfh import fpfh_correspondences, fpfh_features, mutual_matches
from riga.geometry.normals import estimate_normals, orient_normals
from riga.geometry.sampling import voxel_downsample
from riga.geometry.se3 import make_transform, random_rotation, transform_points
from riga.config import RigaConfig
from riga.pipeline import Registrator

VOXEL = 0.025


@pytest.fixture(scope="module")
def scan():
    pair = S.make_indoor_pair(3, overlap_range=(0.5, 1.0), n_views=4, max_points=6000)
    pts = pair.source.points[voxel_downsample(pair.source.points, VOXEL)]
    nrm = orient_normals(pts, estimate_normals(pts, k=30, radius=2 * VOXEL), "sensor", pair.source.sensor)
    return pair, pts, nrm


def _moved(pts, nrm, seed=0):
    rng = np.random.default_rng(seed)
    R = random_rotation(rng)
    T = make_transform(R, rng.uniform(-1, 1, 3))
    return T, transform_points(T, pts), nrm @ R.T


def test_fpfh_is_invariant_to_rigid_motion(scan):
    _, pts, nrm = scan
    f = fpfh_features(pts, nrm, VOXEL)
    _, pm, nm = _moved(pts, nrm)
    g = fpfh_features(pm, nm, VOXEL)
    assert f.shape == (len(pts), 33)
    assert (np.abs(f - g).max(1) < 1e-6).mean() > 0.6
    assert np.abs(f - g).mean() < 2e-3 * np.abs(f).mean()


def test_mutual_matches_of_a_moved_copy_are_mostly_right(scan):
    _, pts, nrm = scan
    T, pm, nm = _moved(pts, nrm, seed=1)
    si, ti, ratio = fpfh_correspondences(pts, nrm, pm, nm, VOXEL)
    assert len(si) > 0.3 * len(pts)
    right = np.linalg.norm(transform_points(T, pts[si]) - pm[ti], axis=1) < VOXEL
    assert right.mean() > 0.5
    assert np.all((ratio >= 0) & (ratio <= 1))
    # the most distinctive half is at least as right as all of them
    top, tt, _ = fpfh_correspondences(pts, nrm, pm, nm, VOXEL, max_matches=len(si) // 2)
    assert len(top) == len(si) // 2 and np.all(np.diff(top) > 0)
    assert (np.linalg.norm(transform_points(T, pts[top]) - pm[tt], axis=1) < VOXEL).mean() >= right.mean() - 0.02


@pytest.mark.slow
def test_matching_among_a_subset_of_points(scan):
    """``points``: features of all points, matches among a random subset of each cloud's rows:
    exactly the mutual matches of those rows' features, the same for the same seed, and all
    rows when ``points`` is at least the cloud's size. Matching a moved copy among 60 % of
    its points: the matches stay mostly right (more than half within a voxel, as above)."""
    _, pts, nrm = scan
    T, pm, nm = _moved(pts, nrm, seed=2)
    n = int(0.6 * len(pts))
    si, ti, ratio = fpfh_correspondences(pts, nrm, pm, nm, VOXEL, points=n, seed=5)
    rs = np.sort(np.random.default_rng(5).choice(len(pts), n, replace=False))
    rt = np.sort(np.random.default_rng(6).choice(len(pm), n, replace=False))
    ms, mt, mr = mutual_matches(fpfh_features(pts, nrm, VOXEL)[rs], fpfh_features(pm, nm, VOXEL)[rt])
    assert np.array_equal(si, rs[ms]) and np.array_equal(ti, rt[mt]) and np.allclose(ratio, mr)
    assert np.all(np.diff(si) > 0) and np.isin(si, rs).all() and np.isin(ti, rt).all()
    again = fpfh_correspondences(pts, nrm, pm, nm, VOXEL, points=n, seed=5)
    assert all(np.array_equal(a, b) for a, b in zip(again, (si, ti, ratio)))
    assert (np.linalg.norm(transform_points(T, pts[si]) - pm[ti], axis=1) < VOXEL).mean() > 0.5
    full = fpfh_correspondences(pts, nrm, pm, nm, VOXEL)
    for cap in (0, len(pts) + len(pm)):
        assert all(np.array_equal(a, b) for a, b in zip(fpfh_correspondences(pts, nrm, pm, nm, VOXEL, points=cap), full))


def test_mutual_matches_are_mutual():
    rng = np.random.default_rng(0)
    fs = rng.normal(size=(50, 8))
    perm = rng.permutation(50)
    si, ti, ratio = mutual_matches(fs, fs[perm] + 1e-3 * rng.normal(size=(50, 8)))
    assert len(si) == 50 and np.array_equal(perm[ti], si)
    assert ratio.min() > 0.5  # a near copy is far nearer than the second-nearest feature
    assert len(mutual_matches(fs[:0], fs)[0]) == 0


def test_mutual_matches_equal_brute_force():
    """The KD-tree path (principal axes, reverse queries of the nearest targets only) gives
    exactly the mutual nearest neighbours of the full distance matrix, with Lowe's ratio to
    1e-9, on histogram-like features of uneven spread, one case per seed."""
    for seed in range(3):
        rng = np.random.default_rng(seed)
        scale = np.exp(rng.normal(size=33))  # uneven spread per channel, as FPFH's bins
        fs = np.abs(rng.normal(size=(300, 33))) * scale
        ft = np.concatenate([fs[rng.permutation(300)[:200]] + 0.3 * rng.normal(size=(200, 33)) * scale,
                             np.abs(rng.normal(size=(150, 33))) * scale])
        D = np.linalg.norm(fs[:, None] - ft[None], axis=2)  # (300, 350)
        row, col = D.argmin(1), D.argmin(0)
        src = np.flatnonzero(col[row] == np.arange(300))
        d12 = np.sort(D[src], 1)[:, :2]
        si, ti, ratio = mutual_matches(fs, ft)
        assert 50 < len(src) < 300
        assert np.array_equal(si, src) and np.array_equal(ti, row[src])
        assert np.allclose(ratio, 1 - d12[:, 0] / d12[:, 1], atol=1e-9)


def test_fpfh_refuses_bad_input(scan):
    _, pts, nrm = scan
    with pytest.raises(InputError, match="voxel size"):
        fpfh_features(pts, nrm, 0.0)
    with pytest.raises(InputError, match="same shape"):
        fpfh_features(pts, nrm[:-1], VOXEL)


@pytest.mark.slow
def test_registrator_adds_fpfh_matches_as_their_own_groups(scan):
    pair = scan[0]
    base = Registrator(RigaConfig.preset("indoor").replace(matching={"fpfh_pose": False}), weights=None)
    cfg = RigaConfig.preset("indoor").replace(matching={"fpfh_matches": 300, "fpfh_pose": False})  # RIGA's poses
    reg = Registrator(cfg, weights=None)
    a = base.register(pair.source, pair.target, icp=False)
    b = reg.register(pair.source, pair.target, icp=False)
    n = b.info["fpfh_matches"]
    assert a.info["fpfh_matches"] == 0 and 0 < n <= 300
    assert len(b.correspondences) == len(a.correspondences) + n
    assert np.array_equal(b.correspondences[: len(a.correspondences)], a.correspondences)
    g = b.node_pair[len(a.correspondences):]
    assert len(np.unique(g)) == n and g.min() > a.node_pair.max()
    assert "fpfh_s" in b.timings.stages


def test_fpfh_matches_need_a_voxel_size():
    with pytest.raises(InputError, match="fpfh_matches"):
        RigaConfig.preset("indoor").replace(matching={"fpfh_matches": 10}, sampling={"voxel_size": 0.0}).validate()
    with pytest.raises(InputError, match="fpfh_matches"):
        RigaConfig.preset("indoor").replace(matching={"fpfh_matches": -1}).validate()
