"""The ``shapes`` benchmark suite: objects on named shape sets, several seeds, reported as the
paper reports ModelNet (mean and median RRE and RTE) plus the share of pairs within 1°, 5° and
10° and the Chamfer distance, every method on the same pairs.

Chamfer distance: ½ (mean over source points of the distance to the nearest target point +
mean over target points of the distance to the nearest source point), the source moved by the
estimate, on the two input clouds (noisy, partial: under the ground truth it is not zero; the
``ground truth`` row gives that floor).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Sequence

import numpy as np

from riga.errors import InputError

WITHIN_DEG = (1.0, 5.0, 10.0)


@dataclass
class ShapeResult:
    """One (method, pair): errors in degrees and unit-sphere units, seconds."""

    method: str
    pair: str
    mesh: str
    seed: int
    rre: float
    rte: float
    chamfer: float
    seconds: float


def chamfer_distance(source: np.ndarray, target: np.ndarray, T: np.ndarray) -> float:
    """½ (mean NN distance from T·source (N, 3) to target (M, 3) + from target to T·source)."""
    from scipy.spatial import cKDTree

    S = np.asarray(source, dtype=np.float64) @ np.asarray(T)[:3, :3].T + np.asarray(T)[:3, 3]
    Y = np.asarray(target, dtype=np.float64)
    d1, _ = cKDTree(Y).query(S)
    d2, _ = cKDTree(S).query(Y)
    return float(0.5 * (d1.mean() + d2.mean()))


def summarize_shapes(results: Sequence[ShapeResult]) -> dict:
    """Means and medians of RRE, RTE and Chamfer, the shares within :data:`WITHIN_DEG`, seconds."""
    if not results:
        raise InputError("no results to summarise")
    rre = np.array([r.rre for r in results])
    rte = np.array([r.rte for r in results])
    cd = np.array([r.chamfer for r in results])
    out = {"n": len(results), "rre_mean": float(rre.mean()), "rre_median": float(np.median(rre)),
           "rte_mean": float(rte.mean()), "rte_median": float(np.median(rte)),
           "chamfer_mean": float(cd.mean()), "chamfer_median": float(np.median(cd)),
           "seconds": float(np.mean([r.seconds for r in results]))}
    for d in WITHIN_DEG:
        out[f"within_{d:g}"] = float(np.mean(rre < d))
    return out


def run_shape_pairs(pairs, methods, seed: int, progress: bool = True) -> list[ShapeResult]:
    """Every method on every pair, and the ground truth's Chamfer floor (method ``ground-truth``)."""
    from tqdm import tqdm
    import sys

    from riga.evaluation.metrics import relative_rotation_error, relative_translation_error

    out = []
    for pair in tqdm(pairs, desc=f"shapes seed {seed}", disable=not progress, file=sys.stderr, dynamic_ncols=True):
        T_gt = np.asarray(pair.transform, dtype=np.float64)
        mesh = str(pair.meta.get("mesh", ""))
        for m in methods:
            o = m.run(pair)
            T = np.asarray(o.transformation, dtype=np.float64)
            out.append(ShapeResult(m.name, pair.name, mesh, int(seed),
                                   float(relative_rotation_error(T_gt[:3, :3], T[:3, :3])),
                                   float(relative_translation_error(T_gt[:3, 3], T[:3, 3])),
                                   chamfer_distance(pair.source.points, pair.target.points, T), float(o.total_s)))
        out.append(ShapeResult("ground-truth", pair.name, mesh, int(seed), 0.0, 0.0,
                               chamfer_distance(pair.source.points, pair.target.points, T_gt), 0.0))
    return out


def _row(label: str, scope: str, s: dict) -> list:
    from riga.evaluation.tables import fmt_cell

    return [label, scope, s["n"], fmt_cell(s["rre_mean"], 2), fmt_cell(s["rre_median"], 2),
            fmt_cell(s["rte_mean"], 3), fmt_cell(s["rte_median"], 3),
            *[fmt_cell(s[f"within_{d:g}"], 1, 100) for d in WITHIN_DEG],
            fmt_cell(s["chamfer_mean"], 4), fmt_cell(s["seconds"], 3)]


def suite_shapes(args, machine: str):
    """``riga benchmark --suite shapes``: ``args.shape_sets`` × ``args.seeds`` (default 0 1 2)."""
    from riga.evaluation.methods import build_methods
    from riga.evaluation.shape_sets import shape_pairs, shape_set_paths
    from riga.evaluation.suite_parts import SuiteOutput, baseline_voxel, common_lines, make_registrator, preset_for, section
    from riga.evaluation.tables import markdown_table, methods_block, model_block

    seeds = [int(s) for s in (args.seeds if args.seeds else (0, 1, 2))]
    reg = make_registrator(preset_for(args, "object"), args.weights, seeds[0])
    voxel = baseline_voxel(args, reg, 0.05)
    names = [n for n in args.methods if n != "icp"]
    methods = build_methods(names, reg, voxel, seeds[0])
    sets = list(args.shape_sets)
    header = ["Method", "Seeds", "Pairs", "RRE mean (°)", "RRE median (°)", "RTE mean", "RTE median",
              *[f"< {d:g}° (%)" for d in WITHIN_DEG], "Chamfer", "s/pair"]
    md, summary, per_pair = "", [], []
    for name in sets:
        paths = shape_set_paths(name, args.shapes_root if name == "held-out" else None)
        results = []
        for s in seeds:
            pairs = shape_pairs(paths, s, args.pairs_per_mesh, limit=args.limit)
            results += run_shape_pairs(pairs, methods, s, progress=not args.quiet)
        rows = []
        labels = {m.name: m.label for m in methods} | {"ground-truth": "ground truth (Chamfer floor)"}
        for mname in [m.name for m in methods] + ["ground-truth"]:
            rs = [r for r in results if r.method == mname]
            scopes = [("all seeds", rs)] + [(f"seed {s}", [r for r in rs if r.seed == s]) for s in seeds]
            for scope, sub in scopes:
                st = summarize_shapes(sub)
                summary.append({"shape_set": name, "method": mname, "scope": scope, **st})
                if mname != "ground-truth" or scope == "all seeds":
                    rows.append(_row(labels[mname], scope, st))
        n_mesh = len(paths) if not args.limit else min(args.limit, len(paths))
        md += section(f"Shapes: the {name} set ({n_mesh} meshes × {args.pairs_per_mesh} pairs × {len(seeds)} seeds)",
                      common_lines(args, reg, machine) + [
            "ModelNet / PRNet protocol with noise: 1,024 points, 768 kept nearest a far viewpoint, "
            "clip(N(0, 0.01), ±0.05), Euler angles in [0, 180°], translation U(−0.5, 0.5); seed s samples "
            "each surface with seed s, pair k of mesh m from pair_rng(100000 s + 1000 k + m).",
            "RRE / RTE over all pairs (unit sphere); shares of pairs with RRE below 1°, 5°, 10°; Chamfer: "
            f"symmetric mean nearest-neighbour distance of the registered input clouds; baselines at voxel {voxel:g}.",
        ]) + markdown_table(header, rows, ["---", "---"] + ["---:"] * (len(header) - 2)) + "\n"
        per_pair += [dict(asdict(r), shape_set=name) for r in results]
    payload = {**model_block(reg), **methods_block(methods), "baseline_voxel": voxel, "seeds": seeds,
               "shape_sets": sets, "summary": summary, "pairs": per_pair}
    return SuiteOutput(md, payload)
