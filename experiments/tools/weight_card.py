"""Summarise a training run for a weight card: steps, epochs, wall time, loss and validation curve.

    .venv/bin/python experiments/tools/weight_card.py runs/indoor-cpu

Reads ``train_log.csv`` and ``config.yaml`` of a ``riga train`` output folder and prints
Markdown: the schedule actually run and the validation rows (IR / FMR / RR on the held-out
synthetic pairs). Measured results on real data are added to the card by hand, with the
command that produced them.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np
import yaml


def summarise(run_dir: Path) -> str:
    log = run_dir / "train_log.csv"
    if not log.is_file():
        raise SystemExit(f"no train_log.csv in {run_dir}")
    rows = list(csv.DictReader(log.open()))
    train = [r for r in rows if r["kind"] == "train"]
    val = [r for r in rows if r["kind"] == "val"]
    if not train:
        raise SystemExit(f"{log} has no training rows")
    cfg = yaml.safe_load((run_dir / "config.yaml").read_text()) if (run_dir / "config.yaml").is_file() else {}
    wall = sum(float(r["time_s"]) for r in train if r["time_s"])
    steps = int(train[-1]["step"])
    epochs = int(train[-1]["epoch"]) + 1
    pairs = sum(float(r["num_pairs"]) for r in train)
    out = [f"- steps: {steps} optimizer steps ({pairs:.0f} pair passes, {epochs} epochs started)",
           f"- wall time of the steps: {wall / 60:.1f} min (sum of step times; data generation overlaps)",
           f"- learning rate: {train[0]['lr']} at the start, {train[-1]['lr']} at the end"]
    data = cfg.get("data", {})
    if data:
        out.append(f"- data: {data.get('kind')}, {data.get('train_pairs')} training pairs (seed {data.get('seed')}), "
                   f"{data.get('val_pairs')} validation pairs")
    out.append("")
    out.append("| steps | mean loss | mean coarse | mean fine |")
    out.append("|---:|---:|---:|---:|")
    chunk = max(1, len(train) // 8)
    for i in range(0, len(train), chunk):
        part = train[i:i + chunk]
        m = np.mean([[float(r["loss"]), float(r["coarse"]), float(r["fine"])] for r in part], 0)
        out.append(f"| {part[0]['step']}–{part[-1]['step']} | {m[0]:.3f} | {m[1]:.3f} | {m[2]:.3f} |")
    if val:
        out += ["", "Validation on held-out synthetic pairs (estimator from `run.val_estimator`):", "",
                "| step | val loss | IR | FMR | RR |", "|---:|---:|---:|---:|---:|"]
        for r in val:
            out.append(f"| {r['step']} | {float(r['val_loss']):.3f} | {100 * float(r['val_ir']):.1f} % | "
                       f"{100 * float(r['val_fmr']):.1f} % | {100 * float(r['val_rr']):.1f} % |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path)
    args = ap.parse_args(argv)
    print(summarise(args.run_dir))
    return 0


if __name__ == "__main__":
    from riga.errors import exit_on_error

    sys.exit(exit_on_error(main))
