"""Benchmark outputs: Markdown tables, the IR-vs-#samples plot, and the run's JSON blocks
(versions, model, methods).
"""

from __future__ import annotations

import math
import platform
from dataclasses import replace
from pathlib import Path
from typing import Sequence

import numpy as np

from riga.evaluation.methods import METHOD_LABELS, Method
from riga.evaluation.scoring import PairResult, group_results, summarize, summarize_samples


# --------------------------------------------------------------------------- formatting


def fmt_cell(x, digits: int = 3, scale: float = 1.0) -> str:
    if x is None:
        return "–"
    try:
        v = float(x)
    except (TypeError, ValueError):
        return str(x)
    return "–" if not math.isfinite(v) else f"{v * scale:.{digits}f}"


def markdown_table(header: Sequence[str], rows: Sequence[Sequence], align: Sequence[str] | None = None) -> str:
    align = align or ["---"] + ["---:"] * (len(header) - 1)
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(align) + "|"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def methods_block(methods: Sequence[Method]) -> dict:
    """The JSON entries naming the methods of a run: ids, and the labels its tables use."""
    return {"methods": [m.name for m in methods], "method_labels": {m.name: m.label for m in methods}}


def method_label(methods: Sequence[Method], name: str) -> str:
    for m in methods:
        if m.name == name:
            return m.label
    return METHOD_LABELS.get(name, name)


def registration_table(results: Sequence[PairResult], methods: Sequence[Method], fmr_threshold: float = 0.05,
                       ir_threshold: float = 0.1, kitti: bool = False) -> tuple[str, list[dict]]:
    rows, raw = [], []
    for (bench, variant, method), rs in group_results(results).items():
        s = summarize(rs, fmr_threshold)
        raw.append({"benchmark": bench, "variant": variant, "method": method, **s})
        rows.append([bench, variant, method_label(methods, method), s["n"], fmt_cell(s["ir"], 1, 100), fmt_cell(s["fmr"], 1, 100),
                     fmt_cell(s["rr"], 1, 100)] + ([] if kitti else [fmt_cell(s["rr_info"], 1, 100) + f" ({s['n_info']})"])
                    + [fmt_cell(s["rre_median"], 2), fmt_cell(s["rte_median"], 3), fmt_cell(s["num_correspondences"], 0),
                       fmt_cell(s["total_s"], 2)])
    header = ["Benchmark", "Variant", "Method", "Pairs", f"IR@{ir_threshold:g} (%)", f"FMR@{fmr_threshold:g} (%)",
              "RR (%)"] + ([] if kitti else ["RR gt.info (%) (pairs)"]) + \
             ["RRE (°)", "RTE (m)", "#corr", "s/pair"]
    return markdown_table(header, rows, ["---", "---", "---"] + ["---:"] * (len(header) - 3)), raw


def own_pose_results(results: Sequence[PairResult]) -> list[PairResult]:
    """The RIGA rows' results with their pose replaced by RIGA's own (:attr:`PairResult.own`)."""
    return [replace(r, **{k: r.own[k] for k in ("rre", "rte", "rmse", "success", "success_info")})
            for r in results if r.own]


