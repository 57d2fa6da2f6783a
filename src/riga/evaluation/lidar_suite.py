"""``riga benchmark --suite lidar``: scan pairs of a posed LiDAR sequence (by default the BALM
hall, ``lidar-indoor/balm-hall-89-posed``, evaluation only), at gaps of 2 to 48 scans, each
scan under seeded random motions, riga and the LiDAR baselines in the same run.

* Pairs: for each gap g (``gaps``), ``per_gap`` pairs (i, i + g) with i evenly spread over the
  sequence; for each motion seed (``motion_seeds``) every scan gets its own motion (a uniform
  rotation, a translation of up to ``max_shift`` metres; :func:`riga.data.lidar_sequence.moved_pair`).
* Methods: ``riga`` (the preset, ``outdoor`` by default, with its own estimator and policies),
  ``fpfh-ransac`` (Open3D FPFH + RANSAC), ``fpfh-sc2`` (FPFH + SC²), ``kiss-matcher``
  (optional: skipped with a note when the package is missing), and any other benchmark method.
  Baselines at the preset's voxel (0.3 m) unless ``baseline_voxel``.
* Success: RRE < 5° and RTE < 2 m; strict: RRE < 1.5° and RTE < 0.6 m. Per gap and per bucket
  (near 2–12, far 24–48): RR, strict RR, median RRE and RTE over the successful pairs, mean
  wall seconds and process CPU seconds per pair (CPU counts every thread of the process, so a
  method that runs on both cores is charged for both), and riga's stage times.
"""

from __future__ import annotations

import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from riga.errors import InputError
from riga.evaluation.methods import FpfhRansacMethod, FpfhSc2Method, RigaMethod, build_methods
from riga.evaluation.scoring import score_pair
from riga.evaluation.suite_parts import LIDAR_GAPS, LIDAR_METHODS, SuiteOutput, common_lines, make_registrator, preset_for, section, warm_up
from riga.evaluation.tables import fmt_cell, markdown_table, methods_block, model_block

LIDAR_ONLY_METHODS = ("riga", "kiss-matcher")
DEFAULT_SEQUENCE = Path("lidar-indoor") / "balm-hall-89-posed"
STRICT = (1.5, 0.6)  # degrees, metres
NORMAL = (5.0, 2.0)
BUCKETS = (("2–12", 1, 12), ("13–23", 13, 23), ("24–48", 24, 48), ("> 48", 49, 10**9))
STAGES = ("preprocess_s", "network_s", "matching_s", "estimation_s", "icp_s", "verify_s")


@dataclass
class LidarResult:
    """One (method, pair): errors in degrees and metres, seconds (wall and process CPU)."""

    method: str
    pair: str
    seed: int
    i: int
    j: int
    gap: int
    rre: float
    rte: float
    success: bool
    strict: bool
    seconds: float
    cpu_s: float
    stages: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def sequence_root(args) -> Path:
    from riga.paths import data_root

    if args.root:
        return Path(args.root)
    return (Path(args.data_root) if args.data_root else data_root()) / DEFAULT_SEQUENCE


def build_lidar_methods(names, reg, voxel: float, seed: int) -> tuple[list, list[str]]:
    """(methods, notes): ``names`` as methods; an optional one that is not installed is left out
    with a note. FPFH baselines do not share features here, so each one's CPU time is its own."""
    from riga.evaluation.lidar_methods import KISS_MATCHER, KissMatcherMethod, kiss_matcher_available

    out, notes = [], []
    for n in names:
        if n == "riga":
            m = RigaMethod(reg, reg.config.estimator.method, name="riga", label=f"riga `{reg.config.name}`")
            out.append(m)
        elif n == KISS_MATCHER:
            if kiss_matcher_available():
                out.append(KissMatcherMethod(voxel))
            else:
                notes.append("KISS-Matcher skipped: the optional package `kiss-matcher` is not installed "
                             "(`pip install 'riga[lidar]'`).")
        elif n == "fpfh-ransac":
            out.append(FpfhRansacMethod(voxel, seed))
        elif n == "fpfh-sc2":
            out.append(FpfhSc2Method(voxel, seed))
        else:
            out += build_methods([n], reg, voxel, seed)
    return out, notes


