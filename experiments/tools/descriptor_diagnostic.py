"""Why does a model match held-out nodes badly? Descriptor statistics on cached *synthetic* pairs.

    .venv/bin/python experiments/tools/learning_speed.py experiments/indoor-training/train-indoor-cpu.yaml --set network.num_blocks=4 \
        --steps 120 --cache runs/exp/cache --save k4.safetensors
    .venv/bin/python experiments/tools/descriptor_diagnostic.py experiments/indoor-training/train-indoor-cpu.yaml k4.safetensors \
        --set network.num_blocks=4 --cache runs/exp/cache

For the validation pairs in ``--cache`` (written by ``learning_speed.py``), prints:
the node hit rate; the hit rate when the nearest neighbour is searched among the target's
overlapping nodes only, with its chance level (does the model find the overlap but not the
partner?); the AUC with which the distance to the nearest target descriptor tells overlapping
source nodes from the rest; the held-out coarse (circle) loss; and the mean descriptor
distance of positive (r > 0.1) and negative (r = 0) node pairs. No real scan is involved.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np
import torch

from riga.evaluation.metrics import ranking_auc
from riga.model.matching import NodePairs
from riga.model.weights import load_weights
from riga.training.losses import circle_loss
from riga.model.targets import node_overlap
from riga.training.config import read_train_yaml, set_option, setup_from_dict
from riga.training.datasets import build_datasets
from riga.training.trainer import Trainer


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("weights")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    ap.add_argument("--cache", type=Path, required=True, help="learning_speed.py's cache of prepared pairs")
    ap.add_argument("--val-pairs", type=int, default=10)
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    raw = read_train_yaml(args.config)
    for item in args.set:
        set_option(raw, item)
    setup = setup_from_dict(raw)
    tc, run = setup.config.training, setup.run
    train_set, val_set = build_datasets(setup.data)
    rows, pos_d, neg_d = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        t = Trainer(setup.config, train_set, val_set, out_dir=tmp, run=run)
        load_weights(t.model, args.weights, setup.config)
        t.model.eval()
        dummy = NodePairs(torch.zeros(1, dtype=torch.long), torch.zeros(1, dtype=torch.long), torch.zeros(1))
        for i in range(args.val_pairs):
            f = args.cache / f"val_{i}.pt"
            if not f.is_file():
                raise SystemExit(f"{f} is missing: run learning_speed.py with --cache {args.cache} first")
            p = torch.load(f, weights_only=False)  # our own cache of prepared pairs
            r = node_overlap(p.src, p.tgt, p.T, tc.overlap_threshold).ratio
            with torch.no_grad():
                out = t.model(p.src, p.tgt, dummy)
            x, y = out.src.node_proj, out.tgt.node_proj
            D = torch.cdist(x, y).numpy()
            loss = float(circle_loss(x, y, torch.as_tensor(r), tc.positive_overlap, tc.circle_margin_pos,
                                     tc.circle_margin_neg, tc.circle_gamma, tc.circle_overlap_weighting,
                                     tc.circle_normalize))
            has = r.max(1) > tc.positive_overlap
            ov_s, ov_t = r.max(1) > 0, r.max(0) > 0
            hit = (r[np.arange(len(D)), D.argmin(1)] > 0)[has].mean()
            rr = r[:, ov_t]
            within = (rr[np.arange(len(D)), D[:, ov_t].argmin(1)] > 0)[has].mean()
            chance = (rr[has] > 0).mean(1).mean()
            dmin = D.min(1)
            rows.append((hit, within, chance, ranking_auc(-dmin[ov_s], -dmin[~ov_s]), loss))
            pos_d.append(D[r > tc.positive_overlap])
            neg_d.append(D[r == 0])
        t.close()
    m = np.nanmean(np.asarray(rows), 0)
    pos, neg = np.concatenate(pos_d), np.concatenate(neg_d)
    print("| hit | hit among target overlap nodes | chance there | overlap-vs-rest AUC | held-out coarse loss "
          "| positive d | negative d |\n|---:|---:|---:|---:|---:|---:|---:|")
    print(f"| {m[0]:.3f} | {m[1]:.3f} | {m[2]:.3f} | {m[3]:.3f} | {m[4]:.3f} | {pos.mean():.3f} ± {pos.std():.3f} "
          f"| {neg.mean():.3f} ± {neg.std():.3f} |")
    return 0


if __name__ == "__main__":
    from riga.errors import exit_on_error

    sys.exit(exit_on_error(main))
