"""The training curve of a run of this study, measured offline on its checkpoints.

    .venv/bin/python experiments/real-posed-training/curve.py runs/real-mixed --every 100 \
        --out experiments/real-posed-training/curve-mixed.csv [--real-every 300]

For each checkpoint (``<run>/checkpoints/step-*/model.safetensors``; ``--weights W`` adds a file, e.g.
the shipped one as step 0) it measures, with the ``indoor`` preset at its 256 nodes and every pose
from RIGA's own correspondences (``policies.second_pose.enabled: false``):

* on the **held-out walk** (the last fifth of the HoloLens office walk, fragments every 5 frames,
  every candidate pair under 2 random motions; free for tuning): IR, node-pair precision and RR
  of RIGA's own pose, apart for 10-30 % and 30-100 % overlap (``walk_*`` columns);
* every ``--real-every`` steps, on the **rotated real pairs** (the benchmark's 3DMatch / 3DLoMatch
  pairs of ``3dmatch/pairs.json`` under 3 motions of seed 0; evaluation data: logged for the curve,
  never used to choose): IR and node-pair precision (``real_*`` columns).

Rows are appended to ``--out`` as they are measured; a step already in the file is skipped, so an
interrupted run of this script resumes.
"""

from __future__ import annotations

import sys as _sys
from pathlib import Path as _Path

_sys.path.insert(0, str(_Path(__file__).resolve().parents[1]))  # experiments/: the lab package

import argparse
import csv
import re
import sys
import time
import warnings
from pathlib import Path

import numpy as np

FIELDS = ["step", "weights",
          "walk_lo_n", "walk_lo_ir", "walk_lo_node_precision", "walk_lo_rr",
          "walk_hi_n", "walk_hi_ir", "walk_hi_node_precision", "walk_hi_rr",
          "real_3dmatch_ir", "real_3dlomatch_ir", "real_3dmatch_node_precision", "real_3dlomatch_node_precision",
          "seconds"]


def held_out_walk(motions: int = 2, seed: int = 0):
    """(group, pair) of the held-out walk: every candidate fragment pair under ``motions`` motions."""
    from riga.data.posed_fragments import PosedFragmentPairs

    ds = PosedFragmentPairs(split="val", stride=5, overlap_range=(0.1, 1.0), seed=seed, n=1)
    ds.n = motions * len(ds.candidates)
    for i in range(len(ds)):
        pair = ds[i]
        yield ("lo" if pair.overlap < 0.3 else "hi"), pair


def rotated_real_pairs(seed: int = 0, motions: int = 3):
    from riga.evaluation.suites import real_scan_jobs
    from riga.paths import data_root

    for job in real_scan_jobs(data_root(), motions=motions, seed=seed, original=False):
        yield job.benchmark.lower(), job.pair


def measure(weights: str, walk_pairs, real_pairs) -> dict:
    from lab.fine_level import ir_breakdown
    from riga.evaluation.metrics import rmse_rms
    from riga.pipeline import Registrator, resolve_config

    cfg, _ = resolve_config("indoor", None)
    reg = Registrator(cfg.replace(matching={"fpfh_pose": False}).validate(), weights=weights)
    row: dict = {}
    groups: dict[str, list] = {}
    for group, pair in walk_pairs:
        r = reg.register(pair.source, pair.target)
        c = r.correspondences
        moved = pair.source.points[c[:, 0]] @ pair.transform[:3, :3].T + pair.transform[:3, 3]
        ir = float(np.mean(np.linalg.norm(moved - pair.target.points[c[:, 1]], axis=1) < 0.1)) if len(c) else 0.0
        ok = rmse_rms(pair.source.points, pair.transform, r.transformation) < 0.2
        groups.setdefault(group, []).append((ir, ir_breakdown(reg, pair, 0.1)[0], float(ok)))
    for g in ("lo", "hi"):
        v = np.asarray(groups.get(g, []), float).reshape(-1, 3)
        row.update({f"walk_{g}_n": len(v), f"walk_{g}_ir": v[:, 0].mean(), f"walk_{g}_node_precision": v[:, 1].mean(),
                    f"walk_{g}_rr": v[:, 2].mean()})
    if real_pairs is not None:
        real: dict[str, list] = {}
        for group, pair in real_pairs:
            b = ir_breakdown(reg, pair, 0.1)
            real.setdefault(group, []).append((b[2], b[0]))
        for g in ("3dmatch", "3dlomatch"):
            v = np.asarray(real.get(g, []), float).reshape(-1, 2)
            row.update({f"real_{g}_ir": v[:, 0].mean(), f"real_{g}_node_precision": v[:, 1].mean()})
    return row


def checkpoints(run: Path, every: int) -> list[tuple[int, Path]]:
    out = []
    for d in sorted((run / "checkpoints").glob("step-*")):
        m = re.fullmatch(r"step-(\d+)", d.name)
        if m and int(m.group(1)) % every == 0 and (d / "model.safetensors").is_file():
            out.append((int(m.group(1)), d / "model.safetensors"))
    return sorted(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", nargs="?", default=None, help="a training run's output folder")
    ap.add_argument("--every", type=int, default=100, help="measure checkpoints whose step is a multiple of this")
    ap.add_argument("--real-every", type=int, default=300, help="rotated real pairs every this many steps (0: never)")
    ap.add_argument("--weights", nargs=2, action="append", default=[], metavar=("STEP", "FILE"),
                    help="also measure FILE as step STEP (e.g. 0 src/riga/weights/riga-indoor.safetensors)")
    ap.add_argument("--out", required=True, help="CSV to append to")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    todo = [(int(s), Path(f)) for s, f in args.weights]
    if args.run:
        todo += checkpoints(Path(args.run), args.every)
    out = Path(args.out)
    done = set()
    if out.is_file():
        with out.open() as f:
            done = {int(r["step"]) for r in csv.DictReader(f)}
    walk = list(held_out_walk())
    real = list(rotated_real_pairs()) if args.real_every else []
    for step, w in todo:
        if step in done:
            continue
        t0 = time.time()
        with_real = bool(args.real_every) and step % args.real_every == 0
        row = {"step": step, "weights": str(w), **measure(str(w), walk, real if with_real else None)}
        row["seconds"] = round(time.time() - t0, 1)
        new = not out.is_file()
        with out.open("a", newline="") as f:
            wr = csv.DictWriter(f, FIELDS, restval="")
            if new:
                wr.writeheader()
            wr.writerow({k: (f"{v:.4f}" if isinstance(v, float) else v) for k, v in row.items()})
        print(f"step {step}: " + " ".join(f"{k}={v:.3f}" for k, v in row.items() if isinstance(v, float)),
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
