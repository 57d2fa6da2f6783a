"""How fast a network variant learns node matching that holds on *held-out* synthetic pairs.

    .venv/bin/python experiments/tools/learning_speed.py experiments/indoor-training/train-indoor-cpu.yaml \
        --set network.num_blocks=4 --set training.learning_rate=5e-4 --steps 120

Generates ``--train-pairs`` training and ``--val-pairs`` validation pairs from the config's
``data:`` section (data seed ``--data-seed``, so they differ from the shipped runs' pairs),
keeps their prepared frames in memory (``--cache DIR`` stores them for the next variant),
then trains a freshly seeded model for ``--steps`` steps, one pair per step, each pair
once, and prints the node hit rate and the top-128 rate (see ``node_hit_rate.py``) on the
validation pairs every ``--steps/4`` steps. This is how the CPU presets' network was chosen
(docs/presets.md); no real scan is involved.
"""

from __future__ import annotations

import sys as _sys
from pathlib import Path as _Path

_sys.path.insert(0, str(_Path(__file__).resolve().parents[1]))  # experiments/: the lab package

import argparse
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import torch

from lab.node_matching import NodeHitRate, mean_node_hit_rate
from riga.training.config import read_train_yaml, set_option, setup_from_dict
from riga.training.datasets import build_datasets
from riga.training.trainer import Trainer


def hit_rates(t: Trainer, pairs: int, split: str = "val") -> NodeHitRate:
    t.model.eval()
    tc = t.config.training
    frames = ((p.src, p.tgt, p.T) for p in (t.prepared_pair(split, i) for i in range(pairs)))
    return mean_node_hit_rate(t.model, frames, tc.overlap_threshold, tc.positive_overlap)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    ap.add_argument("--steps", type=int, default=120)
    ap.add_argument("--train-pairs", type=int, default=160)
    ap.add_argument("--val-pairs", type=int, default=10)
    ap.add_argument("--data-seed", type=int, default=7)
    ap.add_argument("--train-eval", type=int, default=0, metavar="N",
                    help="also report the hit rate on the first N training pairs (seen ones)")
    ap.add_argument("--cache", type=Path, default=None, help="folder for the prepared frames (reused if present)")
    ap.add_argument("--val-overlap", type=float, nargs=2, default=None, metavar=("LO", "HI"),
                    help="draw the validation pairs in this overlap range (e.g. 0.1 0.3, 3DLoMatch's)")
    ap.add_argument("--save", type=Path, default=None, help="write the trained model here (safetensors)")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    raw = read_train_yaml(args.config)
    for item in args.set:
        set_option(raw, item)
    raw.setdefault("data", {}).update(train_pairs=args.train_pairs, val_pairs=args.val_pairs, seed=args.data_seed)
    setup = setup_from_dict(raw)
    if args.val_overlap is not None:
        setup.data.with_val_overlap(tuple(args.val_overlap))
    setup.run.cache_frames = True
    setup.run.num_workers = 0
    train_set, val_set = build_datasets(setup.data)
    with tempfile.TemporaryDirectory() as tmp:
        t = Trainer(setup.config, train_set, val_set, out_dir=tmp, run=setup.run, data=setup.data)
        t0 = time.time()
        for split, n in (("train", args.train_pairs), ("val", args.val_pairs)):
            for i in range(n):
                f = args.cache / f"{split}_{i}.pt" if args.cache else None
                if f is not None and f.is_file():
                    t.preload(split, i, torch.load(f, weights_only=False))  # our own cache
                else:
                    prepared = t.prepared_pair(split, i)
                    if f is not None:
                        f.parent.mkdir(parents=True, exist_ok=True)
                        torch.save(prepared, f)
        print(f"{args.train_pairs} + {args.val_pairs} pairs ready in {time.time() - t0:.0f} s", flush=True)
        every = max(args.steps // 4, 1)
        seen = min(args.train_eval, args.train_pairs)
        extra = " | hit, seen pairs" if seen else ""

        def seen_hit() -> str:
            return f" | {hit_rates(t, seen, 'train')[0]:.3f}" if seen else ""

        print(f"| step | hit | top-128 | coarse | fine{extra} |\n|---:|---:|---:|---:|---:|" + ("---:|" if seen else ""))
        hit, top = hit_rates(t, args.val_pairs)
        print(f"| 0 | {hit:.3f} | {top:.3f} | | {seen_hit()} |", flush=True)
        losses = []
        t0 = time.time()
        for s in range(1, args.steps + 1):
            i = (s - 1) % args.train_pairs
            st = t.train_step([i], (s - 1) // args.train_pairs)
            losses.append((st["coarse"], st["fine"]))
            if s % every == 0 or s == args.steps:
                hit, top = hit_rates(t, args.val_pairs)
                c, f = np.mean(losses[-every:], 0)
                print(f"| {s} | {hit:.3f} | {top:.3f} | {c:.3f} | {f:.3f}{seen_hit()} |", flush=True)
        print(f"{args.steps} steps in {time.time() - t0:.0f} s")
        if args.save is not None:
            t.export_weights(args.save)
        t.close()
    return 0


if __name__ == "__main__":
    from riga.errors import exit_on_error

    sys.exit(exit_on_error(main))
