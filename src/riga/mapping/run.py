"""``riga map SCANS... --out DIR``: register sequence neighbours and loop-closure
candidates through a batch executor, optimise the pose graph, write the map.

SCANS are scan files in sequence order (or one folder, read in fragment-id order).
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from riga.batch.pairs import PairJob, scan_files
from riga.batch.store import PairResult
from riga.errors import InputError, RigaError, RunFailed
from riga.geometry.se3 import transform_points
from riga.mapping.edges import loop_pairs, odometry_pairs, parse_loops
from riga.mapping.options import add_map_arguments  # noqa: F401 (re-exported)
from riga.mapping.posegraph import Edge, PoseGraphResult, optimize_pose_graph, spanning_tree_poses

OUTPUT_NAMES = ("poses.txt", "poses.npy", "trajectory.log", "edges.json", "map.ply", "map.png")
MIN_EXTENT_VOXELS = 10.0  # the map voxel must be below a tenth of the largest scan's extent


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


def load_scans(paths: list[str], voxel: float = 0.025, sensors: np.ndarray | None = None) -> list:
    """The scans as PointClouds (with their sensors), checked before any registration: at least
    two, each readable, and ``voxel`` below a tenth of the largest one's extent."""
    from riga import load_cloud

    n = len(paths)
    if n < 2:
        raise RigaError(f"riga map needs at least two scans, got {n}")
    clouds = [load_cloud(p, name=f"scan {k}") for k, p in enumerate(paths)]
    extent = max(float(np.ptp(c.points, axis=0).max()) for c in clouds)
    if not voxel * MIN_EXTENT_VOXELS <= extent:
        raise InputError(f"--map-voxel {voxel:g} is too large for scans of extent {extent:.4g} (the largest): "
                         f"the map would hold a handful of points; give at most {extent / MIN_EXTENT_VOXELS:.3g}")
    if sensors is not None:
        sensors = np.asarray(sensors, dtype=np.float64)
        if sensors.shape != (n, 3):
            raise RigaError(f"sensors: expected ({n}, 3) positions, one per scan, got {sensors.shape}")
        clouds = [c.with_sensor(s) for c, s in zip(clouds, sensors)]
    return clouds


def build_map(paths: list[str], executor, loops: str = "auto", voxel: float = 0.025,
              extra_edges: list[Edge] | None = None, progress=None, prune_threshold: float = 0.25,
              preference_loop_closure: float = 1.0, sensors: np.ndarray | None = None,
              clouds: list | None = None) -> MapRun:
    """Register the pairs ``loops`` asks for (with ``executor``), optimise, return the map.

    Args:
        paths: scan files in sequence order. executor: a batch executor built with
            ``information=True``. loops: see :func:`riga.mapping.edges.parse_loops`.
        voxel: the map's voxel (also the information matrices' scale: distance 1.5·voxel).
        extra_edges: added before the optimisation (e.g. deliberately wrong ones, to test pruning).
        sensors: (n, 3) each scan's sensor position in its own frame (default: its origin).
        progress: callable(done, total) per finished pair.
        clouds: the scans already read by :func:`load_scans` (else read here).
    Raises:
        RunFailed: the registered pairs do not link every scan to scan 0 (no map).
    """
    from riga import interrupts

    n = len(paths)
    clouds = load_scans(paths, voxel, sensors) if clouds is None else clouds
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
            interrupts.checkpoint()  # a signal: stop after the pair in hand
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
    _check_linked(n, edges, [r for r, _ in results], paths)
    result = optimize_pose_graph(n, edges, max_correspondence_distance=1.5 * voxel,
                                 edge_prune_threshold=prune_threshold, preference_loop_closure=preference_loop_closure)
    return MapRun(result, [str(p) for p in paths], pts, anchors, [r for r, _ in results], voxel)


def _check_linked(n: int, edges: list[Edge], pairs: list[PairResult], paths) -> None:
    """Refuse a graph in which some scans are linked to scan 0 by no edge: their poses would be
    the identity, and the map a pile of unregistered scans."""
    linked, frontier = {0}, [0]
    adj: dict[int, set[int]] = {k: set() for k in range(n)}
    for e in edges:
        adj[e.source].add(e.target)
        adj[e.target].add(e.source)
    while frontier:
        for v in adj[frontier.pop()] - linked:
            linked.add(v)
            frontier.append(v)
    lost = [k for k in range(n) if k not in linked]
    if lost:
        failed = [r for r in pairs if r.status == "failed"]
        names = ", ".join(Path(str(paths[k])).name for k in lost[:5]) + (" ..." if len(lost) > 5 else "")
        reason = (f"{len(failed)} of {len(pairs)} pairs failed, the first {failed[0].job.j} -> {failed[0].job.i}: "
                  f"{failed[0].error}") if failed else "no pair linking them registered"
        raise RunFailed(f"scans {names} are linked to scan 0 by no registered pair ({reason}); no map written")


