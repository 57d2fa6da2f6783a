"""The benchmark suites, run from typed :class:`BenchmarkOptions` (no command line needed):
``run_suite(BenchmarkOptions(suite="objects", limit=2))``.

* ``real-scans`` (default): the 16 real pairs of ``3dmatch/pairs.json`` (voxelised ones
  only unless ``include_raw``), original and moved by ``motions`` seeded random motions per
  pair ("rotated"). Per method, benchmark (3DMatch / 3DLoMatch) and variant: IR (0.1 m),
  FMR (IR > 5 %), RR (RMSE₁ over the source points < 0.2 m, the rotated benchmark's
  criterion, used for both variants), RR (gt.info: the official residual ≤ 0.2², for pairs
  of the benchmark's gt.log with j − i > 1; moved estimates are mapped back to the original
  frames first), RRE/RTE (median over the successful pairs of a scene, mean over scenes).
  Plus the #samples sweep of Tables 3–4 / Fig. 6 for RIGA.
* ``objects``: Table 1's four settings on real meshes (and ModelNet40 HDF5).
* ``shapes``: objects on named shape sets (the held-out meshes, the shared ones), several seeds,
  mean / median RRE and RTE, shares within 1° / 5° / 10°, Chamfer (:mod:`.shape_suite`).
* ``runtime``: Table A1 (description / registration / total seconds per pair).
* ``ablations``: the real-scans metrics of several checkpoints.
* ``threedmatch`` / ``kitti``: the full data sets in their public layouts.
* ``lidar``: moved scan pairs of a posed LiDAR sequence at gaps of 2-48 scans, riga beside
  KISS-Matcher and the FPFH baselines (:mod:`riga.evaluation.lidar_suite`).

Every suite that scores registrations (real-scans, threedmatch, kitti) also tables, for each RIGA
row, the pose by RIGA's own correspondences beside the pipeline's (:func:`own_pose_section`).

Outputs: ``<out>/<suite>.md``, ``<out>/<suite>.json`` and, with a sweep, ``<out>/ir_vs_samples.png``.
"""

from __future__ import annotations

import json
import time
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from riga.errors import InputError
from riga.evaluation.methods import METHODS, build_methods
from riga.evaluation.scoring import GtInfo, Job, PairResult, group_results, run_pairs, summarize
from riga.evaluation.suite_parts import (  # noqa: F401  (the suites' shared parts, re-exported)
    LIDAR_GAPS, LIDAR_METHODS, SuiteOutput, baseline_voxel, common_lines, make_registrator, preset_for, section, warm_up,
)
from riga.evaluation.tables import (
    fmt_cell, jsonable, markdown_table, method_label, methods_block, model_block, own_pose_table, plot_ir_vs_samples,
    registration_table, samples_table, versions,
)


SUITES = ("real-scans", "objects", "shapes", "runtime", "ablations", "threedmatch", "kitti", "lidar")
DEFAULT_SAMPLES = (5000, 2500, 1000, 500, 250)
OBJECT_SETTINGS = (("unseen", 45.0), ("unseen", 180.0), ("noise", 45.0), ("noise", 180.0))
OBJECT_DIRS = ("scanned-and-cad-models", "modelnet40-meshes")
MESH_SUFFIXES = (".obj", ".off", ".ply", ".stl")


# --------------------------------------------------------------------------- suites


def gt_table(bench_dir: Path | None) -> dict[tuple[str, int, int], GtInfo]:
    """(scene, i, j) -> GtInfo for every scene folder of a benchmark folder (empty when absent)."""
    from riga.data.logio import read_info, read_log

    table: dict[tuple[str, int, int], GtInfo] = {}
    if bench_dir is None or not Path(bench_dir).is_dir():
        return table
    for scene in sorted(p for p in Path(bench_dir).iterdir() if p.is_dir()):
        log, info = scene / "gt.log", scene / "gt.info"
        if not (log.is_file() and info.is_file()):
            continue
        for g, inf in zip(read_log(log), read_info(info)):
            if (g.i, g.j) == (inf.i, inf.j):
                table[(scene.name, g.i, g.j)] = GtInfo(g.matrix, inf.info)
    return table


