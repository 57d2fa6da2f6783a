"""``riga map SCANS... --out DIR``: register sequence neighbours and loop-closure
candidates through a batch executor, optimise the pose graph, write the map.

SCANS are scan files in sequence order (or one folder, read in fragment-id order).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from riga.batch.pairs import PairJob, scan_files
from riga.batch.store import PairResult
from riga.errors import RigaError
from riga.geometry.se3 import transform_points
from riga.mapping.edges import loop_pairs, odometry_pairs, parse_loops
from riga.mapping.posegraph import Edge, PoseGraphResult, optimize_pose_graph, spanning_tree_poses


@dataclass
class MapRun:
    """A built map: the pose-graph result, the scans' names and (N_k, 3) points, each scan's
    drawn position (its sensor, else its centroid) in its own frame, and the pair results."""

    result: PoseGraphResult
    names: list[str]
    clouds: list[np.ndarray]
    anchors: np.ndarray
    pairs: list[PairResult]
    voxel: float


def _edge(r: PairResult, kind: str) -> Edge | None:
    if r.status != "ok" or r.information is None:
        return None
    # a record i j: fragment j (source) into fragment i (target)
    return Edge(r.job.j, r.job.i, r.transformation, r.information, kind, bool(r.success), float(r.fitness))


def build_map(paths: list[str], executor, loops: str = "auto", voxel: float = 0.025,
              extra_edges: list[Edge] | None = None, progress=None, prune_threshold: float = 0.25,
              preference_loop_closure: float = 1.0, sensors: np.ndarray | None = None) -> MapRun:
    """Register the pairs ``loops`` asks for (with ``executor``), optimise, return the map.

    Args:
        paths: scan files in sequence order. executor: a batch executor built with
            ``information=True``. loops: see :func:`riga.mapping.edges.parse_loops`.
        voxel: the map's voxel (also the information matrices' scale: distance 1.5·voxel).
        extra_edges: added before the optimisation (e.g. deliberately wrong ones, to test pruning).
        sensors: (n, 3) each scan's sensor position in its own frame (default: its origin).
        progress: callable(done, total) per finished pair.
    """
    from riga import load_cloud

    n = len(paths)
    if n < 2:
        raise RigaError(f"riga map needs at least two scans, got {n}")
    clouds = [load_cloud(p, name=f"scan {k}") for k, p in enumerate(paths)]
    if sensors is not None:
        sensors = np.asarray(sensors, dtype=np.float64)
        if sensors.shape != (n, 3):
            raise RigaError(f"sensors: expected ({n}, 3) positions, one per scan, got {sensors.shape}")
        clouds = [c.with_sensor(s) for c, s in zip(clouds, sensors)]
    sens = [None if c.sensor is None else tuple(map(float, c.sensor)) for c in clouds]
    pts = [c.points for c in clouds]
    anchors = np.stack([c.sensor if c.sensor is not None else c.points.mean(0) for c in clouds])
    mode, value = parse_loops(loops, n)

    def job(i, j):
        return PairJob("map", i, j, n, str(paths[j]), str(paths[i]), sens[j], sens[i])

    def run(pairs, kind, done0, total):
        got = []
        for r in executor.map([job(i, j) for i, j in pairs]):
            got.append((r, kind))
            if progress:
                progress(done0 + len(got), total)
        return got

    odo = odometry_pairs(n)
    if mode == "spatial":
        results = run(odo, "odometry", 0, len(odo))
        chain = spanning_tree_poses(n, [e for e in (_edge(r, k) for r, k in results) if e is not None])
        cent = np.stack([transform_points(P, c.mean(0)[None])[0] for c, P in zip(pts, chain)])
        lp = loop_pairs(n, mode, value, cent)
        results += run(lp, "loop", len(odo), len(odo) + len(lp))
    else:
        lp = loop_pairs(n, mode, value)
        kinds = {p: "odometry" for p in odo} | {p: "loop" for p in lp}
        results = [(r, kinds[(r.job.i, r.job.j)]) for r, _ in run(odo + lp, "", 0, len(odo) + len(lp))]
    results.sort(key=lambda rk: (rk[0].job.i, rk[0].job.j))
    edges = [e for e in (_edge(r, k) for r, k in results) if e is not None and (e.success or e.kind == "odometry")]
    edges += list(extra_edges or [])
    result = optimize_pose_graph(n, edges, max_correspondence_distance=1.5 * voxel,
                                 edge_prune_threshold=prune_threshold, preference_loop_closure=preference_loop_closure)
    return MapRun(result, [str(p) for p in paths], pts, anchors, [r for r, _ in results], voxel)


def add_map_arguments(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    from riga.batch.run import add_executor_arguments

    p.add_argument("scans", nargs="+", metavar="SCANS", help="scan files in sequence order, or one folder")
    p.add_argument("--out", required=True, metavar="DIR", help="poses, trajectory.log, map.ply, map.png go here")
    p.add_argument("--loops", default="auto",
                   help="loop-closure candidates: auto (all up to 15 scans, else spatial:3), all, none, "
                        "window:K (up to K apart), spatial:R (centroids within R m under odometry)")
    p.add_argument("--map-voxel", type=float, default=0.025, metavar="M",
                   help="voxel of the merged map and of the edges' information matrices (default 0.025)")
    p.add_argument("--sensors", metavar="FILE",
                   help="text file, one 'x y z' line per scan: its sensor position in its own frame "
                        "(default: each scan's origin)")
    p.add_argument("--html", metavar="FILE", help="also an interactive view (riga.viz.save_map_html)")
    add_executor_arguments(p)
    return p


def run_map(args) -> int:
    from riga.batch.run import executor_from_args
    from riga.mapping.output import write_map_outputs

    paths = [str(p) for p in scan_files(args.scans[0])] if len(args.scans) == 1 and Path(args.scans[0]).is_dir() \
        else list(args.scans)
    for p in paths:
        if not Path(p).is_file():
            raise RigaError(f"scan not found: {p}")
    sensors = None
    if args.sensors:
        try:
            sensors = np.loadtxt(args.sensors, ndmin=2)
        except (OSError, ValueError) as e:
            raise RigaError(f"--sensors {args.sensors}: cannot read ({e})") from e
    save_html = None
    if args.html:
        try:
            from riga.viz import save_map_html as save_html  # provided by riga.viz (HTML views)
        except ImportError as e:
            raise RigaError(f"--html needs riga.viz.save_map_html, not in this build ({e})") from e
    bar = None
    if not args.quiet:
        from tqdm import tqdm

        bar = tqdm(unit="pair", file=sys.stderr, desc="map: registering pairs", dynamic_ncols=True)

    def progress(done, total):
        bar.total = total
        bar.update(done - bar.n)

    executor = executor_from_args(args, information=True)
    try:
        m = build_map(paths, executor, args.loops, args.map_voxel, progress=progress if bar else None,
                      sensors=sensors)
    finally:
        executor.close()
        if bar:
            bar.close()
    files = write_map_outputs(args.out, m.names, m.clouds, m.result, _in_map(m), args.map_voxel)
    if save_html is not None:
        edges = [(e.target, e.source, ("odometry" if e.kind == "odometry" else "loop") if kept else "pruned")
                 for e, kept in zip(m.result.edges, m.result.kept)]
        save_html(m.clouds, m.result.poses, edges, args.html, names=[Path(p).name for p in m.names])
    failed = [r for r in m.pairs if r.status == "failed"]
    for r in failed:
        print(f"riga: failed {r.job.j} -> {r.job.i}: {r.error}", file=sys.stderr)
    kept = sum(m.result.kept)
    print(f"{len(paths)} scans, {len(m.pairs)} pairs registered ({len(failed)} failed), "
          f"{len(m.result.edges)} edges, {len(m.result.edges) - kept} pruned; wrote {', '.join(map(str, files.values()))}")
    return 3 if failed else 0


def _in_map(m: MapRun) -> np.ndarray:
    P = m.result.poses
    return np.einsum("nij,nj->ni", P[:, :3, :3], m.anchors) + P[:, :3, 3]
