"""The lab's fine-level measurements (experiments/lab/fine_level.py): Ψf against the paper's
interpolation, and where the IR is lost (experiments/tools/where_ir_is_lost.py)."""

from __future__ import annotations

import pytest

import math
from pathlib import Path

from lab.fine_level import fine_level_stats
from test_point_features import STEPS, _Crops, _tiny_setup


@pytest.mark.slow
def test_point_features_tell_the_points_of_a_vicinity_apart(tmp_path):
    """Trained the same way on one pair (fine level only, same start, same steps), Ψf gives
    more correct correspondences per node pair than the paper's interpolation, which gives
    nearly equal descriptors to all points of a vicinity. Measured after 150 steps (within 0.02,
    a fifth of the point spacing, only the shared point is correct): the paper's path 1.0 per node pair, none
    correct; Ψf 3.9 per node pair, 1.0 correct."""
    from riga.training.trainer import Trainer

    result = {}
    for features in ("interpolated", "interpolated+ppf"):
        setup = _tiny_setup(tmp_path, features, STEPS)
        cfg = setup.config.replace(sampling={"normal_orientation": "centroid"})
        tr = Trainer(cfg, _Crops(), None, run=setup.run, augment=False)
        for _ in range(STEPS):
            tr.train_step([0], 0)
        p = tr.prepared_pair("train", 0)
        tr.model.eval()
        result[features] = fine_level_stats(tr.model, p.src, p.tgt, p.T, overlap_threshold=0.05, tau=0.02)
        tr.close()
    a, b = result["interpolated"], result["interpolated+ppf"]
    assert b.given_per_pair > 2.0 * a.given_per_pair, (a, b)
    assert b.given_correct_per_pair >= 0.6 and b.given_correct_per_pair > 3 * a.given_correct_per_pair + 0.3, (a, b)


@pytest.mark.slow
def test_ir_breakdown_separates_node_pairs_from_the_fine_level():
    """experiments/tools/where_ir_is_lost.py's per-pair numbers, on the built-in demo pair with the
    shipped indoor weights. Measured (hub-corrected node pairs alone, experiments/indoor-presets/indoor-ranking.yaml):
    node-pair precision
    0.188, fine precision 0.304, IR 0.046 of 461 correspondences (the paper's distance ranking:
    0.176, 0.226, 0.035 of 372). Under a wrong ground truth (5 m off) nothing is right."""
    import riga
    from riga.data.pair import RegistrationPair
    from riga.demo import demo_pair
    from lab.fine_level import ir_breakdown

    reg = riga.Registrator(str(Path(__file__).resolve().parents[1] / "indoor-presets" / "indoor-ranking.yaml"))
    pair, _ = demo_pair("indoor", 0, True)
    b = ir_breakdown(reg, pair)
    assert b.count > 100 and 0.08 < b.node_pair_precision <= 1 and 0.015 < b.ir <= 1
    assert b.fine_precision > 3 * b.ir  # right node pairs carry the inliers
    off = pair.transform.copy()
    off[:3, 3] += 5.0
    w = ir_breakdown(reg, RegistrationPair(pair.source, pair.target, off))
    assert w.count == b.count and w.node_pair_precision == 0 and w.ir == 0 and math.isnan(w.fine_precision)
