"""riga map: the virtual-scanner sequence, the pose graph (pruning wrong edges) and the CLI outputs."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from _scans import scan_folder, sequence

from riga.cli import main
from riga.geometry.overlap import overlap_ratio
from riga.data.logio import read_log
from riga.geometry.se3 import inverse_transform, make_transform, random_rotation
from riga.mapping import Edge, absolute_trajectory_error, optimize_pose_graph
from riga.mapping.edges import loop_pairs, parse_loops
from riga.mapping.posegraph import spanning_tree_poses, triangle_support


def _graph(n=10, noise=0.005, seed=0):
    rng = np.random.default_rng(seed)
    G = np.stack([np.eye(4)] + [make_transform(random_rotation(rng), rng.uniform(-2, 2, 3)) for _ in range(n - 1)])
    info = np.diag([2e3, 2e3, 2e3, 1e3, 1e3, 1e3])

    def noisy(T):
        return make_transform(Rotation.from_rotvec(rng.normal(0, noise, 3)).as_matrix(), rng.normal(0, noise, 3)) @ T

    edges = [Edge(j, i, noisy(inverse_transform(G[i]) @ G[j]), info.copy(), "odometry" if d == 1 else "loop")
             for i in range(n) for d in (1, 2) for j in [(i + d) % n]]
    return G, edges, info, rng


def test_spanning_tree_recovers_exact_poses():
    G, edges, _, _ = _graph(noise=0.0)
    P = spanning_tree_poses(len(G), edges)
    np.testing.assert_allclose(P, G, atol=1e-9)
    assert (triangle_support(len(G), edges) >= 1).all()


def test_pose_graph_prunes_wrong_loop_closures():
    G, edges, info, rng = _graph()
    # confident (same information as the real edges), wrong, between far-apart fragments
    wrong = [Edge(5, 0, make_transform(random_rotation(rng), [1.0, 0, 0]), info.copy(), "injected"),
             Edge(7, 2, make_transform(random_rotation(rng), [0, 1.0, 0]), info.copy(), "injected"),
             Edge(8, 3, make_transform(random_rotation(rng), [0, 0, 1.0]), info.copy(), "injected")]
    res = optimize_pose_graph(len(G), edges + wrong)
    assert [e.kind for e in res.pruned if e.kind == "injected"] == ["injected"] * 3
    err = absolute_trajectory_error(res.poses, G)
    assert np.sqrt(np.mean(err ** 2)) < 0.05
    assert err[0] == 0.0
    # without the line processes' help the wrong edges would have pulled the poses far off
    plain = absolute_trajectory_error(spanning_tree_poses(len(G), edges + wrong), G)
    assert np.sqrt(np.mean(plain ** 2)) < 0.05  # the cycle-consistent tree ignores them too


def test_loop_candidates():
    assert parse_loops("auto", 10) == ("all", 0.0) and parse_loops("auto", 40) == ("spatial", 3.0)
    assert loop_pairs(5, "window", 2) == [(0, 2), (1, 3), (2, 4)]
    c = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0.5, 0, 0]], float)
    assert loop_pairs(4, "spatial", 1.0, c) == [(0, 3), (1, 3)]
    from riga.errors import RigaError

    with pytest.raises(RigaError, match="window:K"):
        parse_loops("nearest", 5)


def test_virtual_scanner_sequence_is_a_closed_loop():
    from riga.data.sequence import make_scan_sequence

    seq = make_scan_sequence(seed=2, n_fragments=10, views=2, max_points=3000)
    assert len(seq) == 10 and seq.poses.shape == (10, 4, 4)
    world = [c.points @ P[:3, :3].T + P[:3, 3] for c, P in zip(seq.clouds, seq.poses)]
    neighbours = [overlap_ratio(world[k + 1], world[k], None, 0.05) for k in range(9)]
    assert min(neighbours) > 0.3
    assert overlap_ratio(world[9], world[0], None, 0.05) > 0.3  # the loop closes
    assert overlap_ratio(world[5], world[0], None, 0.05) < 0.1  # across the room: nothing shared
    # each fragment was moved: its sensor is not at its origin, and relative() agrees with the poses
    assert np.linalg.norm(seq.sensors, axis=1).min() > 0.05
    np.testing.assert_allclose(seq.relative(0, 1), inverse_transform(seq.poses[0]) @ seq.poses[1])


@pytest.mark.slow
def test_riga_map_cli(tmp_path_factory, capsys):
    base = tmp_path_factory.mktemp("map")
    scans = scan_folder(base, 4, move=True)
    out = base / "out"
    files = [str(scans / f"cloud_bin_{k}.ply") for k in range(4)]
    assert main(["map", *files, "--out", str(out), "--loops", "window:2", "--sensors",
                 str(scans / "sensors.txt"), "--html", str(out / "map.html"), "--quiet"]) == 0
    assert "4 scans, 5 pairs registered (0 failed)" in capsys.readouterr().out
    seq = sequence(4, True)
    poses = np.load(out / "poses.npy")
    err = absolute_trajectory_error(poses, seq.poses, seq.sensors)
    assert np.sqrt(np.mean(err ** 2)) < 0.05, err
    traj = read_log(out / "trajectory.log")
    assert [(t.i, t.j, t.n) for t in traj] == [(k, k, 4) for k in range(4)]
    np.testing.assert_allclose(np.stack([t.matrix for t in traj]), poses, atol=1e-7)
    edges = json.loads((out / "edges.json").read_text())["edges"]
    assert {(e["target"], e["source"]) for e in edges} <= {(0, 1), (1, 2), (2, 3), (0, 2), (1, 3)}
    from riga import load_cloud

    merged = load_cloud(out / "map.ply").points
    assert 2000 < len(merged) < 4 * 2500
    import matplotlib.image as mpimg

    img = mpimg.imread(out / "map.png")
    assert img.shape[0] > 500 and img.std() > 0.05  # a picture, not a blank canvas
    html = (out / "map.html").read_text()
    assert html.startswith("<!DOCTYPE html>") or "<html" in html[:500]
    assert "cloud_bin_3.ply" in html


def test_riga_map_refuses_bad_input(tmp_path, capsys):
    assert main(["map", str(tmp_path / "missing.ply"), str(tmp_path / "b.ply"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "scan not found" in err and "Traceback" not in err
