"""The whole path on virtual-scanner pairs (no real data needed): shipped weights, `riga demo`,
rotation invariance of the descriptors and equivariance of the registration.

Tolerances: descriptors of a rotated pair agree to 1e-4 relative in float64 (observed
~1e-12) with identical correspondences; the estimated pose of a moved source is the
original estimate composed with the motion, to 1e-6 in rotation and translation.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

import riga
from riga.cli import main
from riga.data import synthetic as S
from riga.evaluation.metrics import relative_rotation_error, relative_translation_error
from riga.geometry.se3 import axis_angle_to_matrix, inverse_transform, make_transform, random_rotation
from riga.config import RigaConfig
from riga.model.frame import prepare_frame
from riga.model.riga import RIGA
from riga.model.weights import shipped_weights, weights_config

SHIPPED = [p for p in ("indoor", "object") if shipped_weights(p) is not None]


@pytest.fixture(scope="module")
def indoor_pair():
    return S.make_indoor_pair(3, overlap_range=(0.5, 1.0), n_views=4, max_points=6000)


@pytest.fixture(scope="module")
def object_pair():
    return S.make_object_pair(4)


@pytest.mark.parametrize("preset", [pytest.param(p, marks=pytest.mark.slow) if p == "indoor" else p
                                    for p in SHIPPED])  # the indoor demo pair: ~30 s on a loaded 2-core machine
def test_shipped_weights_load_and_register_a_builtin_pair(preset, capsys):
    """`riga demo` with each shipped weight file: a large rotation, recovered."""
    cfg = weights_config(shipped_weights(preset))
    assert cfg is not None and cfg.name == preset  # the file carries its configuration
    assert main(["demo", "--preset", preset, "--json", "--quiet"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["rotation_deg"] > 120
    res = rep["result"]
    # success is the documented rule, whatever the count (a hint: docs/results.md)
    assert res["success"] == (res["num_inliers"] >= RigaConfig.preset(preset).estimator.min_inliers)
    if preset == "indoor":  # measured: RRE 0.33°, RTE 7.0 mm, 15-23 inliers within 10 cm (library versions)
        assert rep["rre_deg"] < 2.0 and rep["rte"] < 0.05 and res["num_inliers"] >= 10
        assert res["success"]  # min_inliers 12 (docs/results.md): a right pose like this one passes
        second = res["fpfh_pose"]  # policies.second_pose.enabled: below 50 inliers a second pose is estimated
        assert second["estimated"] == (second["riga_inliers"] < 50)
        assert ("second pose from FPFH matches" in rep["text"]) == second["estimated"]
    else:  # measured (SC² at 0.03): RRE 1.2°, RTE 0.014 (unit sphere); 2 correspondences within 0.03
        assert rep["rre_deg"] < 5.0 and rep["rte"] < 0.06


def test_registrator_leaves_the_callers_generators_alone():
    torch.manual_seed(123)
    expected = torch.rand(3)
    torch.manual_seed(123)
    a = riga.Registrator("indoor", weights=None, seed=7)
    assert torch.equal(torch.rand(3), expected)
    b = riga.Registrator("indoor", weights=None, seed=7)  # the same seed: the same untrained weights
    for (k, va), vb in zip(a.model.state_dict().items(), b.model.state_dict().values()):
        assert torch.equal(va, vb), k


def _descriptors(model, cfg, src, tgt):
    frames = [prepare_frame(c, cfg, n).frame for c, n in ((src, "source"), (tgt, "target"))]
    with torch.no_grad():
        return model(*frames)


@pytest.mark.parametrize("kind,structural_neighbors", [("indoor", 0), ("object", 0), ("indoor", 24)])
def test_descriptors_are_rotation_invariant_on_virtual_scans(kind, structural_neighbors, indoor_pair, object_pair):
    pair = indoor_pair if kind == "indoor" else object_pair
    cfg = RigaConfig.preset(kind).replace(sampling={"voxel_size": 0.0, "num_nodes": 128},
                                          network={"zero_init_residual": False, "num_blocks": 2,
                                                   "structural_neighbors": structural_neighbors})
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(0)
        model = RIGA.from_config(cfg).double().eval()
    base = _descriptors(model, cfg, pair.source, pair.target)
    rng = np.random.default_rng(1)
    A = make_transform(axis_angle_to_matrix(rng.normal(size=3), np.pi - 1e-3), rng.normal(size=3))
    B = make_transform(random_rotation(rng), rng.normal(size=3))
    out = _descriptors(model, cfg, pair.source.transformed(A), pair.target.transformed(B))
    for a, b in ((base.src, out.src), (base.tgt, out.tgt)):
        for name in ("local", "node", "point", "point_proj"):
            x, y = getattr(a, name), getattr(b, name)
            assert float((x - y).abs().max() / x.abs().max()) < 1e-4, name
    assert set(zip(base.src_rows.tolist(), base.tgt_rows.tolist())) == \
        set(zip(out.src_rows.tolist(), out.tgt_rows.tolist()))


@pytest.mark.slow
@pytest.mark.parametrize("estimator", ["ransac", "lgr", "sc2"])
def test_registration_is_equivariant_and_recovers_the_pose(estimator, indoor_pair):
    """Moving the source by A moves the estimate by A⁻¹; with the shipped indoor weights the
    estimate is the ground truth. The correspondences are the same rows exactly. For RANSAC this
    needs Open3D on one thread (:func:`~riga.registration.estimators.estimate_ransac`): on two,
    the same input gave a pose 3.6° apart on 1 run in 3 (Open3D issue #7475)."""
    reg = riga.Registrator("indoor", weights="default", dtype=torch.float64, voxel_size=0.0)
    res = reg.register(indoor_pair.source, indoor_pair.target, estimator=estimator, icp=False)
    rng = np.random.default_rng(2)
    A = make_transform(random_rotation(rng), rng.normal(size=3))
    moved = reg.register(indoor_pair.source.transformed(A), indoor_pair.target, estimator=estimator, icp=False)
    np.testing.assert_array_equal(res.correspondences, moved.correspondences)
    expected = res.transformation @ inverse_transform(A)
    # degrees: arccos near 1 turns a float64 rounding of the trace (~4e-16) into ~1e-6°
    assert relative_rotation_error(expected[:3, :3], moved.transformation[:3, :3]) < 1e-5
    assert relative_translation_error(expected[:3, 3], moved.transformation[:3, 3]) < 1e-6
    again = reg.register(indoor_pair.source, indoor_pair.target, estimator=estimator, icp=False)
    np.testing.assert_array_equal(again.transformation, res.transformation)  # the same seed, the same pose
    if reg.weights_path is not None and estimator == "ransac":  # LGR alone is off by ~25° on this pair
        # measured: RANSAC alone 4.5° / 0.37 m (the previous K = 0 weights 4.7° / 0.11 m), with
        # the preset's ICP 0.008° / 2 mm for both
        G = indoor_pair.transform
        assert res.success and relative_rotation_error(G[:3, :3], res.transformation[:3, :3]) < 8.0
        fine = reg.register(indoor_pair.source, indoor_pair.target, estimator=estimator, icp=True)
        assert fine.success and relative_rotation_error(G[:3, :3], fine.transformation[:3, :3]) < 0.5
        assert relative_translation_error(G[:3, 3], fine.transformation[:3, 3]) < 0.02


def test_reestimate_and_icp_on_the_kept_clouds(indoor_pair):
    reg = riga.Registrator("indoor", weights="default")
    res = reg.register(indoor_pair.source, indoor_pair.target, icp=False)
    assert res.estimator == reg.config.estimator.method and {"estimation_s", "matching_s"} <= set(res.timings.stages)
    refined = reg.reestimate(res, "lgr", icp=True)
    assert refined.estimator == "lgr+icp" and "icp_s" in refined.timings.stages
    np.testing.assert_array_equal(refined.correspondences, res.correspondences)
    assert 0.0 <= refined.fitness <= 1.0 and refined.info["inlier_threshold"] == reg.config.estimator.inlier_threshold
    if reg.weights_path is not None:  # ICP on the clouds tightens a trained estimate
        G = indoor_pair.transform
        assert relative_rotation_error(G[:3, :3], refined.transformation[:3, :3]) < 2.0


def test_the_two_clouds_prepare_the_same_in_two_threads_as_in_sequence(indoor_pair):
    """`Registrator.register` prepares source and target in two threads when torch may use two:
    every array of both frames equals the sequential result exactly, each thread's KD-tree
    queries run on one core (the sequence's on all), and a refusal names the source first, as
    in sequence."""
    from dataclasses import fields

    from riga.errors import InputError
    from riga.geometry.cloud import PointCloud
    from riga.geometry.neighbors import query_workers
    from riga.pipeline import Registrator

    reg = Registrator("indoor", weights=None)
    src, tgt = indoor_pair.source, indoor_pair.target
    workers = []
    prepare = reg.prepare

    def recorded(*a, **k):
        workers.append(query_workers())
        return prepare(*a, **k)

    reg.prepare = recorded
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(1)
        seq = reg._prepare_both(src, tgt, False)
        torch.set_num_threads(2)
        par = reg._prepare_both(src, tgt, False)
        assert workers == [-1, -1, 1, 1] and query_workers() == -1
        few = PointCloud(src.points[:5])
        with pytest.raises(InputError, match="^source has only 5 points"):
            reg._prepare_both(few, few, False)
        with pytest.raises(InputError, match="^target has only 5 points"):
            reg._prepare_both(src, few, False)
    finally:
        torch.set_num_threads(before)
    for a, b in zip(seq, par):
        assert np.array_equal(a.rows, b.rows) and np.array_equal(a.normals, b.normals)
        for f in fields(a.frame):
            x, y = getattr(a.frame, f.name), getattr(b.frame, f.name)
            assert (x is None and y is None) or torch.equal(x, y), f.name
