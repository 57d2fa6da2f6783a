"""Fine-level quality of weights on the held-out *synthetic* pairs of a training config.

    .venv/bin/python experiments/tools/fine_level.py experiments/descriptor-variants/fine-ppf.yaml W.safetensors [W2 ...] [--pairs 12]
        [--val-overlap 0.1 0.3] [--matches-per-row K]

Each weights file runs with the network it was trained with (its stored config); the pairs come
from the config's ``data:`` section (and its pair pool), never from real evaluation data. Per
weights: correspondences per node pair, fine IR and correct correspondences per node pair on the
ground-truth node pairs (the fine level alone), then correspondences, IR and inliers from the
model's own top-K node pairs (:mod:`lab.fine_level`).
"""

from __future__ import annotations

import sys as _sys
from pathlib import Path as _Path

_sys.path.insert(0, str(_Path(__file__).resolve().parents[1]))  # experiments/: the lab package

import argparse
import sys
import tempfile
import warnings

from lab.fine_level import mean_fine_level_stats
from riga.model.riga import RIGA
from riga.model.weights import load_weights, weights_config
from riga.training.config import load_train_config
from riga.errors import InputError
from riga.training.datasets import held_out_sets
from riga.training.trainer import Trainer


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("weights", nargs="+")
    ap.add_argument("--pairs", type=int, default=12)
    ap.add_argument("--val-overlap", type=float, nargs=2, default=None, metavar=("LO", "HI"))
    ap.add_argument("--matches-per-row", type=int, default=0, help="0: mutual maxima (the paper)")
    ap.add_argument("--tau", type=float, default=0.1, help="inlier distance (m)")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    setup = load_train_config(args.config)
    try:
        train_set, val_set = held_out_sets(setup.data, args.pairs, args.val_overlap)
    except InputError as e:
        raise SystemExit(str(e)) from None
    tc = setup.config.training
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(setup.config, train_set, val_set, out_dir=tmp, run=setup.run, data=setup.data)
        pairs = [trainer.prepared_pair("val", i) for i in range(args.pairs)]
        trainer.close()
    print(f"{args.pairs} held-out pairs, matches_per_row {args.matches_per_row}, tau {args.tau} m\n")
    print("| weights | corr./node pair | fine IR | correct/node pair | top-K corr. | IR | inliers |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for w in args.weights:
        cfg = (weights_config(w) or setup.config).replace(matching={"matches_per_row": args.matches_per_row})
        model = RIGA.from_config(cfg)
        load_weights(model, w, cfg)
        model.eval()
        s = mean_fine_level_stats(model, ((p.src, p.tgt, p.T) for p in pairs),
                                  overlap_threshold=tc.overlap_threshold, positive=tc.positive_overlap,
                                  tau=args.tau, point_neighbors=cfg.sampling.point_neighbors)
        print(f"| {w} | {s.given_per_pair:.2f} | {s.given_ir:.3f} | {s.given_correct_per_pair:.2f} "
              f"| {s.pred_count:.0f} | {s.pred_ir:.3f} | {s.pred_inliers:.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    from riga.errors import exit_on_error

    sys.exit(exit_on_error(main))
