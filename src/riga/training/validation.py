"""Validation during training: IR, FMR and RR of the descriptors on held-out pairs (and the
loss with ground-truth node pairs, and the overlap head's AUC)."""

from __future__ import annotations

import warnings
from typing import Callable

import numpy as np
import torch

from riga.errors import RigaError
from riga.model.matching import ranked_node_pairs
from riga.model.targets import node_overlap
from riga.registration.estimators import PoseProblem
from riga.training.prepared import PreparedPair


def validation_matches(model, src, tgt, ds, dt, matching):
    """The model's test-time matching, with node pairs by the config's ranking alone: node
    consensus (``matching.consensus_candidates``) and its arbiter are test-time choices of the
    Registrator on top of the descriptors, so validation measures the descriptors the same
    way whether a preset uses them or not."""
    return model.match(src, tgt, ds, dt, ranked_node_pairs(ds.node_proj, dt.node_proj, matching,
                                                           prior=model.node_prior(ds, dt)))


@torch.no_grad()
def validation_metrics(model: torch.nn.Module, pair: Callable[[int], PreparedPair], count: int, config, run,
                       estimator, device: torch.device, pair_loss: Callable | None = None, seed: int = 0) -> dict:
    """Metrics of ``model`` (in eval mode, restored after) on pairs ``pair(0..count-1)``.

    ``estimator``: the pose estimator of RR (``PoseProblem -> result.transformation``);
    ``pair_loss(src, tgt, T, rng) -> (LossTerms, node pairs)``, when given, adds the mean
    ``val_loss``, ``val_coarse``, ``val_fine``. RR: ``rmse_rms`` over the source frame points
    below ``run.rr_threshold``. A pair that cannot be prepared is skipped with a warning.
    """
    from riga.evaluation.metrics import feature_match_recall, inlier_ratio, rmse_rms
    from riga.evaluation.metrics import descriptors_overlap_auc

    was_training = model.training
    model.eval()
    irs, rr, rmses, losses, aucs = [], [], [], [], []
    try:
        for i in range(count):
            try:
                p = pair(i)
            except RigaError as e:
                warnings.warn(f"validation pair {i} skipped: {e}")
                continue
            src, tgt = p.src.to(device), p.tgt.to(device)
            if pair_loss is not None:
                terms, _ = pair_loss(src, tgt, p.T, np.random.default_rng([seed, i, 0x7A1]))
                losses.append([float(t) for t in terms[:3]])
            ds, dt = model.describe(src, tgt)  # once, for the head's AUC and the matches
            if model.overlap_head is not None:
                ov = node_overlap(src, tgt, p.T, config.training.overlap_threshold)
                aucs.append(descriptors_overlap_auc(ds, dt, ov))
            out = validation_matches(model, src, tgt, ds, dt, config.matching)
            sp = src.points.double().cpu().numpy()
            tp = tgt.points.double().cpu().numpy()
            xs, ys = sp[out.src_rows.cpu().numpy()], tp[out.tgt_rows.cpu().numpy()]
            irs.append(inlier_ratio(xs, ys, p.T, run.ir_threshold) if len(xs) else 0.0)
            T_est = estimator(PoseProblem(xs, ys, out.confidence.double().cpu().numpy(),
                                          out.matches.pair.cpu().numpy())).transformation
            e = rmse_rms(sp, p.T, T_est)
            rmses.append(e)
            rr.append(e < run.rr_threshold)
    finally:
        model.train(was_training)
    res = {"val_ir": float(np.mean(irs)) if irs else 0.0,
           "val_fmr": feature_match_recall(irs, run.fmr_threshold),
           "val_rr": float(np.mean(rr)) if rr else 0.0,
           "val_rmse": float(np.median(rmses)) if rmses else float("nan")}
    if losses:
        m = np.mean(np.asarray(losses), 0)
        res.update(val_loss=float(m[0]), val_coarse=float(m[1]), val_fine=float(m[2]))
    if aucs and np.isfinite(aucs).any():
        res["val_overlap_auc"] = float(np.nanmean(aucs))
    return res
