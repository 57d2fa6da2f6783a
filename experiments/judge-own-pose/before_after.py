"""The old and the new second-pose choice rule, from the same benchmark runs.

    .venv/bin/python experiments/judge-own-pose/before_after.py runs/judge/after-seed{0,1,2,30,31,32}

Each argument is the ``--out`` folder of one ``riga benchmark --suite real-scans`` run of
``indoor-normals.yaml`` (``policies.second_pose.choice: inliers+normals``). A RIGA row's record holds
both candidate poses judged by the ground truth (``candidates``: RMSE₁ of RIGA's and FPFH's), the
supports the old rule compares and whether the poses disagreed (then the normal fitness of both is
recorded), so the old rule's (``inliers``) choice is recomputed exactly on the same poses:

* old rule: FPFH's pose when the poses disagree and it has more inliers over both sets;
* new rule: the pipeline's own choice in the run (that, unless the normals veto it).

Per subset (3DMatch / 3DLoMatch, the rotated variant: 15 pairs a seed) and seed: the pairs each rule
registers (RMSE₁ < 0.2 m), RIGA's own pose (the pose before the second pose), the oracle (the better
candidate by the ground truth) and the ``fpfh-sc2`` baseline of the same run; then the ship rule of
README.md (the new rule registers no fewer pairs than the old one on either subset, pooled over the
seeds). IR: the mean inlier ratio (0.1 m) of RIGA's own correspondences over the pairs where FPFH's
pose was not kept (where it was, the record holds FPFH's correspondences instead). ``--json``: the
per-pair records.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path

SUBSETS = ("3DMatch", "3DLoMatch")
RMSE_OK = 0.2


def old_rule(choice: dict) -> bool:
    """The shipped ``inliers`` rule on a record of the ``inliers+normals`` run: the normal fitness is
    recorded exactly where the poses disagree (riga.registration.policies.SecondPose)."""
    if not choice.get("estimated"):
        return False
    s = choice["support"]
    disagree = "normal_fitness" in choice or bool(choice.get("chosen"))
    return disagree and s["fpfh_on_riga"] + s["fpfh_on_fpfh"] > s["riga_on_riga"] + s["riga_on_fpfh"]


def pair_records(run: Path, variant: str, method: str = "riga-sc2") -> list[dict]:
    path = run / "real-scans.json"
    if not path.is_file():
        raise SystemExit(f"before_after.py: {path} not found (run the benchmark of README.md section 3 first)")
    doc = json.loads(path.read_text())
    rows = [p for p in doc["pairs"] if p["variant"] == variant]
    baseline = {p["pair"]: p["success"] for p in rows if p["method"] == "fpfh-sc2"}
    out = []
    for p in rows:
        if p["method"] != method:
            continue
        c = p["choice"]
        rec = {"seed": doc["seed"], "pair": p["pair"], "benchmark": p["benchmark"], "estimated": bool(c.get("estimated")),
               "new": p["success"], "own": p["own"]["success"], "oracle": bool(p["oracle_success"]),
               "fpfh_sc2": baseline.get(p["pair"]), "new_kept": bool(p["fpfh_kept"]), "ir": p["ir"]}
        if rec["estimated"]:
            if c.get("choice") != "inliers+normals":
                raise SystemExit(f"before_after.py: {path} was not run with choice inliers+normals")
            old = old_rule(c)
            rec["old_kept"] = old
            rec["old"] = p["candidates"]["fpfh" if old else "riga"] < RMSE_OK
            rec["normal_fitness"] = c.get("normal_fitness")
        else:
            rec["old_kept"], rec["old"] = False, p["success"]
        out.append(rec)
    return out


def table(records: list[dict]) -> tuple[str, dict]:
    by = defaultdict(list)
    for r in records:
        by[(r["benchmark"], r["seed"])].append(r)
    seeds = sorted({r["seed"] for r in records})
    lines = ["| subset | seed | pairs | old rule (`inliers`) | new rule (`inliers+normals`) | RIGA's own pose | oracle "
             "| `fpfh-sc2` | FPFH pose kept old / new | IR of RIGA's correspondences (pairs) |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    pooled = {}
    for b in SUBSETS:
        tot = defaultdict(int)
        for s in seeds + ["pooled"]:
            rs = [r for r in records if r["benchmark"] == b] if s == "pooled" else by.get((b, s), [])
            if not rs:
                continue
            n = {k: sum(bool(r[k]) for r in rs) for k in ("old", "new", "own", "oracle", "old_kept", "new_kept")}
            fs = [r["fpfh_sc2"] for r in rs if r["fpfh_sc2"] is not None]
            f = f"{sum(fs)}/{len(fs)}" if fs else "–"
            bold = "**" if s == "pooled" else ""
            # the row's correspondences are FPFH's where FPFH's pose was kept: RIGA's IR only elsewhere
            irs = [r["ir"] for r in rs if not r["new_kept"]]
            ir = f"{100 * sum(irs) / len(irs):.1f} % ({len(irs)})" if irs else "–"
            lines.append(f"| {b} | {bold}{s}{bold} | {len(rs)} | {bold}{n['old']}{bold} | {bold}{n['new']}{bold} | "
                         f"{n['own']} | {n['oracle']} | {f} | {n['old_kept']} / {n['new_kept']} | {ir} |")
            if s == "pooled":
                tot = {**n, "pairs": len(rs), "fpfh_sc2": sum(fs) if fs else None}
        pooled[b] = dict(tot)
    return "\n".join(lines), pooled


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path, help="benchmark --out folders of indoor-normals.yaml")
    p.add_argument("--variant", default="rotated", choices=("rotated", "original"))
    p.add_argument("--json", type=Path, help="write the per-pair records here")
    args = p.parse_args(argv)
    records = [r for run in args.runs for r in pair_records(run, args.variant)]
    text, pooled = table(records)
    print(text)
    changed = [r for r in records if r["old"] != r["new"]]
    print(f"\nPairs where the two rules end differently: {len(changed)}"
          + "".join(f"\n- seed {r['seed']} {r['pair']}: old {'registers' if r['old'] else 'fails'}, new "
                    f"{'registers' if r['new'] else 'fails'} (normal fitness RIGA / FPFH: "
                    f"{r['normal_fitness']['riga']:.3f} / {r['normal_fitness']['fpfh']:.3f})" for r in changed))
    seeds = sorted({r["seed"] for r in records})
    ok = all(pooled[b]["new"] >= pooled[b]["old"] for b in pooled)
    print(f"\nShip rule (seeds {' '.join(map(str, seeds))}, pooled per subset): new >= old on "
          + ", ".join(f"{b} {pooled[b]['new']} vs {pooled[b]['old']}" for b in pooled)
          + f": {'passes' if ok else 'fails'}"
          + ("" if set(seeds) >= {0, 1, 2, 30, 31, 32} else " (NOT the planned seeds 0 1 2 30 31 32: no decision)"))
    if args.json:
        args.json.write_text(json.dumps({"records": records, "pooled": pooled}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
