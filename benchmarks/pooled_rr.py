"""Registration recall pooled over several real-scans benchmark runs (e.g. motion seeds 0, 1, 2).

    .venv/bin/python benchmarks/pooled_rr.py runs/acceptance/real-scans runs/acceptance/real-scans-seed1 ...

Reads each folder's ``real-scans.json`` and prints, per benchmark, variant and method, the
registered pairs of every run and all runs together (RR: the benchmark's RMSE criterion), and the
mean inlier ratio of the correspondences over all of them (the pairs' ``ir``; "–" where none has
one). Only methods present in every run are compared.
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path

from riga.errors import InputError


def pooled(folders: list[Path]) -> str:
    runs = []
    for f in folders:
        path = f / "real-scans.json"
        if not path.is_file():
            raise InputError(f"{path} not found: run riga benchmark --suite real-scans --out {f} first")
        runs.append(json.loads(path.read_text()))
    methods = set.intersection(*({p["method"] for p in r["pairs"]} for r in runs))
    counts: dict = defaultdict(lambda: [[0, 0] for _ in runs])
    irs: dict = defaultdict(list)
    for k, r in enumerate(runs):
        for p in r["pairs"]:
            if p["method"] in methods:
                key = (p["benchmark"], p["variant"], p["method"])
                c = counts[key][k]
                c[0] += bool(p["success"])
                c[1] += 1
                if p.get("ir") is not None:
                    irs[key].append(float(p["ir"]))
    labels = {k: v for r in runs for k, v in r.get("method_labels", {}).items()}  # as the runs' tables
    seeds = [str(r.get("seed")) for r in runs]
    head = "| Benchmark | Variant | Method | " + " | ".join(f"seed {s}" for s in seeds) + " | pooled RR (%) | mean IR (%) |"
    lines = [f"Machine: {runs[0].get('machine_line', '?')}", "", head,
             "|---|---|---|" + "---:|" * (len(runs) + 2)]
    for (bench, variant, method), per in sorted(counts.items()):
        ok, n = sum(c[0] for c in per), sum(c[1] for c in per)
        cells = " | ".join(f"{c[0]}/{c[1]}" for c in per)
        ir = irs[(bench, variant, method)]
        ir_cell = f"{100 * sum(ir) / len(ir):.1f}" if ir else "–"
        lines.append(f"| {bench} | {variant} | {labels.get(method, method)} | {cells} | "
                     f"{100 * ok / n:.1f} ({ok}/{n}) | {ir_cell} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if not args:
        print(__doc__, file=sys.stderr)
        return 2
    try:
        print(pooled([Path(a) for a in args]))
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    from riga.errors import exit_on_error

    sys.exit(exit_on_error(main))