def gt_for(table, scene, i, j, min_gap: int = 1) -> GtInfo | None:
    if i is None or j is None or int(j) - int(i) <= min_gap:  # the protocol counts j - i > 1 only
        return None
    return table.get((str(scene), int(i), int(j)))


def round_robin_limit(groups: dict[str, list], limit: int | None) -> set:
    """Keep ``limit`` keys alternating over the groups (so a small run sees every benchmark)."""
    keys = {g: list(dict.fromkeys(v)) for g, v in groups.items()}
    if limit is None:
        return {k for v in keys.values() for k in v}
    chosen: list = []
    depth = 0
    while len(chosen) < limit and any(depth < len(v) for v in keys.values()):
        for v in keys.values():
            if depth < len(v) and len(chosen) < limit:
                chosen.append(v[depth])
        depth += 1
    return set(chosen)


def real_scan_jobs(data_root: Path, *, motions: int = 1, seed: int = 0, include_raw: bool = False,
                   limit: int | None = None, original: bool = True) -> list[Job]:
    """The pairs.json pairs as jobs: original (if ``original``) and ``motions`` moved copies each."""
    from riga.data.threedmatch import pairs_from_json

    pairs = pairs_from_json(data_root, motions=motions, seed=seed, include_original=original)
    pairs = [p for p in pairs if include_raw or not str(p.meta.get("kind", "")).startswith("raw")]
    groups: dict[str, list] = {}
    for p in pairs:
        groups.setdefault(str(p.meta.get("benchmark")), []).append(p.meta["pair"])
    keep = round_robin_limit(groups, limit)
    bench_root = Path(data_root) / "3dmatch" / "benchmarks"
    tables = {b: gt_table(bench_root / b) for b in groups}
    jobs = []
    for p in pairs:
        if p.meta["pair"] not in keep:
            continue
        b = str(p.meta.get("benchmark"))
        gt = gt_for(tables.get(b, {}), p.meta.get("scene"), p.meta.get("i"), p.meta.get("j"))
        jobs.append(Job(p, b, "original" if p.meta.get("copy") is None else "rotated", gt))
    if not jobs:
        raise InputError(f"no real-scan pairs selected from {data_root}")
    return jobs


OWN_POSE_LINES = [
    "Per RIGA row, the pose by RIGA's own correspondences ('own': the pose before the FPFH second pose "
    "(`policies.second_pose`) may replace it; the final pose where the second pose was not estimated) beside "
    "the pipeline's final pose, on the same pairs and by the same rules (RR by RMSE < 0.2 m; RRE/RTE medians "
    "over each one's successful pairs). RR oracle: the better of the two poses by the ground truth. FPFH pose "
    "kept / estimated: pairs. Kept: gained = pairs the pipeline registers and RIGA's own pose does not; lost = "
    "the other way round.",
]


def own_pose_section(results, methods, fmr_threshold: float) -> tuple[str, list[dict]]:
    """(Markdown section, JSON rows) of :func:`~riga.evaluation.tables.own_pose_table`; ('', [])
    without RIGA rows."""
    table, raw = own_pose_table(results, methods, fmr_threshold)
    if not table:
        return "", raw
    return "\n" + section("RIGA's own pose beside the pipeline's", OWN_POSE_LINES) + table, raw