def lidar_jobs(args):
    """The moved pairs of the run, motion seed by seed."""
    from riga.data.lidar_sequence import PosedLidarSequence, gap_pairs, moved_pair

    seq = PosedLidarSequence.open(sequence_root(args))
    pairs = gap_pairs(len(seq), args.gaps, args.per_gap)
    if not pairs:
        raise InputError(f"no gap in {list(args.gaps)} fits a sequence of {len(seq)} scans")
    if args.limit is not None and args.limit < len(pairs):  # spread over the gaps, near to far
        pairs = [pairs[k] for k in np.unique(np.linspace(0, len(pairs) - 1, args.limit).round().astype(int))]
    cache: dict = {}
    return seq, [moved_pair(seq, i, j, s, args.max_shift, cache) for s in args.motion_seeds for i, j in pairs]


def run_lidar_pairs(jobs, methods, progress: bool = True, on_result=None) -> list[LidarResult]:
    """Every method on every pair, scored; the seconds are wall and process CPU of ``run``."""
    from tqdm import tqdm

    out: list[LidarResult] = []
    bar = tqdm(total=len(jobs) * len(methods), desc="lidar", disable=not progress, file=sys.stderr, unit="run",
               dynamic_ncols=True)
    try:
        for p in jobs:
            for m in methods:
                bar.set_postfix_str(f"{m.name} {p.name}"[-60:], refresh=False)
                c0, t0 = time.process_time(), time.perf_counter()
                o = m.run(p)
                wall, cpu = time.perf_counter() - t0, time.process_time() - c0
                r = score_pair(p, o, method=m.name, benchmark="lidar", variant="moved", rr_rule="kitti")
                meta = p.meta
                res = LidarResult(m.name, p.name, meta["seed"], meta["i"], meta["j"], meta["gap"], r.rre, r.rte,
                                  bool(r.rre < NORMAL[0] and r.rte < NORMAL[1]),
                                  bool(r.rre < STRICT[0] and r.rte < STRICT[1]), wall, cpu,
                                  dict(o.extra.get("stages") or {}),
                                  {k: v for k, v in o.extra.items() if k in ("valid", "final_inliers", "num_inliers",
                                                                            "verification", "runs")})
                out.append(res)
                if on_result is not None:
                    on_result(res)
                bar.update(1)
    finally:
        bar.close()
    return out


def summarize_lidar(rs: list[LidarResult]) -> dict:
    """Counts, rates, medians over the successful pairs, mean seconds and stage times."""
    nan = float("nan")
    n = len(rs)
    ok = [r for r in rs if r.success]
    s = {"n": n, "success": len(ok), "strict": sum(r.strict for r in rs),
         "rr": len(ok) / n if n else nan, "rr_strict": sum(r.strict for r in rs) / n if n else nan,
         "rre_median": float(np.median([r.rre for r in ok])) if ok else nan,
         "rte_median": float(np.median([r.rte for r in ok])) if ok else nan,
         "seconds": float(np.mean([r.seconds for r in rs])) if rs else nan,
         "cpu_s": float(np.mean([r.cpu_s for r in rs])) if rs else nan}
    s["stages"] = {k: float(np.mean([r.stages.get(k, 0.0) for r in rs])) for k in STAGES
                   if any(k in r.stages for r in rs)}
    return s


def bucket_of(gap: int) -> str:
    return next(name for name, lo, hi in BUCKETS if lo <= gap <= hi)


