"""Scene maps with `riga map`'s code: RIGA edges beside FPFH + RANSAC edges, same pose graph.

    PYTHONPATH=src .venv/bin/python benchmarks/map_scenes.py [--scenes synthetic real]
        [--fragments 12] [--seed 0] [--inject 3] [--workers 1] [--out OUT]

synthetic: the virtual-scanner loop (riga.data.sequence, >= 10 fragments, each moved by
a random rigid motion), loop candidates ``spatial:2.5``; real: the 8 redkitchen fragments
0 1 4 5 6 7 21 34 of $RIGA_DATA/3dmatch (raw ones voxelised at 2.5 cm), each moved by a
random rigid motion, ground truth from the benchmarks' gt.log, loop candidates ``all``
(evaluation only). Into both graphs ``--inject`` wrong loop closures are added between
fragments that do not overlap (random transform, the information matrix of the graph's
strongest real edge), to show the line processes prune them. ATE: RMSE of the
fragments' sensor positions after aligning the map to the ground truth at fragment 0.
Writes map.png per scene and method under --out.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
REAL_IDS = (0, 1, 4, 5, 6, 7, 21, 34)


def synthetic_scene(args, folder: Path):
    from riga.data.sequence import make_scan_sequence

    seq = make_scan_sequence(args.seed, n_fragments=args.fragments)
    paths = [str(p) for p in seq.save(folder)]
    return paths, seq.poses, seq.sensors, "spatial:2.5"


def real_scene(args, folder: Path):
    from riga import PointCloud, load_cloud, save_cloud
    from riga.geometry.sampling import voxel_downsample
    from riga.data.logio import read_log
    from riga.geometry.se3 import make_transform, orthonormalize, random_rotation

    root = Path(args.data) / "3dmatch"
    rel = {}
    for bench in ("3DMatch", "3DLoMatch"):
        for r in read_log(root / "benchmarks" / bench / "7-scenes-redkitchen" / "gt.log"):
            rel[(r.i, r.j)] = make_transform(orthonormalize(r.matrix[:3, :3]), r.matrix[:3, 3])
    world = {0: np.eye(4)}  # fragment -> fragment 0, through gt.log records (i j: j into i)
    while len(world) < len(REAL_IDS):
        grown = False
        for (i, j), T in rel.items():
            if i in world and j in REAL_IDS and j not in world:
                world[j] = world[i] @ T
                grown = True
            elif j in world and i in REAL_IDS and i not in world:
                world[i] = world[j] @ np.linalg.inv(T)
                grown = True
        if not grown:
            raise SystemExit(f"gt.log does not connect fragments {set(REAL_IDS) - set(world)}")
    rng = np.random.default_rng(args.seed)
    paths, poses, sensors = [], [], []
    for k in REAL_IDS:
        f = root / "fragments" / "7-scenes-redkitchen"
        cand = [f / f"cloud_bin_{k}.pth", f / f"cloud_bin_{k}.npy"]
        raw = root / "raw" / "7-scenes-redkitchen"
        cand += [raw / f"cloud_bin_{k}.ply", raw / f"cloud_bin_{k}.pcd"]
        src = next(p for p in cand if p.is_file())
        pts = load_cloud(src).points
        if "raw" in src.parts:
            pts = pts[voxel_downsample(pts, 0.025)]
        M = make_transform(random_rotation(rng), rng.uniform(-1, 1, 3))
        out = folder / f"cloud_bin_{k}.ply"
        save_cloud(out, PointCloud(pts @ M[:3, :3].T + M[:3, 3]))
        paths.append(str(out))
        poses.append(world[k] @ np.linalg.inv(M))
        sensors.append(M[:3, 3])  # the fragment's first camera (its original origin), moved
    return paths, np.stack(poses), np.stack(sensors), "all"


def overlaps(paths, poses, radius=0.0375):
    from scipy.spatial import cKDTree

    from riga import load_cloud

    world = [load_cloud(p).points @ P[:3, :3].T + P[:3, 3] for p, P in zip(paths, poses)]
    n = len(world)
    ov = np.zeros((n, n))
    for i in range(n):
        tree = cKDTree(world[i])
        for j in range(n):
            if i != j:
                d, _ = tree.query(world[j][::4], k=1, distance_upper_bound=radius)
                ov[i, j] = np.isfinite(d).mean()
    return ov


def wrong_edges(n, ov, k, rng, template):
    from riga.geometry.se3 import make_transform, random_rotation
    from riga.mapping import Edge

    far = [(i, j) for i in range(n) for j in range(i + 2, n) if max(ov[i, j], ov[j, i]) < 0.02]
    rng.shuffle(far)
    return [Edge(j, i, make_transform(random_rotation(rng), rng.uniform(-1, 1, 3)), template.copy(), "injected", True)
            for i, j in far[:k]]


def stored_edges(folder: Path, paths):
    """The real (not injected) edges of an earlier run's edges.json, with their information
    matrices recomputed from the scans (the same function the workers use), and its time."""
    from riga import load_cloud
    from riga.batch.executors import information_matrix
    from riga.mapping import Edge

    doc = json.loads((folder / "edges.json").read_text())
    if len(doc["scans"]) != len(paths):
        raise SystemExit(f"{folder}: {len(doc['scans'])} scans stored, {len(paths)} here")
    clouds = [load_cloud(p).points for p in paths]
    edges = []
    for e in doc["edges"]:
        if e["kind"] == "injected":
            continue
        T = np.asarray(e["transformation"])
        info = information_matrix(clouds[e["source"]], clouds[e["target"]], T, 0.025)
        if abs(info[5, 5] - e["support"]) > 0.01 * e["support"] + 5:
            raise SystemExit(f"{folder}: edge {e['source']}->{e['target']} does not match these scans")
        edges.append(Edge(e["source"], e["target"], T, info, e["kind"], e["success"], e["fitness"]))
    run = json.loads((folder / "run.json").read_text()) if (folder / "run.json").is_file() else {}
    return edges, list(paths), clouds, run.get("seconds", float("nan")), run.get("pairs")


def run_method(method, paths, loops, args, truth, sensors, ov, out: Path):
    from riga.batch.executors import LocalExecutor, RegistrationSettings
    from riga.mapping.output import write_map_outputs
    from riga.mapping.posegraph import absolute_trajectory_error, optimize_pose_graph, rotation_errors_deg
    from riga.mapping.run import build_map

    t0 = time.perf_counter()
    if args.edges_from:
        real, names, clouds, secs, pairs = stored_edges(Path(args.edges_from) / out.parent.name / method, paths)
    else:
        ex = LocalExecutor(RegistrationSettings(method=method, seed=args.seed, information=True), args.workers)

        def progress(done, total):
            print(f"\r  {method}: {done}/{total} pairs, {time.perf_counter() - t0:.0f} s", end="", file=sys.stderr,
                  flush=True)

        try:
            m = build_map(paths, ex, loops, 0.025, progress=progress, sensors=sensors)
        finally:
            ex.close()
        print(file=sys.stderr)
        secs = time.perf_counter() - t0
        real, names, clouds, pairs = m.result.edges, m.names, m.clouds, len(m.pairs)
    n = len(paths)
    clean_res = optimize_pose_graph(n, real, max_correspondence_distance=1.5 * 0.025)
    template = max(real, key=lambda e: e.information[5, 5]).information
    inj = wrong_edges(n, ov, args.inject, np.random.default_rng(args.seed + 7), template)
    res = optimize_pose_graph(n, real + inj, max_correspondence_distance=1.5 * 0.025)
    err = absolute_trajectory_error(res.poses, truth, sensors)
    rot = rotation_errors_deg(res.poses, truth)
    clean = absolute_trajectory_error(clean_res.poses, truth, sensors)
    # a real edge is wrong when its transform is > 10 deg or > 20 cm off the ground truth
    from riga.mapping.posegraph import _close

    wrong_real = [not _close(np.linalg.inv(truth[e.target]) @ truth[e.source], e.transformation, 10, 0.2)
                  for e in real]
    kept = res.kept
    centres = np.einsum("nij,nj->ni", res.poses[:, :3, :3], sensors) + res.poses[:, :3, 3]
    write_map_outputs(out, names, clouds, res, centres, 0.025)
    (out / "run.json").write_text(json.dumps({"seconds": secs, "pairs": pairs}))
    return {
        "method": method, "pairs": pairs, "seconds": secs,
        "edges": len(real), "wrong_real_edges": int(sum(wrong_real)),
        "wrong_real_pruned": int(sum(w and not k for w, k in zip(wrong_real, kept[: len(real)]))),
        "right_real_pruned": int(sum((not w) and not k for w, k in zip(wrong_real, kept[: len(real)]))),
        "injected": len(inj), "injected_pruned": int(sum(not k for k in kept[len(real):])),
        "ate_rmse": float(np.sqrt(np.mean(err ** 2))), "ate_max": float(err.max()),
        "ate_rmse_no_injection": float(np.sqrt(np.mean(clean ** 2))),
        "rot_err_deg_max": float(rot.max()), "per_fragment_m": err.tolist(), "per_fragment_deg": rot.tolist(),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="+", default=["synthetic", "real"], choices=("synthetic", "real"))
    ap.add_argument("--fragments", type=int, default=12)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--inject", type=int, default=3)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--methods", nargs="+", default=["riga", "fpfh"])
    ap.add_argument("--data", default=str(ROOT.parent / "shared" / "data"))
    ap.add_argument("--out", default="map-benchmark")
    ap.add_argument("--edges-from", metavar="DIR",
                    help="skip the registrations: take the pair results from an earlier run's --out "
                         "(its edges.json; same scenes, seed and scans) and rerun the pose-graph stage")
    args = ap.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    from riga.machine import machine_line

    print(f"machine: {machine_line()}; {args.workers} worker process(es), 1 torch thread each")
    report = {}
    for scene in args.scenes:
        with tempfile.TemporaryDirectory() as tmp:
            paths, truth, sensors, loops = (synthetic_scene if scene == "synthetic" else real_scene)(args, Path(tmp))
            ov = overlaps(paths, truth)
            rows = [run_method(m, paths, loops, args, truth, sensors, ov, Path(args.out) / scene / m)
                    for m in args.methods]
        report[scene] = rows
        print(f"\n{scene}: {len(paths)} fragments, loops {loops}, {args.inject} wrong loop closures injected")
        print("| edges by | pairs | time s | wrong real edges (pruned) | right edges pruned | injected pruned "
              "| ATE RMSE cm (no injection) | max cm | max rot deg |")
        print("|---|---|---|---|---|---|---|---|---|")
        for r in rows:
            print(f"| {r['method']} | {r['pairs']} | {r['seconds']:.0f} | {r['wrong_real_edges']} "
                  f"({r['wrong_real_pruned']}) | {r['right_real_pruned']} | {r['injected_pruned']}/{r['injected']} "
                  f"| {100 * r['ate_rmse']:.2f} ({100 * r['ate_rmse_no_injection']:.2f}) | {100 * r['ate_max']:.1f} "
                  f"| {r['rot_err_deg_max']:.2f} |")
        if scene == "real":
            print("\nper-fragment position error, cm (rotation error, deg):")
            print("| fragment | " + " | ".join(str(k) for k in REAL_IDS) + " |")
            print("|---|" + "---|" * len(REAL_IDS))
            for r in rows:
                print(f"| {r['method']} | " + " | ".join(f"{100 * e:.1f} ({d:.1f})" for e, d in
                                                       zip(r["per_fragment_m"], r["per_fragment_deg"])) + " |")
    Path(args.out).mkdir(parents=True, exist_ok=True)
    (Path(args.out) / "map_scenes.json").write_text(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    from riga.errors import exit_on_error

    sys.exit(exit_on_error(main))