def suite_real_scans(args: BenchmarkOptions, machine: str) -> SuiteOutput:
    from riga.paths import data_root

    root = Path(args.data_root) if args.data_root else data_root()
    reg = make_registrator(preset_for(args, "indoor"), args.weights, args.seed)
    voxel = baseline_voxel(args, reg, 0.025)
    methods = build_methods(args.methods, reg, voxel, args.seed)
    jobs = real_scan_jobs(root, motions=args.motions, seed=args.seed, include_raw=args.include_raw,
                          limit=args.limit)
    samples = [int(n) for n in args.samples]
    results = run_pairs(jobs, methods, ir_threshold=args.ir_threshold, samples=samples, seed=args.seed,
                        progress=not args.quiet, desc="real-scans")
    table, raw = registration_table(results, methods, args.fmr_threshold, args.ir_threshold)
    files = []
    md = section("Real scans: 3DMatch / 3DLoMatch pairs of pairs.json (paper Tables 2–4 metrics)",
                 common_lines(args, reg, machine) + [
                     f"{len({j.pair.meta['pair'] for j in jobs})} ground-truth pairs"
                     f"{' (voxelised only)' if not args.include_raw else ''}; 'rotated' = each cloud moved by an "
                     f"independent random rotation (uniform on SO(3)) and translation, {args.motions} motion(s) "
                     f"per pair (seed {args.seed}).",
                     f"IR: fraction of correspondences within {args.ir_threshold:g} m under the ground truth; FMR: "
                     f"pairs with IR > {args.fmr_threshold:g}; RR: RMSE (rms over all source points) < 0.2 m "
                     "(rotated-benchmark criterion, both variants); RR gt.info: official 3DMatch residual ≤ 0.2² "
                     "on the pairs of the benchmark's gt.log with j − i > 1 (count in brackets); RRE/RTE: median "
                     "over successful (RR) pairs per scene, mean over scenes; per-scene means, then mean over "
                     "scenes; s/pair: description + registration seconds.",
                 ]) + table
    own_md, own_raw = own_pose_section(results, methods, args.fmr_threshold)
    md += own_md
    payload = {**methods_block(methods), "baseline_voxel": voxel, "summary": raw, "own_pose": own_raw}
    if samples and any(r.samples for r in results):
        st, sraw = samples_table(results, samples, "riga-ransac", args.fmr_threshold)
        png = plot_ir_vs_samples(sraw, samples, Path(args.out) / "ir_vs_samples.png", reg.config.name)
        files.append(png)
        md += "\n" + section("RIGA with different numbers of samples (paper Tables 3–4, Fig. 6)", [
            "Correspondences of RIGA + RANSAC drawn without replacement with probability ∝ confidence "
            "(all when fewer), pose re-estimated by RANSAC on the sample; IR on the sample, RR by RMSE < 0.2 m.",
            f"Plot: `{png}`.",
        ]) + st
        payload["samples"] = {"numbers": samples, "summary": sraw}
    payload["pairs"] = [r.to_dict() for r in results]
    return SuiteOutput(md, {**model_block(reg), **payload}, files)


def object_pairs(args: BenchmarkOptions, setting: str, angle: float):
    """(pairs, source description) for one Table 1 setting."""
    from riga.data.modelnet import ModelNet40Pairs, ModelNetMeshPairs, ModelNetProtocol, make_modelnet_pair, pair_rng

    noise = setting == "noise"
    if args.modelnet_root:
        proto = ModelNetProtocol(categories="all" if noise else "unseen", max_angle_deg=angle, noise=noise)
        ds = ModelNet40Pairs(args.modelnet_root, "test", proto)
        n = len(ds) if args.limit is None else min(args.limit, len(ds))
        return [ds[i] for i in range(n)], f"ModelNet40 HDF5 test split at {args.modelnet_root}"
    proto = ModelNetProtocol(max_angle_deg=angle, noise=noise)
    paths = mesh_paths(args)
    ds = ModelNetMeshPairs(paths, proto, points_per_mesh=max(proto.num_points, 2048), seed=args.seed)
    n = len(ds) if args.limit is None else min(args.limit, len(ds))
    pairs = []
    for m in range(n):
        for k in range(args.pairs_per_mesh):
            if k == 0:
                pairs.append(ds[m])
            else:
                idx = k * len(ds) + m
                pairs.append(make_modelnet_pair(ds.points(m), pair_rng(proto, idx, train=False), proto,
                                                name=f"mesh/{m:03d}/{ds.paths[m].stem}/{k}",
                                                meta=dict(dataset="meshes", index=m, path=str(ds.paths[m]))))
    return pairs, f"{n} real meshes × {args.pairs_per_mesh} pair(s)"


