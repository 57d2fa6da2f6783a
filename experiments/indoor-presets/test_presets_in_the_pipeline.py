"""The indoor preset variants of experiments/indoor-presets/ in the pipeline: node consensus, more
nodes, all node pairs by consensus (measured numbers: docs in experiments/JOURNAL.md)."""

from __future__ import annotations

import pytest

import dataclasses
import functools
from pathlib import Path

import numpy as np

from riga.config import RigaConfig

HERE = Path(__file__).resolve().parent


def test_the_variant_files_switch_node_consensus():
    assert RigaConfig.from_yaml(HERE / "indoor-ranking.yaml").matching.consensus_candidates == 0
    m = RigaConfig.from_yaml(HERE / "indoor-consensus.yaml").matching
    assert (m.consensus_candidates, m.consensus_radius, m.consensus_share) == (1024, 0.15, 0.5)
    assert RigaConfig.from_yaml(HERE / "indoor-consensus.yaml").policies.arbiter is False


@pytest.mark.slow
def test_node_consensus_in_the_pipeline_raises_the_demo_pairs_ir():
    """experiments/indoor-presets/indoor-consensus.yaml against experiments/indoor-presets/indoor-ranking.yaml (the preset's ranking
    alone), shipped weights, the built-in demo pairs
    (voxelised as the preset does). Measured: node-pair precision 0.188 -> 0.355 and 0.570 ->
    0.777, IR 0.046 -> 0.076 and 0.220 -> 0.310 (seeds 0, 1; on seed 2, where both fail to
    register, 0.082 -> 0.051 and 0.024 -> 0.011: docs/presets.md, "Node consensus")."""
    import warnings

    import riga
    from riga.demo import demo_pair
    from lab.fine_level import ir_breakdown

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plain = riga.Registrator(str(HERE / "indoor-ranking.yaml"))
        cons = riga.Registrator(str(HERE / "indoor-consensus.yaml"))
    assert cons.weights_sha256 == plain.weights_sha256  # the shipped indoor file
    for seed in (0, 1):
        pair, _ = demo_pair("indoor", seed, True)
        a, b = ir_breakdown(plain, pair), ir_breakdown(cons, pair)
        assert b.node_pair_precision > a.node_pair_precision + 0.1
        assert b.ir > 1.3 * a.ir


@functools.lru_cache(maxsize=None)
def _demo_breakdowns(config: str):
    """(Registrator, IR breakdowns of demo pairs 0 and 1) of a preset or a file in configs/,
    computed once for the tests that compare node counts on them."""
    import warnings

    import riga
    from riga.demo import demo_pair
    from lab.fine_level import ir_breakdown

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reg = riga.Registrator(config if config == "indoor" else str(HERE / config))
    return reg, tuple(ir_breakdown(reg, demo_pair("indoor", seed, True)[0]) for seed in (0, 1))


@pytest.mark.slow
def test_more_nodes_at_test_time_raise_the_demo_pairs_ir():
    """experiments/indoor-presets/indoor-768.yaml (768 nodes per cloud, its own file riga-indoor-768 named by its
    ``weights:`` key) and the shipped indoor file read at 768 nodes, against `indoor` (256 nodes),
    on the built-in demo pairs. Measured (seeds 0, 1): IR 0.098 -> 0.148 (its file) / 0.171 (the
    indoor file) and 0.316 -> 0.660 / 0.659; fine precision 0.297 -> 0.556 / 0.547 and 0.393 ->
    0.731 / 0.717 (docs/presets.md, "768 nodes")."""
    import riga
    from riga.demo import demo_pair
    from lab.fine_level import ir_breakdown
    from riga.model.weights import file_sha256

    few, few_b = _demo_breakdowns("indoor")
    many, many_b = _demo_breakdowns("indoor-768.yaml")
    same_file = riga.Registrator(few.config.replace(sampling={"num_nodes": 768}), weights=few.weights_path)
    assert many.weights_path.resolve() == HERE / "riga-indoor-768.safetensors"
    assert many.weights_sha256 == file_sha256(HERE / "riga-indoor-768.safetensors") != few.weights_sha256
    assert (few.config.sampling.num_nodes, many.config.sampling.num_nodes) == (256, 768)
    for seed, a, b_own in zip((0, 1), few_b, many_b):
        for b in (b_own, ir_breakdown(same_file, demo_pair("indoor", seed, True)[0])):
            assert b.fine_precision > a.fine_precision + 0.15
            assert b.ir > 1.3 * a.ir


