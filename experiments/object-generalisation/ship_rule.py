"""Apply the ship rule of README.md to the benchmark JSON of the shipped weights and the
candidate, and print the tables of the results section.

    .venv/bin/python experiments/object-generalisation/ship_rule.py \
        --shipped runs/shapes-shipped runs/shapes-shipped-shared runs/objects-shipped \
        --candidate runs/shapes-candidate runs/objects-candidate

Each argument list names folders holding ``shapes.json`` (any shape sets) and one
``objects.json``; the rule reads the held-out set's ``riga-sc2`` row (all seeds) and the
candidate's ``noise``, ``[0, 180°]`` row of the objects suite. Exit 0 when the candidate passes.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

SHARED_BOUND_DEG = 5.5  # README: the shared meshes' mean RRE of the day the rule was written
LABELS = {"riga-sc2": "`object` (RIGA + SC² + ICP, verified)", "fpfh-ransac": "FPFH + RANSAC",
          "fpfh-ransac-icp": "FPFH + RANSAC + ICP"}


def load(folders: list[str]) -> tuple[dict, dict | None]:
    """(shapes summary rows keyed (shape_set, method, scope), the objects suite's noise-180 rows by method)."""
    shapes, objects = {}, None
    for f in folders:
        p = Path(f)
        if (p / "shapes.json").is_file():
            d = json.loads((p / "shapes.json").read_text())
            for s in d["summary"]:
                shapes[(s["shape_set"], s["method"], s["scope"])] = s
        if (p / "objects.json").is_file():
            d = json.loads((p / "objects.json").read_text())
            objects = {s["method"]: s for s in d["summary"]
                       if s["setting"] == "noise" and s["rotation"] == "[0, 180°]"}
    return shapes, objects


def row(label: str, s: dict) -> str:
    return (f"| {label} | {s['n']} | {s['rre_mean']:.2f} | {s['rre_median']:.2f} | {s['rte_mean']:.3f} | "
            f"{s['rte_median']:.3f} | {100 * s['within_1']:.1f} | {100 * s['within_5']:.1f} | "
            f"{100 * s['within_10']:.1f} | {s['chamfer_mean']:.4f} | {s['seconds']:.2f} |")


def tables(runs: dict[str, dict]) -> str:
    head = ("| weights · method | pairs | RRE mean (°) | RRE median (°) | RTE mean | RTE median | < 1° (%) | "
            "< 5° (%) | < 10° (%) | Chamfer | s/pair |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    out = []
    for shape_set in ("held-out", "shared"):
        lines = []
        for who, shapes in runs.items():
            for m in ("riga-sc2", "fpfh-ransac", "fpfh-ransac-icp", "ground-truth"):
                s = shapes.get((shape_set, m, "all seeds"))
                if s is not None and (m != "ground-truth" or who == next(iter(runs))):
                    lines.append(row(f"{who} · {LABELS.get(m, 'ground truth (Chamfer floor)')}", s))
        if lines:
            out.append(f"**{shape_set}**\n\n{head}\n" + "\n".join(lines) + "\n")
    return "\n".join(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shipped", nargs="+", required=True)
    ap.add_argument("--candidate", nargs="+", required=True)
    a = ap.parse_args()
    shipped, shipped_obj = load(a.shipped)
    cand, cand_obj = load(a.candidate)
    print(tables({"shipped": shipped, "candidate": cand}))
    key = ("held-out", "riga-sc2", "all seeds")
    if key not in shipped or key not in cand or not cand_obj or "riga-sc2" not in cand_obj:
        print("ship rule: missing runs (held-out shapes of both, the candidate's objects suite)", file=sys.stderr)
        return 2
    s, c = shipped[key], cand[key]
    shared = cand_obj["riga-sc2"]["rre_mean"]
    checks = [(f"held-out < 5°: candidate {100 * c['within_5']:.1f} % ≥ shipped {100 * s['within_5']:.1f} %",
               c["within_5"] >= s["within_5"]),
              (f"held-out mean RRE: candidate {c['rre_mean']:.2f}° ≤ shipped {s['rre_mean']:.2f}°",
               c["rre_mean"] <= s["rre_mean"]),
              (f"shared meshes (objects suite, noise, [0, 180°], {cand_obj['riga-sc2']['n']} pairs): candidate mean RRE "
               f"{shared:.2f}° ≤ {SHARED_BOUND_DEG}°", shared <= SHARED_BOUND_DEG)]
    if shipped_obj and "riga-sc2" in shipped_obj:
        print(f"(shipped weights on the same shared check: mean RRE {shipped_obj['riga-sc2']['rre_mean']:.2f}°)")
    for text, ok in checks:
        print(f"- {'pass' if ok else 'FAIL'}: {text}")
    passed = all(ok for _, ok in checks)
    print(f"ship rule: {'the candidate ships' if passed else 'the shipped file stays'}")
    return 0 if passed else 1


if __name__ == "__main__":
    sys.exit(main())