def mesh_paths(args: BenchmarkOptions) -> list[Path]:
    if args.meshes:
        return [Path(p) for p in args.meshes]
    from riga.paths import data_root

    base = (Path(args.data_root) if args.data_root else data_root()) / "objects"
    paths = [p for d in OBJECT_DIRS for p in sorted((base / d).glob("*")) if p.suffix.lower() in MESH_SUFFIXES]
    if not paths:
        raise InputError(f"no meshes under {base}/{{{','.join(OBJECT_DIRS)}}}; pass --meshes FILE ...")
    return paths


def suite_objects(args: BenchmarkOptions, machine: str) -> SuiteOutput:
    reg = make_registrator(preset_for(args, "object"), args.weights, args.seed)
    voxel = baseline_voxel(args, reg, 0.05)
    methods = build_methods(args.methods, reg, voxel, args.seed)
    jobs, source = [], ""
    for setting, angle in OBJECT_SETTINGS:
        pairs, source = object_pairs(args, setting, angle)
        for p in pairs:
            p.meta.setdefault("scene", "objects")
            jobs.append(Job(p, setting if args.modelnet_root or setting == "noise" else "unseen (no noise)",
                            f"[0, {angle:g}°]"))
    results = run_pairs(jobs, methods, ir_threshold=args.ir_threshold_objects, rr_rule="rmse",
                        rmse_threshold=args.rmse_threshold_objects, progress=not args.quiet, desc="objects")
    rows, raw = [], []
    for (bench, variant, method), rs in group_results(results).items():
        s = summarize(rs)
        raw.append({"setting": bench, "rotation": variant, "method": method, **s})
        rows.append([bench, variant, method_label(methods, method), s["n"], fmt_cell(s["rre_mean"], 3), fmt_cell(s["rte_mean"], 4),
                     fmt_cell(s["rmse_mean"], 4), fmt_cell(s["rr"], 1, 100), fmt_cell(s["ir"], 1, 100), fmt_cell(s["total_s"], 2)])
    table = markdown_table(["Setting", "Rotation", "Method", "Pairs", "RRE (°)", "RTE", "RMSE (rms)",
                            f"RR@{args.rmse_threshold_objects:g} (%)", f"IR@{args.ir_threshold_objects:g} (%)",
                            "s/pair"], rows, ["---", "---", "---"] + ["---:"] * 7)
    md = section("Objects: the ModelNet partial protocol of Table 1", common_lines(args, reg, machine) + [
        f"Data: {source}; PRNet/RIGA partial pairs (1,024 points, 768 kept nearest to a far viewpoint, "
        "Euler angles per axis in [0, θ], translation U(−0.5, 0.5)³, Open3D normals); 'noise' adds "
        "clip(N(0, 0.01), ±0.05) to both clouds"
        + ("" if args.modelnet_root else "; on meshes 'unseen' only means no noise (no category split)") + ".",
        "RRE, RTE, RMSE: means over all pairs (units of the unit sphere); RMSE = rms of ‖T̂x − Tx‖ over the "
        f"source points (RMSE₁, `rmse_rms`); RR: RMSE < {args.rmse_threshold_objects:g}; baselines at voxel "
        f"{voxel:g}.",
    ]) + table
    payload = {**model_block(reg), **methods_block(methods), "baseline_voxel": voxel,
               "data": source, "settings": [list(s) for s in OBJECT_SETTINGS], "summary": raw,
               "rmse_kind": "rms", "pairs": [r.to_dict() for r in results]}
    return SuiteOutput(md, payload)