def _scan_paths(scans: list[str]) -> list[str]:
    paths = [str(p) for p in scan_files(scans[0])] if len(scans) == 1 and Path(scans[0]).is_dir() else list(scans)
    for p in paths:
        if not Path(p).is_file():
            raise RigaError(f"scan not found: {p}")
    if len(paths) < 2:
        raise RigaError(f"riga map needs at least two scans, got {len(paths)}")
    seen: dict[tuple, str] = {}
    for p in paths:
        st = os.stat(p)
        key = (st.st_dev, st.st_ino)
        if key in seen:
            raise InputError(f"scan {p} is given twice (as {seen[key]}): each scan is one node of the map")
        seen[key] = p
    return paths


def _sensors(path: str | None, n: int) -> np.ndarray | None:
    if not path:
        return None
    from riga import validate

    p = Path(path)
    try:
        text = p.read_bytes().decode("utf-8")
    except OSError as e:
        raise InputError(f"--sensors {path}: cannot read ({e.strerror or e})") from None
    except UnicodeDecodeError as e:
        raise InputError(f"--sensors {path} is not UTF-8 text (byte {e.start})") from None
    rows = []
    for ln, line in enumerate(text.splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        try:
            row = [float(v) for v in line.split()]
            if len(row) != 3:
                raise ValueError
        except ValueError:
            raise InputError(f"--sensors {path}:{ln}: expected 'x y z', got {line!r}") from None
        rows.append(row)
    arr = np.asarray(rows, dtype=np.float64).reshape(-1, 3)
    if len(arr) != n:
        raise InputError(f"--sensors {path}: {len(arr)} positions for {n} scans (one 'x y z' line per scan)")
    if not np.isfinite(arr).all():
        raise InputError(f"--sensors {path}: positions must be finite numbers")
    validate.coordinates(arr, f"--sensors {path}")
    return arr


def check_map_outputs(out, html) -> tuple[Path, Path | None]:
    """Where ``riga map`` writes, checked before any work: a folder it can create or write, an
    HTML file it can write that is none of the folder's own outputs."""
    from riga import validate

    folder = validate.output_dir(out, "--out")
    page = None
    if html:
        if Path(html).suffix.lower() not in (".html", ".htm"):
            raise InputError(f"--html must end in .html or .htm, got {str(html)!r}")
        parent = Path(os.path.abspath(html)).parent
        if parent == Path(os.path.abspath(folder)) and not parent.exists():  # inside the folder the map creates
            page = Path(html)
        else:
            page = validate.output_file(html, "--html")
        own = {os.path.abspath(folder / name) for name in OUTPUT_NAMES}
        if os.path.abspath(os.path.realpath(page)) in {os.path.realpath(o) for o in own}:
            raise InputError(f"--html {html} is one of the map's own outputs in {out}")
    return folder, page


def run_map(args) -> int:
    from riga import validate
    from riga.atomic import atomic_path
    from riga.batch.run import executor_from_args
    from riga.mapping.output import write_map_outputs

    out, html = check_map_outputs(args.out, args.html)
    paths = _scan_paths(args.scans)
    mode, _value = parse_loops(args.loops, len(paths))
    sensors = _sensors(args.sensors, len(paths))
    validate.preset(args.preset)
    save_html = None
    if html is not None:
        try:
            from riga.viz import save_map_html as save_html  # provided by riga.viz (HTML views)
        except ImportError as e:
            raise RigaError(f"--html needs riga.viz.save_map_html, not in this build ({e})") from e
    bar = None

    def progress(done, total):  # the bar appears with the first registered pair, not before the checks
        nonlocal bar
        if bar is None:
            from tqdm import tqdm

            bar = tqdm(unit="pair", file=sys.stderr, desc="map: registering pairs", dynamic_ncols=True)
        bar.total = total
        bar.update(done - bar.n)

    from riga import interrupts

    executor = None
    try:
        with interrupts.graceful():
            clouds = load_scans(paths, args.map_voxel, sensors)  # a bad scan fails before the model loads
            executor = executor_from_args(args, information=True)
            interrupts.checkpoint()
            m = build_map(paths, executor, args.loops, args.map_voxel, progress=None if args.quiet else progress,
                          clouds=clouds)
    finally:
        if executor is not None:
            executor.close()
        if bar is not None:  # a tqdm bar without a total has no truth value
            bar.close()
    files = write_map_outputs(out, m.names, m.clouds, m.result, _in_map(m), args.map_voxel)
    if save_html is not None:
        edges = [(e.target, e.source, ("odometry" if e.kind == "odometry" else "loop") if kept else "pruned")
                 for e, kept in zip(m.result.edges, m.result.kept)]
        with atomic_path(html, keep_name=True) as tmp:
            save_html(m.clouds, m.result.poses, edges, tmp, names=[Path(p).name for p in m.names])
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
