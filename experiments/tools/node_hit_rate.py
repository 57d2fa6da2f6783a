"""Node-level matching quality of weights on the held-out *synthetic* pairs of a training config.

    .venv/bin/python experiments/tools/node_hit_rate.py experiments/indoor-training/train-indoor-cpu.yaml W.safetensors [W2 ...] [--pairs 6]
        [--val-overlap 0.1 0.3]
    (a weights argument ``none`` measures the untrained, seeded model)

For each validation pair of the config's ``data:`` section (never real evaluation data):
*hit* = fraction of source nodes with a positive partner (overlap > 0.1) whose nearest
target node in descriptor space overlaps them at all under the ground truth; *top-128* =
fraction of the 128 globally closest node-descriptor pairs that overlap. This is how the
shipped checkpoints were chosen (weight cards in ``src/riga/weights/``). For weights with an
overlap head (``--set network.overlap_head=true``) both rankings read it as the node-pair ranking
does (``--set matching.overlap_weight=W``), and a column gives the head's ROC AUC.
"""

from __future__ import annotations

import sys as _sys
from pathlib import Path as _Path

_sys.path.insert(0, str(_Path(__file__).resolve().parents[1]))  # experiments/: the lab package

import argparse
import dataclasses
import sys
import tempfile
import warnings

import numpy as np

from lab.node_matching import NodeHitRate, mean_node_hit_rate, overlap_auc
from riga.model.weights import load_weights
from riga.training.config import load_train_config
from riga.errors import InputError
from riga.training.datasets import held_out_sets
from riga.training.trainer import Trainer


def hit_rates(trainer: Trainer, pairs: int, split: str = "val") -> NodeHitRate:
    """Mean node hit rate of the trainer's model on its first ``pairs`` pairs of ``split``."""
    trainer.model.eval()
    tc = trainer.config.training
    frames = ((p.src, p.tgt, p.T) for p in (trainer.prepared_pair(split, i) for i in range(pairs)))
    return mean_node_hit_rate(trainer.model, frames, tc.overlap_threshold, tc.positive_overlap)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("weights", nargs="+")
    ap.add_argument("--pairs", type=int, default=6)
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="override the config, e.g. network.neighborhood_nodes=32 for weights with Ψn")
    ap.add_argument("--overlap-weight", type=float, nargs="+", default=None, metavar="W",
                    help="matching.overlap_weight settings, one row each (weights with an overlap head)")
    ap.add_argument("--val-overlap", type=float, nargs=2, default=None, metavar=("LO", "HI"),
                    help="draw the validation pairs in this overlap range (e.g. 0.1 0.3, 3DLoMatch's)")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    setup = load_train_config(args.config, args.set)
    head = setup.config.network.overlap_head
    if args.overlap_weight is not None and not head:
        raise InputError("--overlap-weight needs weights with an overlap head: --set network.overlap_head=true")
    train_set, val_set = held_out_sets(setup.data, args.pairs, args.val_overlap)  # InputError: exit 2, one line
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(setup.config, train_set, val_set, out_dir=tmp, run=setup.run, data=setup.data)
        initial = {k: v.clone() for k, v in trainer.model.state_dict().items()}
        ws = args.overlap_weight if args.overlap_weight is not None else [setup.config.matching.overlap_weight]
        print("| weights | overlap_weight | hit | top-128 |" + (" overlap AUC |" if head else "")
              + "\n|---|---:|---:|---:|" + ("---:|" if head else ""))
        for w in args.weights:
            if w == "none":
                trainer.model.load_state_dict(initial)
            else:
                load_weights(trainer.model, w, setup.config)
            auc = ""
            if head:
                tc = setup.config.training
                aucs = [overlap_auc(trainer.model, p.src, p.tgt, p.T, tc.overlap_threshold)
                        for p in (trainer.prepared_pair("val", i) for i in range(args.pairs))]
                auc = f" {np.nanmean(aucs):.3f} |"
            for ow in ws:
                trainer.model.matching_cfg = dataclasses.replace(setup.config.matching, overlap_weight=ow)
                hit, top = hit_rates(trainer, args.pairs)
                print(f"| {w} | {ow:g} | {hit:.3f} | {top:.3f} |{auc}", flush=True)
        trainer.close()
    return 0


if __name__ == "__main__":
    from riga.errors import exit_on_error

    sys.exit(exit_on_error(main))