def suite_runtime(args: BenchmarkOptions, machine: str) -> SuiteOutput:
    from riga.paths import data_root

    root = Path(args.data_root) if args.data_root else data_root()
    reg = make_registrator(preset_for(args, "indoor"), args.weights, args.seed)
    voxel = baseline_voxel(args, reg, 0.025)
    methods = build_methods(args.methods, reg, voxel, args.seed)
    jobs = real_scan_jobs(root, motions=0, seed=args.seed, include_raw=args.include_raw, limit=args.limit)
    if not args.no_warmup and jobs:
        warm_up(methods, jobs[0].pair)
    results = run_pairs(jobs, methods, ir_threshold=args.ir_threshold, progress=not args.quiet, desc="runtime")
    by: dict[str, list[PairResult]] = {}
    for r in results:
        by.setdefault(r.method, []).append(r)
    ref = by.get("fpfh-ransac")
    ref_total = float(np.mean([r.total_s for r in ref])) if ref else float("nan")
    ref_desc = float(np.mean([r.description_s for r in ref])) if ref else float("nan")
    ref_reg = float(np.mean([r.registration_s for r in ref])) if ref else float("nan")
    rows, raw = [], []
    for name, rs in by.items():
        d = float(np.mean([r.description_s for r in rs]))
        g = float(np.mean([r.registration_s for r in rs]))
        t = d + g
        ratio = t / ref_total if ref_total > 0 else float("nan")
        raw.append({"method": name, "pairs": len(rs), "description_s": d, "registration_s": g, "total_s": t,
                    "total_ratio_to_fpfh_ransac": ratio,
                    "description_ratio_to_fpfh_ransac": d / ref_desc if ref_desc > 0 else None,
                    "registration_ratio_to_fpfh_ransac": g / ref_reg if ref_reg > 0 else None,
                    "total_s_median": float(np.median([r.total_s for r in rs]))})
        rows.append([method_label(methods, name), len(rs), fmt_cell(d, 3), fmt_cell(g, 3), fmt_cell(t, 3), fmt_cell(ratio, 2) + "×"])
    table = markdown_table(["Method", "Pairs", "Desc (s)", "Reg (s)", "Total (s)", "Total / FPFH+RANSAC"], rows)
    import torch

    md = section("Runtime (paper Table A1)", common_lines(args, reg, machine) + [
        f"All methods in the same run on the same machine (above); torch threads {torch.get_num_threads()}; "
        f"device cpu; {len(jobs)} original pairs of pairs.json; mean seconds per pair"
        + ("" if args.no_warmup else " after one untimed warm-up run per method") + ".",
        "Desc: loading checks, downsampling, normals and descriptors (FPFH features for the baseline, "
        "downsampling + normals for ICP); Reg: matching and pose estimation (RANSAC / LGR / SVD / ICP).",
    ]) + table
    payload = {**model_block(reg), **methods_block(methods), "baseline_voxel": voxel,
               "device": "cpu", "torch_threads": torch.get_num_threads(), "summary": raw,
               "pairs": [r.to_dict() for r in results]}
    return SuiteOutput(md, payload)