def lidar_tables(results: list[LidarResult], methods) -> tuple[str, dict]:
    """(Markdown, summary) of the run: the compact table by bucket, the detail by gap, riga's stages."""
    labels = {m.name: m.label for m in methods}
    names = [m.name for m in methods]
    gaps = sorted({r.gap for r in results})
    buckets = [b for b, _, _ in BUCKETS if any(bucket_of(g) == b for g in gaps)]
    groups = [(f"{b} apart", lambda r, b=b: bucket_of(r.gap) == b) for b in buckets]
    groups += [(f"{g} apart", lambda r, g=g: r.gap == g) for g in gaps]
    summary: dict = {}
    rows, detail = [], []
    for title, keep in groups:
        row = [title, None]
        for name in names:
            rs = [r for r in results if r.method == name and keep(r)]
            s = summarize_lidar(rs)
            summary.setdefault(title, {})[name] = s
            row[1] = s["n"]
            row.append(f"{s['success']}/{s['n']} (strict {s['strict']}), {fmt_cell(s['seconds'], 2)} s")
            detail.append([title, labels[name], s["n"], fmt_cell(s["rr"], 1, 100), fmt_cell(s["rr_strict"], 1, 100),
                           fmt_cell(s["rre_median"], 2), fmt_cell(s["rte_median"], 3), fmt_cell(s["seconds"], 2),
                           fmt_cell(s["cpu_s"], 2)])
        rows.append(row)
    md = markdown_table(["Pairs", "n"] + [labels[n] for n in names], rows, ["---", "---:"] + ["---"] * len(names))
    md += "\n" + markdown_table(["Pairs", "Method", "n", "RR (%)", "RR strict (%)", "RRE (°)", "RTE (m)", "wall s",
                                 "CPU s"], detail, ["---", "---"] + ["---:"] * 7)
    riga = [n for n in names if n.startswith("riga")]
    if riga:
        st_rows = []
        for title, _ in groups[: len(buckets)]:
            for name in riga:
                st = summary[title][name]["stages"]
                st_rows.append([title, labels[name]] + [fmt_cell(st.get(k), 3) for k in STAGES])
        md += "\n" + markdown_table(["Pairs", "Method"] + [k[:-2] + " s" for k in STAGES], st_rows,
                                    ["---", "---"] + ["---:"] * len(STAGES))
    return md, summary


def suite_lidar(args, machine: str) -> SuiteOutput:
    """The LiDAR suite (module docstring)."""
    reg = make_registrator(preset_for(args, "outdoor"), args.weights, args.seed)
    voxel = float(args.baseline_voxel) if args.baseline_voxel is not None else float(reg.config.sampling.voxel_size or 0.3)
    methods, notes = build_lidar_methods(args.methods, reg, voxel, args.seed)
    if not methods:
        raise InputError("no method to run (" + " ".join(notes) + ")")
    seq, jobs = lidar_jobs(args)
    if not args.no_warmup:
        warm_up(methods, jobs[0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a pair with too few correspondences warns once per method
        results = run_lidar_pairs(jobs, methods, progress=not args.quiet)
    table, summary = lidar_tables(results, methods)
    md = section(f"LiDAR: {seq.root.name}, {len(jobs)} moved pairs", common_lines(args, reg, machine) + [
        f"Sequence: `{seq.root}` ({len(seq)} scans). Gaps {', '.join(map(str, args.gaps))} scans, {args.per_gap} "
        f"pair(s) per gap spread over the sequence; motion seeds {', '.join(map(str, args.motion_seeds))}: each "
        f"scan rotated uniformly at random and moved by up to {args.max_shift:g} m, its sensor where its origin went.",
        f"Success: RRE < {NORMAL[0]:g}° and RTE < {NORMAL[1]:g} m; strict: RRE < {STRICT[0]:g}° and RTE < "
        f"{STRICT[1]:g} m. RRE/RTE: medians over the successful pairs. Seconds: mean per pair, wall and process "
        f"CPU (all threads); baselines at voxel {voxel:g} m; each method once untimed before the run"
        + (" (none: --no-warmup)" if args.no_warmup else "") + ".",
        *notes,
    ]) + table
    payload = {**model_block(reg), **methods_block(methods), "baseline_voxel": voxel, "sequence": str(seq.root),
               "gaps": list(args.gaps), "per_gap": args.per_gap, "motion_seeds": list(args.motion_seeds),
               "max_shift": args.max_shift, "notes": notes, "summary": summary,
               "pairs": [r.to_dict() for r in results]}
    return SuiteOutput(md, payload)


__all__ = ["LIDAR_GAPS", "LIDAR_METHODS", "LIDAR_ONLY_METHODS", "LidarResult", "lidar_tables", "run_lidar_pairs",
           "suite_lidar", "summarize_lidar"]
