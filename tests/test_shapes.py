"""Procedural shape families (riga.data.synthetic.shapes), ShapePairs and the synthetic-shapes data kind."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from riga.data.synthetic.raycast import sample_surface
from riga.data.synthetic.shape_pairs import ShapePairs
from riga.data.synthetic.shapes import SHAPE_KINDS, grid_mesh, make_shape, near_symmetric, shape_shares
from riga.errors import InputError
from riga.geometry.sampling import sample_triangles
from riga.training.config import DataConfig
from riga.training.datasets import build_datasets


def _edges_shared_twice(F: np.ndarray) -> bool:
    E = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), 1)
    _, counts = np.unique(E, axis=0, return_counts=True)
    return bool((counts == 2).all())


@pytest.mark.parametrize("kind", [k for k in SHAPE_KINDS if k != "primitives"])
def test_every_family_is_closed_outward_and_in_the_unit_sphere(kind):
    for seed in range(3):
        mesh, got = make_shape(seed, kind=kind)
        assert got == kind
        V, F = np.asarray(mesh.vertices), np.asarray(mesh.triangles)
        assert abs(np.linalg.norm(V, axis=1).max() - 1.0) < 1e-9
        assert _edges_shared_twice(F), kind  # closed: every edge between two triangles
        tri = V[F]
        vol = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6
        assert vol > 1e-3, (kind, vol)  # outward winding encloses a positive volume


def test_shapes_are_deterministic_and_vary_with_the_seed():
    a, _ = make_shape(7, kind="bumps")
    b, _ = make_shape(7, kind="bumps")
    c, _ = make_shape(8, kind="bumps")
    assert np.array_equal(np.asarray(a.vertices), np.asarray(b.vertices))
    assert len(a.vertices) == len(c.vertices)
    assert np.abs(np.asarray(a.vertices) - np.asarray(c.vertices)).max() > 0.05


def test_near_symmetric_shapes_nearly_keep_their_symmetry_and_not_a_random_turn():
    for seed in range(3):
        rng = np.random.default_rng(seed)
        V, F, M = near_symmetric(rng, with_symmetry=True)
        P = sample_triangles(V, F, 3000, np.random.default_rng(0)).points
        r = np.linalg.norm(P - P.mean(0), axis=1).max()
        tree = cKDTree(P)
        sym = tree.query(P @ M[:3, :3].T)[0].mean() / r
        R = np.linalg.qr(np.random.default_rng(seed + 10).standard_normal((3, 3)))[0]
        c = P.mean(0)
        other = tree.query((P - c) @ R.T + c)[0].mean() / r
        assert sym < 0.05 and other > 2 * sym, (seed, sym, other)


def test_grid_mesh_and_shares_refuse_bad_input():
    with pytest.raises(InputError):
        grid_mesh(np.zeros((2, 5, 3)))
    with pytest.raises(InputError):
        shape_shares({"teapots": 1.0})
    with pytest.raises(InputError):
        shape_shares({"lathe": 0.0})
    kinds, p = shape_shares({"lathe": 1.0, "bumps": 3.0})
    assert kinds == ["lathe", "bumps"] and np.allclose(p, [0.25, 0.75])


def test_shape_pairs_follow_the_modelnet_protocol_exactly_without_noise():
    ds = ShapePairs(n=4, seed=3, protocol={"noise": False})
    for i in range(2):
        p = ds[i]
        assert len(p.source.points) == 768 and len(p.target.points) == 768
        si, ti = p.meta["source_index"], p.meta["target_index"]
        common, a, b = np.intersect1d(si, ti, return_indices=True)
        assert len(common) > 300  # the two crops overlap
        T = p.transform
        moved = p.source.points[a] @ T[:3, :3].T + T[:3, 3]
        assert np.abs(moved - p.target.points[b]).max() < 1e-9
        angle = np.degrees(np.arccos(np.clip((np.trace(T[:3, :3]) - 1) / 2, -1, 1)))
        assert 0 <= angle <= 180 and np.abs(T[:3, 3]).max() <= 0.5 + 1e-9
    assert np.array_equal(ds[1].source.points, ShapePairs(n=4, seed=3, protocol={"noise": False})[1].source.points)


def test_shape_pairs_read_mesh_files_and_refuse_bad_ones(tmp_path):
    from riga.data.synthetic.shapes import superquadric

    V, F = superquadric(np.random.default_rng(0))
    path = tmp_path / "blob.off"
    path.write_text("OFF\n%d %d 0\n" % (len(V), len(F)) + "".join("%.9f %.9f %.9f\n" % tuple(v) for v in V)
                    + "".join("3 %d %d %d\n" % tuple(f) for f in F))
    ds = ShapePairs(n=3, seed=0, root=tmp_path, meshes=["blob.off"], mesh_share=1.0)
    p = ds[0]
    assert p.meta["shape"] == "blob" and p.name.endswith("-blob")
    noise = np.abs(p.source.points).max()
    assert 0.9 < noise < 1.06  # the unit-sphere mesh plus noise clipped at 0.05
    with pytest.raises(InputError):
        ShapePairs(n=3, mesh_share=0.5)
    with pytest.raises(InputError):
        ShapePairs(n=3, root=tmp_path, meshes=["missing.off"], mesh_share=0.5)
    with pytest.raises(InputError):
        ShapePairs(n=3, shares={"nothing": 1.0})


def test_synthetic_shapes_data_kind_builds_train_and_validation_sets():
    train, val = build_datasets(DataConfig(kind="synthetic-shapes", train_pairs=5, val_pairs=2, seed=4,
                                           options={"shares": {"extrusion": 1.0}}))
    assert (len(train), len(val)) == (5, 2)
    assert train[0].meta["shape"] == "extrusion"
    assert not np.array_equal(train[0].source.points, val[0].source.points)