def suite_ablations(args: BenchmarkOptions, machine: str) -> SuiteOutput:
    from riga.paths import data_root
    from riga.pipeline import Registrator

    if not args.checkpoints:
        raise InputError("--suite ablations needs --checkpoints A.safetensors [B.safetensors ...]")
    root = Path(args.data_root) if args.data_root else data_root()
    jobs = real_scan_jobs(root, motions=args.motions, seed=args.seed, include_raw=args.include_raw,
                          limit=args.limit)
    names = [n for n in args.methods if n.startswith("riga-")] or ["riga-ransac"]
    rows, raw, per_pair = [], [], []
    for ck in args.checkpoints:
        reg = Registrator.from_weights(ck, seed=args.seed)
        methods = build_methods(names, reg, 0.025, args.seed)
        results = run_pairs(jobs, methods, ir_threshold=args.ir_threshold, progress=not args.quiet,
                            desc=f"ablations {Path(ck).name}")
        for (bench, variant, method), rs in group_results(results).items():
            s = summarize(rs, args.fmr_threshold)
            raw.append({"checkpoint": str(ck), "sha256": reg.weights_sha256, "config_name": reg.config.name,
                        "benchmark": bench, "variant": variant, "method": method, **s})
            rows.append([Path(ck).name, reg.config.name, bench, variant, method_label(methods, method), s["n"],
                         fmt_cell(s["ir"], 1, 100), fmt_cell(s["fmr"], 1, 100), fmt_cell(s["rr"], 1, 100),
                         fmt_cell(s["rr_info"], 1, 100), fmt_cell(s["rre_median"], 2), fmt_cell(s["rte_median"], 3)])
        per_pair += [dict(r.to_dict(), checkpoint=str(ck)) for r in results]
    table = markdown_table(["Checkpoint", "Config", "Benchmark", "Variant", "Method", "Pairs", "IR (%)", "FMR (%)",
                            "RR (%)", "RR gt.info (%)", "RRE (°)", "RTE (m)"], rows,
                           ["---"] * 5 + ["---:"] * 7)
    md = section("Ablations (paper Tables 6, A2): real-scan metrics per checkpoint", [
        f"Machine: {machine}; seed {args.seed}; configuration of each checkpoint read from its metadata.",
        "Metrics as in the real-scans suite.",
    ]) + table
    from riga.model.weights import file_sha256, weights_config

    payload = {"checkpoints": [{"path": str(c), "sha256": file_sha256(c), "config": weights_config(c).to_dict()}
                               for c in args.checkpoints], "summary": raw, "pairs": per_pair}
    return SuiteOutput(md, payload)


def find_gt_dir(root: Path, benchmark: str) -> Path | None:
    for cand in (root / "benchmarks" / benchmark, root / "configs" / "benchmarks" / benchmark,
                 root / benchmark, root / "indoor" / "benchmarks" / benchmark):
        if cand.is_dir():
            return cand
    return None


def suite_threedmatch(args: BenchmarkOptions, machine: str) -> SuiteOutput:
    from riga.data.threedmatch import ThreeDMatchPairs

    if not args.root:
        raise InputError("--suite threedmatch needs --root DIR (Predator layout)")
    root = Path(args.root)
    ds = ThreeDMatchPairs(root, args.benchmark, metadata=args.metadata, rotated=args.rotated, seed=args.seed)
    gt_dir = Path(args.gt) if args.gt else find_gt_dir(root, args.benchmark)
    table = gt_table(gt_dir)
    reg = make_registrator(preset_for(args, "indoor"), args.weights, args.seed)
    voxel = baseline_voxel(args, reg, 0.025)
    methods = build_methods(args.methods, reg, voxel, args.seed)
    n = len(ds) if args.limit is None else min(args.limit, len(ds))
    variant = "rotated" if args.rotated else "original"
    jobs = []
    for k in range(n):
        p = ds[k]
        gt = gt_for(table, p.meta.get("scene"), p.meta.get("target_id"), p.meta.get("source_id"))
        jobs.append(Job(p, args.benchmark, variant, gt))
    samples = [int(s) for s in args.samples]
    results = run_pairs(jobs, methods, ir_threshold=args.ir_threshold, samples=samples, seed=args.seed,
                        progress=not args.quiet, desc=f"{args.benchmark}")
    t, raw = registration_table(results, methods, args.fmr_threshold, args.ir_threshold)
    md = section(f"{args.benchmark}{' (rotated)' if args.rotated else ''}: {n} pairs from {root}",
                 common_lines(args, reg, machine) + [
                     f"Ground truth for RR gt.info: {gt_dir if table else 'not found (pass --gt DIR)'}; "
                     "metrics as in the real-scans suite; rotated = the RIGA-lineage rotated benchmark "
                     "(one cloud of each pair rotated, seeded by the pair index)."]) + t
    own_md, own_raw = own_pose_section(results, methods, args.fmr_threshold)
    md += own_md
    payload = {**model_block(reg), "root": str(root), "benchmark": args.benchmark, "rotated": args.rotated,
               "gt_dir": None if not table else str(gt_dir), **methods_block(methods),
               "baseline_voxel": voxel, "summary": raw, "own_pose": own_raw}
    files = []
    if samples and any(r.samples for r in results):
        st, sraw = samples_table(results, samples, "riga-ransac", args.fmr_threshold)
        png = plot_ir_vs_samples(sraw, samples, Path(args.out) / "ir_vs_samples.png", reg.config.name)
        files.append(png)
        md += "\n" + section("RIGA with different numbers of samples", [f"Plot: `{png}`."]) + st
        payload["samples"] = {"numbers": samples, "summary": sraw}
    payload["pairs"] = [r.to_dict() for r in results]
    return SuiteOutput(md, payload, files)


