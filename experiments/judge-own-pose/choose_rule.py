"""Rules for the choice between RIGA's pose and FPFH's second pose, scored on choice_signals.py records.

    .venv/bin/python experiments/judge-own-pose/choose_rule.py runs/judge/tune-*.json

For every rule: the pairs whose final pose registers (RMSE₁ < 0.2 m) when the rule chooses, over all
records (pairs without a second pose keep their final pose), next to always-RIGA, always-FPFH and the
oracle (the better of the two by the ground truth). "decisive" = pairs where exactly one candidate
registers: the only ones a rule can win or lose. A rule sees only what the pipeline sees (no ground
truth); where the two poses agree (``apart_m`` below the finest ICP threshold, 5 cm) RIGA's is kept, as
the shipped policy does.
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict

AGREE_M = 0.05


def both_sets(r):
    s = r["support"]
    return s["fpfh_on_riga"] + s["fpfh_on_fpfh"] > s["riga_on_riga"] + s["riga_on_fpfh"]


def more(key):
    return lambda r: r["fpfh"][key] > r["riga"][key]


def less(key):
    def rule(r):
        a, b = r["fpfh"][key], r["riga"][key]
        return a is not None and (b is None or a < b)
    return rule


RULES = {
    "inliers over both sets (shipped)": both_sets,
    "FPFH-only support": lambda r: r["support"]["fpfh_on_fpfh"] > r["support"]["riga_on_fpfh"],
    "RIGA-only support": lambda r: r["support"]["fpfh_on_riga"] > r["support"]["riga_on_riga"],
    "fitness @2.5 cm": more("fit@0.025"),
    "fitness @5 cm": more("fit@0.05"),
    "fitness @10 cm": more("fit@0.1"),
    "normal-consistent fitness @2.5 cm": more("nfit@0.025"),
    "normal-consistent fitness @5 cm": more("nfit@0.05"),
    "normal-consistent fitness @10 cm": more("nfit@0.1"),
    "two-way fitness @5 cm": lambda r: (r["fpfh"]["fit@0.05"] + r["fpfh"]["rfit@0.05"]
                                        > r["riga"]["fit@0.05"] + r["riga"]["rfit@0.05"]),
    "point-to-plane residual": less("p2pl"),
    "both sets AND n-fitness @5 cm": lambda r: both_sets(r) and more("nfit@0.05")(r),
    "both sets OR n-fitness @5 cm": lambda r: both_sets(r) or more("nfit@0.05")(r),
    # a veto, not a second vote: FPFH's pose loses when its normal fitness is under half of RIGA's
    "both sets, unless FPFH's n-fitness @5 cm < half RIGA's": lambda r: both_sets(r) and (
        r["fpfh"]["nfit@0.05"] >= 0.5 * r["riga"]["nfit@0.05"]),
}


def final_ok(r, choose_fpfh) -> bool:
    if not r.get("estimated"):
        return r["final_rmse"] < 0.2
    use = choose_fpfh(r) and r["apart_m"] >= AGREE_M
    return (r["fpfh"] if use else r["riga"])["rmse"] < 0.2


def table(records, rules=RULES) -> str:
    groups = defaultdict(list)
    for r in records:
        ov = r.get("overlap")
        band = r.get("benchmark") or ("all" if ov is None else "10-30 %" if ov < 0.3 else ">= 30 %")
        groups[(r["data"], band)].append(r)
    keys = sorted(groups)
    cols = [f"{d} {b} ({len(groups[(d, b)])})" for d, b in keys]
    lines = ["| rule | " + " | ".join(cols) + " | all | decisive |", "|---|" + "---:|" * (len(cols) + 2)]
    decisive = [r for r in records if r.get("estimated") and (r["riga"]["rmse"] < 0.2) != (r["fpfh"]["rmse"] < 0.2)]
    everything = {"always RIGA": lambda r: False, "always FPFH": lambda r: True, **rules}
    for name, rule in everything.items():
        cells = [str(sum(final_ok(r, rule) for r in groups[k])) for k in keys]
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {sum(final_ok(r, rule) for r in records)} | "
                     f"{sum(final_ok(r, rule) for r in decisive)}/{len(decisive)} |")
    oracle = lambda r: r["fpfh"]["rmse"] < r["riga"]["rmse"]  # noqa: E731 (ground truth: not a rule)
    cells = [str(sum(final_ok(r, oracle) for r in groups[k])) for k in keys]
    lines.append(f"| oracle (ground truth) | " + " | ".join(cells) + f" | {sum(final_ok(r, oracle) for r in records)} | "
                 f"{len(decisive)}/{len(decisive)} |")
    return "\n".join(lines)


def main(paths) -> int:
    records = []
    for p in paths:
        records += json.load(open(p))["records"]
    print(table(records))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