@pytest.mark.slow
def test_1024_nodes_refine_the_768_config_on_the_demo_pairs():
    """experiments/indoor-presets/indoor-1024.yaml reads the same file as indoor-768 (riga-indoor-768) at 1024 nodes:
    smaller vicinities, so more of a node pair's correspondences lie within the inlier distance.
    Measured on the demo pairs, seeds 0 / 1 (2 / 3): fine precision 0.556 -> 0.609, 0.731 -> 0.807
    (0.593 -> 0.829, 0.688 -> 0.842); IR 0.148 -> 0.159, 0.660 -> 0.719 (0.054 -> 0.119, 0.160 ->
    0.193); docs/presets.md, "1024 nodes"."""
    r768, r768_b = _demo_breakdowns("indoor-768.yaml")
    r1024, r1024_b = _demo_breakdowns("indoor-1024.yaml")
    assert r1024.weights_sha256 == r768.weights_sha256
    assert (r768.config.sampling.num_nodes, r1024.config.sampling.num_nodes) == (768, 1024)
    assert dataclasses.replace(r1024.config, name=r768.config.name,
                               sampling=r768.config.sampling) == r768.config  # nothing else differs
    for a, b in zip(r768_b, r1024_b):
        assert b.fine_precision > a.fine_precision + 0.04
        assert b.ir > a.ir


@pytest.mark.slow
def test_1536_nodes_with_all_node_pairs_by_consensus_raise_the_posed_frames_ir(data_root):
    """experiments/indoor-presets/indoor-1536-consensus.yaml against experiments/indoor-presets/indoor-1024.yaml (the same file,
    riga-indoor-768): 1536 nodes and all 256 node pairs chosen by node consensus among the
    ranking's 1024 best, without the arbiter. On the 10 real posed Kinect frame pairs of
    train-real (one motion each; free for tuning) measured IR 0.233 -> 0.335 (no pair lower),
    node-pair precision 0.306 -> 0.372. Rotated real pairs, RIGA's own correspondences (seeds 0-2):
    59.0 / 10.2 % against 23.4 / 4.7 % (docs/presets.md, "All node pairs by consensus")."""
    import warnings

    import riga
    from lab.posed_frames import PosedFramePairs
    from lab.fine_level import ir_breakdown

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r1024 = riga.Registrator(str(HERE / "indoor-1024.yaml"))
        cons = riga.Registrator(str(HERE / "indoor-1536-consensus.yaml"))
    assert cons.weights_sha256 == r1024.weights_sha256
    m = cons.config.matching
    assert (cons.config.sampling.num_nodes, m.consensus_share, cons.config.policies.arbiter) == (1536, 1.0, False)
    pairs = PosedFramePairs(root=data_root / "train-real" / "slambook-kinect-5-posed", n=10, seed=0)
    a = [ir_breakdown(r1024, pairs[i]) for i in range(10)]
    b = [ir_breakdown(cons, pairs[i]) for i in range(10)]
    ir_a, ir_b = np.mean([x.ir for x in a]), np.mean([x.ir for x in b])
    assert ir_b > 1.25 * ir_a
    assert np.mean([x.node_pair_precision for x in b]) > np.mean([x.node_pair_precision for x in a]) + 0.04
    assert sum(y.ir < x.ir - 0.02 for x, y in zip(a, b)) <= 1