def suite_kitti(args: BenchmarkOptions, machine: str) -> SuiteOutput:
    from riga.data.kitti import KittiPairs

    if not args.root:
        raise InputError("--suite kitti needs --root DIR (KITTI odometry layout)")
    ds = KittiPairs(args.root, split="test", sequences=args.sequences)
    reg = make_registrator(preset_for(args, "outdoor"), args.weights, args.seed)
    voxel = float(args.baseline_voxel) if args.baseline_voxel is not None else 0.3
    methods = build_methods(args.methods, reg, voxel, args.seed)
    n = len(ds) if args.limit is None else min(args.limit, len(ds))
    jobs = []
    for k in range(n):
        p = ds[k]
        p.meta.setdefault("scene", f"{p.meta.get('sequence', 0):02d}")
        jobs.append(Job(p, "KITTI", "original"))
    ir_thr = args.ir_threshold_kitti
    results = run_pairs(jobs, methods, ir_threshold=ir_thr, rr_rule="kitti", progress=not args.quiet,
                        desc="kitti")
    t, raw = registration_table(results, methods, args.fmr_threshold, ir_thr, kitti=True)
    md = section(f"KITTI odometry (test sequences): {n} pairs from {args.root}", common_lines(args, reg, machine) + [
        "RR: RRE < 5° and RTE < 2 m; RRE/RTE: median over successful pairs per sequence, mean over sequences; "
        f"IR threshold {ir_thr:g} m; baselines at voxel {voxel:g} m."]) + t
    own_md, own_raw = own_pose_section(results, methods, args.fmr_threshold)
    md += own_md
    payload = {**model_block(reg), "root": str(args.root), **methods_block(methods),
               "baseline_voxel": voxel, "summary": raw, "own_pose": own_raw, "pairs": [r.to_dict() for r in results]}
    return SuiteOutput(md, payload)


def suite_lidar(args: BenchmarkOptions, machine: str) -> SuiteOutput:
    from riga.evaluation.lidar_suite import suite_lidar as run

    return run(args, machine)


def suite_shapes(args: BenchmarkOptions, machine: str) -> SuiteOutput:
    from riga.evaluation.shape_suite import suite_shapes as run

    return run(args, machine)


SUITE_RUNNERS = {"real-scans": suite_real_scans, "objects": suite_objects, "shapes": suite_shapes,
                 "runtime": suite_runtime, "ablations": suite_ablations, "threedmatch": suite_threedmatch,
                 "kitti": suite_kitti, "lidar": suite_lidar}


