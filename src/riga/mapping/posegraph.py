"""Global optimisation of fragment poses: Open3D's pose graph with line processes.

Nodes are fragment-to-map poses (fragment 0 is the map frame). An :class:`Edge`
``source -> target`` holds the registration ``T`` mapping the source fragment into the
target's frame, so it asks for ``inv(pose[target]) @ pose[source] ≈ T``, weighted by its
(6, 6) information matrix. Every edge is *uncertain*: Open3D gives each a line-process
weight and prunes those whose weight falls below ``edge_prune_threshold``
(Choi, Zhou, Koltun, CVPR 2015), which is what removes wrong loop closures (and wrong
odometry, which RANSAC on a symmetric room can produce just as well).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from riga.errors import InputError
from riga.geometry.se3 import inverse_transform


@dataclass
class Edge:
    """``transformation``: (4, 4) source fragment -> target fragment; ``information``: (6, 6).
    ``kind``: ``odometry`` (sequence neighbours), ``loop`` (loop-closure candidate) or
    ``injected`` (a deliberately wrong edge, for testing the pruning)."""

    source: int
    target: int
    transformation: np.ndarray
    information: np.ndarray
    kind: str = "loop"
    success: bool = True
    fitness: float = float("nan")


@dataclass
class PoseGraphResult:
    """``poses``: (n, 4, 4) fragment -> map (``poses[0]`` is the identity); ``initial``: the
    spanning-tree poses the optimisation started from; ``kept[e]``: edge e survived the
    pruning; ``edges``: the edges given."""

    poses: np.ndarray
    initial: np.ndarray
    edges: list[Edge]
    kept: list[bool] = field(default_factory=list)

    @property
    def pruned(self) -> list[Edge]:
        return [e for e, k in zip(self.edges, self.kept) if not k]


def _support(e: Edge) -> float:
    # Open3D's information[5, 5] is the number of correspondences within the distance
    return float(e.information[5, 5]) * (1.0 if e.success else 0.1)


def _close(A: np.ndarray, B: np.ndarray, rot_deg: float, trans: float) -> bool:
    D = inverse_transform(A) @ B
    c = np.clip((np.trace(D[:3, :3]) - 1) / 2, -1.0, 1.0)
    return bool(np.degrees(np.arccos(c)) <= rot_deg and np.linalg.norm(D[:3, 3]) <= trans)


def triangle_support(n: int, edges: list[Edge], rot_deg: float = 5.0, trans: float = 0.15) -> np.ndarray:
    """(E,) for each edge, the number of nodes k through which two other edges compose to
    (nearly) the same transform: a cycle-consistency vote that a wrong edge rarely gets."""
    rel: dict[tuple[int, int], list[np.ndarray]] = {}
    for e in edges:  # rel[(a, b)]: transforms mapping fragment b into fragment a
        rel.setdefault((e.target, e.source), []).append(e.transformation)
        rel.setdefault((e.source, e.target), []).append(inverse_transform(e.transformation))
    votes = np.zeros(len(edges), dtype=np.int64)
    for idx, e in enumerate(edges):
        t, s = e.target, e.source
        for k in range(n):
            if k in (s, t):
                continue
            if any(_close(A @ B, e.transformation, rot_deg, trans)
                   for A in rel.get((t, k), []) for B in rel.get((k, s), [])):
                votes[idx] += 1
    return votes


def spanning_tree_poses(n: int, edges: list[Edge]) -> np.ndarray:
    """(n, 4, 4) initial poses: a maximum spanning tree of the edges (Prim's algorithm from
    node 0), composed out from fragment 0. Edges rank first by tier (2: successful
    odometry, the sequence's own chain; 1: confirmed by at least one cycle of
    :func:`triangle_support`; 0: the rest, among them lone wrong loop closures), then by
    support (correspondences within the distance, a tenth for an unsuccessful result)
    times one plus the cycle votes. Nodes it cannot reach keep the identity."""
    import heapq

    poses = np.tile(np.eye(4), (n, 1, 1))
    adj: dict[int, list[tuple[float, int, np.ndarray]]] = {k: [] for k in range(n)}
    for e, votes in zip(edges, triangle_support(n, edges)):
        tier = 2 if (e.kind == "odometry" and e.success) else int(votes > 0)
        w = tier * 1e12 + _support(e) * (1 + votes)
        # pose[source] = pose[target] @ T and pose[target] = pose[source] @ inv(T)
        adj[e.target].append((w, e.source, e.transformation))
        adj[e.source].append((w, e.target, inverse_transform(e.transformation)))
    reached = {0}
    heap: list = []
    rel: list[tuple[int, np.ndarray]] = []  # (from node, relative pose) of each heap entry

    def push(u: int) -> None:
        for w, v, T in adj[u]:
            if v not in reached:
                heapq.heappush(heap, (-w, len(rel), v))
                rel.append((u, T))

    push(0)
    while heap:
        _w, idx, v = heapq.heappop(heap)
        if v in reached:
            continue
        u, T = rel[idx]
        poses[v] = poses[u] @ T
        reached.add(v)
        push(v)
    return poses


def optimize_pose_graph(n: int, edges: list[Edge], max_correspondence_distance: float = 0.0375,
                        edge_prune_threshold: float = 0.25, preference_loop_closure: float = 1.0,
                        initial: np.ndarray | None = None) -> PoseGraphResult:
    """Optimise ``n`` fragment poses under ``edges`` (Open3D global_optimization, Levenberg-Marquardt).

    Args:
        max_correspondence_distance: the distance the information matrices were computed at
            (it sets the line-process prior); edge_prune_threshold: line-process weight
            below which an edge is pruned; preference_loop_closure: Open3D's balance
            between odometry and loop closures.
        initial: (n, 4, 4) starting poses (default: :func:`spanning_tree_poses`).
    """
    import open3d as o3d

    if n < 1:
        raise InputError("a pose graph needs at least one node")
    for e in edges:
        if not (0 <= e.source < n and 0 <= e.target < n) or e.source == e.target:
            raise InputError(f"edge {e.source} -> {e.target} is not between two of the {n} nodes")
    reg = o3d.pipelines.registration
    init = spanning_tree_poses(n, edges) if initial is None else np.asarray(initial, dtype=np.float64)
    init = np.stack([inverse_transform(init[0]) @ P for P in init])  # fragment 0 is the map frame
    graph = reg.PoseGraph()
    for P in init:
        graph.nodes.append(reg.PoseGraphNode(P))
    for e in edges:
        graph.edges.append(reg.PoseGraphEdge(int(e.source), int(e.target), np.asarray(e.transformation, float),
                                             np.asarray(e.information, float), uncertain=True))
    option = reg.GlobalOptimizationOption(max_correspondence_distance=max_correspondence_distance,
                                          edge_prune_threshold=edge_prune_threshold,
                                          preference_loop_closure=preference_loop_closure, reference_node=0)
    with o3d.utility.VerbosityContextManager(o3d.utility.VerbosityLevel.Error):
        reg.global_optimization(graph, reg.GlobalOptimizationLevenbergMarquardt(),
                                reg.GlobalOptimizationConvergenceCriteria(), option)
    poses = np.stack([np.asarray(nd.pose) for nd in graph.nodes])
    poses = np.stack([inverse_transform(poses[0]) @ P for P in poses])
    left = [(ed.source_node_id, ed.target_node_id, np.asarray(ed.transformation)) for ed in graph.edges]
    kept = []
    for e in edges:
        hit = next((k for k, (s, t, T) in enumerate(left)
                    if s == e.source and t == e.target and np.allclose(T, e.transformation)), None)
        kept.append(hit is not None)
        if hit is not None:
            left.pop(hit)
    return PoseGraphResult(poses, init, list(edges), kept)


def absolute_trajectory_error(poses: np.ndarray, truth: np.ndarray, points: np.ndarray | None = None) -> np.ndarray:
    """Per-fragment position error (m) after aligning both trajectories at fragment 0.

    poses, truth: (n, 4, 4) fragment -> map / world; points: (n, 3) the point of each
    fragment whose position is compared (its sensor, in the fragment's frame; default
    its frame origin). Returns (n,); the ATE is its RMSE.
    """
    P = np.asarray(poses, dtype=np.float64)
    G = np.asarray(truth, dtype=np.float64)
    G = np.einsum("ij,njk->nik", inverse_transform(G[0]), G)
    P = np.einsum("ij,njk->nik", inverse_transform(P[0]), P)
    x = np.zeros((len(P), 3)) if points is None else np.asarray(points, dtype=np.float64)
    a = np.einsum("nij,nj->ni", P[:, :3, :3], x) + P[:, :3, 3]
    b = np.einsum("nij,nj->ni", G[:, :3, :3], x) + G[:, :3, 3]
    return np.linalg.norm(a - b, axis=1)


def rotation_errors_deg(poses: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """(n,) rotation error (degrees) of each fragment's pose after aligning at fragment 0."""
    P = np.asarray(poses, dtype=np.float64)
    G = np.asarray(truth, dtype=np.float64)
    out = []
    for k in range(len(P)):
        Rp = (inverse_transform(P[0]) @ P[k])[:3, :3]
        Rg = (inverse_transform(G[0]) @ G[k])[:3, :3]
        c = (np.trace(Rp.T @ Rg) - 1) / 2
        out.append(np.degrees(np.arccos(np.clip(c, -1, 1))))
    return np.asarray(out)
