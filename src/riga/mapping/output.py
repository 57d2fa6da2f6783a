"""What ``riga map`` writes: poses, a 3DMatch-format trajectory, the merged voxelised cloud
and a top-down PNG of the map with its pose graph."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from riga.geometry.se3 import transform_points
from riga.mapping.posegraph import PoseGraphResult


def merged_cloud(clouds: list[np.ndarray], poses: np.ndarray, voxel: float) -> np.ndarray:
    """(M, 3) all clouds (each (N_k, 3)) in the map frame, voxelised at ``voxel`` (Open3D)."""
    import open3d as o3d

    pts = np.concatenate([transform_points(P, c) for c, P in zip(clouds, poses)])
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    return np.asarray(pc.voxel_down_sample(voxel).points) if voxel > 0 else pts


def up_axis(points: np.ndarray) -> np.ndarray:
    """(3,) the direction of least extent of the map (PCA): for a room or a street, the
    vertical, which is what "seen from above" looks along."""
    c = points - points.mean(0)
    _, _, Vt = np.linalg.svd(c[:: max(1, len(c) // 20000)], full_matrices=False)
    return Vt[2]


def save_top_down_png(path: str | Path, merged: np.ndarray, result: PoseGraphResult, centres: np.ndarray,
                      title: str = "") -> Path:
    """Merged map (points coloured by height) seen from above, fragment positions as
    numbered nodes, kept edges grey (loop closures blue), pruned edges red dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    up = up_axis(merged)
    if np.dot(up, centres.mean(0) - merged.mean(0)) < 0:
        up = -up  # sensors sit above the floor's side of the map's mean, mostly
    a = np.cross(up, [1.0, 0, 0] if abs(up[0]) < 0.9 else [0, 1.0, 0])
    a /= np.linalg.norm(a)
    b = np.cross(up, a)
    proj = lambda X: np.stack([X @ a, X @ b], 1)  # noqa: E731
    P, C = proj(merged), proj(centres)
    h = merged @ up
    fig, ax = plt.subplots(figsize=(8, 8), dpi=110)
    order = np.argsort(h)
    ax.scatter(P[order, 0], P[order, 1], c=h[order], s=0.4, cmap="viridis", linewidths=0)
    for e, kept in zip(result.edges, result.kept):
        xs = [C[e.source, 0], C[e.target, 0]]
        ys = [C[e.source, 1], C[e.target, 1]]
        if kept:
            ax.plot(xs, ys, "-", color="0.3" if e.kind == "odometry" else "tab:blue", lw=1.2, alpha=0.8)
        else:
            ax.plot(xs, ys, "--", color="tab:red", lw=1.2)
    ax.scatter(C[:, 0], C[:, 1], s=40, c="white", edgecolors="black", zorder=3)
    for k, (x, y) in enumerate(C):
        ax.annotate(str(k), (x, y), fontsize=7, ha="center", va="center", zorder=4)
    n_pruned = sum(not k for k in result.kept)
    ax.set_title(title or f"{len(C)} scans, {len(result.edges)} edges ({n_pruned} pruned, red dashed)")
    ax.set_aspect("equal")
    ax.set_xlabel("m")
    fig.tight_layout()
    from riga.atomic import atomic_path

    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
    return Path(path)


def write_map_outputs(out: str | Path, names: list[str], clouds: list[np.ndarray], result: PoseGraphResult,
                      centres: np.ndarray, voxel: float) -> dict[str, Path]:
    """``poses.txt`` (one 4×4 per scan, in the order given, each after a ``# name`` line),
    ``poses.npy`` (n, 4, 4), ``trajectory.log`` (3DMatch format: record ``k k n`` then the
    pose of scan k in the map frame), ``edges.json`` (every edge and whether it was kept),
    ``map.ply`` (merged, voxelised) and ``map.png`` (from above)."""
    from riga.data.logio import LogRecord, write_log
    from riga.geometry.cloud import PointCloud
    from riga.geometry.io import save_cloud

    from riga.atomic import atomic_open, atomic_write_text, make_dirs

    out = make_dirs(out)
    n = len(result.poses)

    with atomic_open(out / "poses.txt", "w") as f:
        for name, P in zip(names, result.poses):
            f.write(f"# {name}\n")
            np.savetxt(f, P, fmt="%.10f")
    with atomic_open(out / "poses.npy", "wb") as f:
        np.save(f, result.poses)
    write_log(out / "trajectory.log", [LogRecord(k, k, n, P) for k, P in enumerate(result.poses)])
    edges = [{"source": e.source, "target": e.target, "kind": e.kind, "success": bool(e.success),
              "fitness": float(e.fitness), "support": float(e.information[5, 5]), "kept": bool(k),
              "transformation": np.asarray(e.transformation).tolist()} for e, k in zip(result.edges, result.kept)]
    atomic_write_text(out / "edges.json", json.dumps({"scans": names, "edges": edges}, indent=1))
    merged = merged_cloud(clouds, result.poses, voxel)
    save_cloud(out / "map.ply", PointCloud(merged))
    save_top_down_png(out / "map.png", merged, result, centres)
    return {k: out / v for k, v in (("poses", "poses.txt"), ("trajectory", "trajectory.log"),
                                    ("edges", "edges.json"), ("map", "map.ply"), ("png", "map.png"))}