@dataclass
class BenchmarkOptions:
    """Everything a suite reads (``riga benchmark``'s flags, typed). Thresholds in metres
    unless said; ``samples``: the #samples sweep (empty: none); ``methods``: None gives the
    suite's own (every method; lidar: riga, the FPFH baselines and KISS-Matcher)."""

    suite: str = "real-scans"
    preset: str | None = None  # None: the suite's (indoor; object for objects; outdoor for kitti)
    weights: str | Path | None = "default"  # as Registrator takes it ("default", a path, None)
    methods: Sequence[str] | None = None
    limit: int | None = None
    out: str | Path = "runs/benchmark"
    seed: int = 0
    quiet: bool = False
    json: bool = False
    data_root: str | Path | None = None
    motions: int = 1
    include_raw: bool = False
    samples: Sequence[int] = DEFAULT_SAMPLES
    ir_threshold: float = 0.1
    fmr_threshold: float = 0.05
    baseline_voxel: float | None = None
    pairs_per_mesh: int = 1
    meshes: Sequence[str] | None = None
    modelnet_root: str | None = None
    ir_threshold_objects: float = 0.02
    rmse_threshold_objects: float = 0.02
    no_warmup: bool = False
    checkpoints: Sequence[str] | None = None
    root: str | None = None
    benchmark: str = "3DMatch"
    rotated: bool = False
    metadata: str | None = None
    gt: str | None = None
    sequences: Sequence[int] | None = None
    ir_threshold_kitti: float = 0.6
    gaps: Sequence[int] = LIDAR_GAPS  # lidar: scans apart
    per_gap: int = 3  # lidar: pairs per gap, spread over the sequence
    motion_seeds: Sequence[int] = (0, 1, 2)  # lidar: one random motion per scan and seed
    max_shift: float = 5.0  # lidar: metres
    shape_sets: Sequence[str] = ("held-out",)  # shapes: named sets (riga.evaluation.shape_sets)
    seeds: Sequence[int] | None = None  # shapes: seeds (None: 0 1 2)
    shapes_root: str | None = None  # shapes: folder of the held-out meshes

    def check(self) -> "BenchmarkOptions":
        if self.suite not in SUITES:
            raise InputError(f"unknown suite {self.suite!r}; choose from {', '.join(SUITES)}")
        if self.methods is None:
            self.methods = LIDAR_METHODS if self.suite == "lidar" else METHODS
        if self.suite == "lidar" and (not self.gaps or any(int(g) < 1 for g in self.gaps) or self.per_gap < 1
                                      or not self.motion_seeds or not self.max_shift >= 0):
            raise InputError("--gaps must be positive numbers, --per-gap >= 1, --motion-seeds at least one seed "
                             "and --max-shift >= 0")
        if self.suite != "lidar" and set(self.methods) & {"riga", "kiss-matcher"}:
            raise InputError("methods riga and kiss-matcher belong to --suite lidar")
        if self.limit is not None and self.limit < 1:
            raise InputError(f"--limit must be >= 1, got {self.limit}")
        if self.motions < 0:
            raise InputError(f"--motions must be >= 0, got {self.motions}")
        if self.pairs_per_mesh < 1:
            raise InputError(f"--pairs-per-mesh must be >= 1, got {self.pairs_per_mesh}")
        from riga.evaluation.shape_sets import SHAPE_SETS

        if self.suite == "shapes" and (not self.shape_sets or set(self.shape_sets) - set(SHAPE_SETS)):
            raise InputError(f"--shape-sets must name some of {', '.join(SHAPE_SETS)}, got {list(self.shape_sets)}")
        if any(int(n) <= 0 for n in self.samples):
            raise InputError("--samples must be positive numbers")
        return self


def run_suite(options: BenchmarkOptions) -> tuple[str, dict]:
    """Run one suite; write ``<out>/<suite>.md`` and ``.json``; return (Markdown, JSON payload)."""
    from riga.machine import machine_description, machine_line

    args = options.check()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    machine = machine_line()
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        if args.quiet:
            warnings.simplefilter("ignore")
        res = SUITE_RUNNERS[args.suite](args, machine)
    wall = time.perf_counter() - t0
    payload = {
        "suite": args.suite,
        "seed": args.seed,
        "argv": asdict(args),
        "versions": versions(),
        "machine": machine_description(),
        "machine_line": machine,
        "wall_s": wall,
        **res.payload,
    }
    for key in ("config_name", "config", "weights", "weights_sha256"):
        payload.setdefault(key, None)
    md_path, js_path = out / f"{args.suite}.md", out / f"{args.suite}.json"
    text = res.markdown + f"\n_Wall time {wall:.1f} s; JSON: `{js_path}`._\n"
    from riga.atomic import atomic_write_text

    atomic_write_text(md_path, text)
    atomic_write_text(js_path, json.dumps(jsonable(payload), indent=2, allow_nan=False) + "\n")
    return text, payload
