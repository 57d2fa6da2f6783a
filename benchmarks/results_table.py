"""The README's results table from the runs of ``benchmarks/results.sh``.

    .venv/bin/python benchmarks/results_table.py runs/results

Reads ``indoor-seed*/real-scans.json`` and ``ransac5cm-seed*/real-scans.json`` (rotated pairs,
RR by RMSE < 0.2 m, pooled over the seeds), ``shapes/shapes.json`` (held-out shapes: share within
5°, mean RRE) and ``lidar/lidar.json`` (BALM near and far pairs: RRE < 5°, RTE < 2 m); a part
whose folder is missing is left out of the table with a note. Prints Markdown.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from riga.errors import InputError


def _runs(out: Path, prefix: str, name: str) -> list[dict]:
    return [json.loads(p.read_text()) for p in sorted(out.glob(f"{prefix}-seed*/{name}"))]


def _pooled(runs: list[dict], method: str, benchmark: str, own: bool = False) -> str:
    ok = n = 0
    for r in runs:
        for p in r["pairs"]:
            if p["method"] == method and p["benchmark"] == benchmark and p["variant"] == "rotated":
                n += 1
                ok += bool((p.get("own") or p)["success"] if own else p["success"])
    return f"{100 * ok / n:.1f} % ({ok}/{n})" if n else "–"


def table(out: Path) -> str:
    indoor, ransac = _runs(out, "indoor", "real-scans.json"), _runs(out, "ransac5cm", "real-scans.json")
    rows, notes = [], []
    head = "| data | riga | RIGA's own pose | FPFH + SC² | FPFH + RANSAC | KISS-Matcher |\n|---|---:|---:|---:|---:|---:|"
    if indoor:
        seeds = ", ".join(str(r["seed"]) for r in indoor)
        for b in ("3DMatch", "3DLoMatch"):
            rows.append(f"| rotated {b} (`indoor`, motion seeds {seeds}) | {_pooled(indoor, 'riga-sc2', b)} | "
                        f"{_pooled(indoor, 'riga-sc2', b, own=True)} | {_pooled(indoor, 'fpfh-sc2', b)} | "
                        f"{_pooled(ransac, 'fpfh-ransac', b) if ransac else '–'} (5 cm) | – |")
    else:
        notes.append(f"no indoor runs in {out}")
    shapes = out / "shapes" / "shapes.json"
    if shapes.is_file():
        s = {(x["method"], x["shape_set"]): x for x in json.loads(shapes.read_text())["summary"]
             if x["scope"] == "all seeds"}

        def cell(method):
            x = s.get((method, "held-out"))
            return f"{100 * x['within_5']:.1f} % ({x['rre_mean']:.1f}°)" if x else "–"
        n = s.get(("riga-sc2", "held-out"), {}).get("n", 0)
        rows.append(f"| unseen object shapes, within 5° (mean RRE) (`object`, {n} pairs) | {cell('riga-sc2')} | | | "
                    f"{cell('fpfh-ransac-icp')} (+ ICP) | – |")
    else:
        notes.append("held-out shapes not run (the optional meshes: scripts/fetch-held-out-meshes.sh)")
    lidar = out / "lidar" / "lidar.json"
    if lidar.is_file():
        summary = json.loads(lidar.read_text())["summary"]
        for key in ("2–12 apart", "24–48 apart"):
            g = summary.get(key, {})

            def cell(method):
                x = g.get(method)
                return f"{x['success']}/{x['n']}" if x and x.get("n") else "–"
            rows.append(f"| LiDAR hall, scans {key.replace(' apart', '')} apart (`outdoor`) | {cell('riga')} | | "
                        f"{cell('fpfh-sc2')} | {cell('fpfh-ransac')} | {cell('kiss-matcher')} |")
    else:
        notes.append(f"no LiDAR run in {out}")
    if not rows:
        raise InputError(f"{out} holds none of the runs of benchmarks/results.sh")
    text = head + "\n" + "\n".join(rows) + "\n"
    return text + "".join(f"\n_{n}_\n" for n in notes)


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print("usage: results_table.py RUNS_DIR", file=sys.stderr)
        return 2
    try:
        print(table(Path(argv[0])))
    except (InputError, OSError, ValueError, KeyError) as e:
        print(f"results_table: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