def own_pose_table(results: Sequence[PairResult], methods: Sequence[Method],
                   fmr_threshold: float = 0.05) -> tuple[str, list[dict]]:
    """Per RIGA row, the pose by RIGA's own correspondences beside the pipeline's.

    RR / RRE / RTE of both (the suite's rules, :func:`summarize`); the oracle's RR (the better of
    the two poses by the ground truth, the final pose where there was no second); how often the
    FPFH second pose was estimated and kept, and the pairs that keeping it gained (the pipeline
    registers, RIGA's own pose does not) and lost (the other way round). Empty without RIGA rows."""
    rows, raw = [], []
    for (bench, variant, method), rs in group_results(results).items():
        rs = [r for r in rs if r.own]
        if not rs:
            continue
        final, own = summarize(rs, fmr_threshold), summarize(own_pose_results(rs), fmr_threshold)
        oracle = summarize([replace(r, success=bool(r.oracle_success)) for r in rs], fmr_threshold)
        estimated = sum(bool(r.choice.get("estimated")) for r in rs)
        kept = sum(bool(r.fpfh_kept) for r in rs)
        gained = sum(r.success and not r.own["success"] for r in rs)
        lost = sum(r.own["success"] and not r.success for r in rs)
        raw.append({"benchmark": bench, "variant": variant, "method": method, "n": len(rs),
                    "pipeline": final, "own": own, "oracle_rr": oracle["rr"], "second_pose_estimated": estimated,
                    "fpfh_kept": kept, "gained": gained, "lost": lost})
        rows.append([bench, variant, method_label(methods, method), len(rs), fmt_cell(final["rr"], 1, 100),
                     fmt_cell(own["rr"], 1, 100), fmt_cell(oracle["rr"], 1, 100),
                     f"{fmt_cell(final['rre_median'], 2)} / {fmt_cell(own['rre_median'], 2)}",
                     f"{fmt_cell(final['rte_median'], 3)} / {fmt_cell(own['rte_median'], 3)}",
                     f"{kept} / {estimated}", f"+{gained} / −{lost}"])
    if not rows:
        return "", raw
    header = ["Benchmark", "Variant", "Method", "Pairs", "RR pipeline (%)", "RR own (%)", "RR oracle (%)",
              "RRE pipeline / own (°)", "RTE pipeline / own (m)", "FPFH pose kept / estimated",
              "kept: gained / lost"]
    return markdown_table(header, rows, ["---", "---", "---"] + ["---:"] * (len(header) - 3)), raw


def samples_table(results: Sequence[PairResult], samples: Sequence[int], sweep_method: str,
                  fmr_threshold: float = 0.05) -> tuple[str, dict]:
    rows, raw = [], {}
    by: dict[tuple[str, str], list[PairResult]] = {}
    for r in results:
        if r.method == sweep_method and r.samples:
            by.setdefault((r.benchmark, r.variant), []).append(r)
    for (bench, variant), rs in by.items():
        s = summarize_samples(rs, samples, fmr_threshold)
        raw[f"{bench}/{variant}"] = {str(k): v for k, v in s.items()}
        for metric, key in (("IR (%)", "ir"), ("FMR (%)", "fmr"), ("RR (%)", "rr"), ("RR gt.info (%)", "rr_info"),
                            ("mean #corr used", "mean_samples")):
            digits, scale = (0, 1.0) if key == "mean_samples" else (1, 100.0)
            rows.append([bench, variant, metric] + [fmt_cell(s.get(int(n), {}).get(key), digits, scale) for n in samples])
    header = ["Benchmark", "Variant", "Metric"] + [str(n) for n in samples]
    return markdown_table(header, rows, ["---", "---", "---"] + ["---:"] * len(samples)), raw


def plot_ir_vs_samples(raw: dict, samples: Sequence[int], path: Path, title: str = "RIGA") -> Path:
    """Fig. 6: IR (%) against #samples, one line per benchmark/variant."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 3.8), dpi=120)
    x = np.arange(len(samples))
    for name, per in raw.items():
        y = [100 * per.get(str(n), {}).get("ir", float("nan")) for n in samples]
        ax.plot(x, y, marker="o", label=name)
    ax.set_xticks(x)
    ax.set_xticklabels([str(n) for n in samples])
    ax.set_xlabel("# samples")
    ax.set_ylabel("Inlier ratio (%)")
    ax.set_title(f"Inlier ratio vs. #samples ({title})")
    ax.grid(True, alpha=0.3)
    if raw:
        ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


# --------------------------------------------------------------------------- environment


def versions() -> dict:
    import numpy
    import torch

    import riga

    v = {"riga": riga.__version__, "torch": torch.__version__, "numpy": numpy.__version__,
         "python": platform.python_version()}
    try:
        import open3d

        v["open3d"] = open3d.__version__
    except ImportError:
        v["open3d"] = None
    return v


def jsonable(x):
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(float(x)) else None
    if isinstance(x, Path):
        return str(x)
    return x


def model_block(registrator) -> dict:
    if registrator is None:
        return {}
    return {"config_name": registrator.config.name, "config": registrator.config.to_dict(),
            "weights": None if registrator.weights_path is None else str(registrator.weights_path),
            "weights_sha256": registrator.weights_sha256}
