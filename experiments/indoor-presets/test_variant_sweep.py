"""experiments/indoor-presets/variant_sweep.py, experiments/indoor-presets/second_pose_sweep.py and experiments/indoor-presets/fusion_sweep.py: preset variants parsed from the command line, bad
ones and bad settings refused with exit 2 and one line, and one real end-to-end registration per variant."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from riga.errors import InputError

_ROOT = Path(__file__).resolve().parents[2]
_HERE = Path(__file__).resolve().parent
_EXP = _ROOT / "experiments"


def _mod():
    spec = importlib.util.spec_from_file_location("variant_sweep", _HERE / "variant_sweep.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_variants_are_parsed_with_yaml_values():
    parse = _mod().parse_variant
    assert parse("preset:") == ("preset", {})
    assert parse("f:matching.fpfh_matches=2500,matching.coarse_to_fine=false,estimator.inlier_threshold=0.1") == (
        "f", {"matching": {"fpfh_matches": 2500, "coarse_to_fine": False}, "estimator": {"inlier_threshold": 0.1}})
    assert parse("f:matching.fpfh_pose_icp_scales=[2,1],matching.fpfh_pose_points=9") == (
        "f", {"matching": {"fpfh_pose_icp_scales": [2, 1], "fpfh_pose_points": 9}})
    for bad in (":matching.a=1", "f:matching.a", "f:fpfh_matches=1", "f:.a=1"):
        with pytest.raises(InputError, match="bad --variant"):
            parse(bad)


def test_bad_variants_exit_2_with_one_line(capsys):
    main = _mod().main
    cfg = str(_ROOT / "tests" / "fixtures" / "train-tiny.yaml")
    assert main([cfg, "default", "--variant", "f:matching"]) == 2
    assert main([cfg, "default", "--variant", "f:matching.fpfh_fusion=0.5"]) == 2  # needs fpfh_matches
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "bad --variant" in err[0] and "fpfh_matches.fusion" in err[1]


@pytest.mark.slow
def test_one_pair_end_to_end(tmp_path, capsys):
    out = tmp_path / "v.json"
    cfg = str(_EXP / "indoor-training" / "compare-attention-k2c.yaml")
    weights = str(_ROOT / "src" / "riga" / "weights" / "riga-indoor.safetensors")
    assert _mod().main([cfg, weights, "--pairs", "1", "--variant", "preset:",
                        "--variant", "fused:matching.fpfh_matches=300,matching.fpfh_fusion=0.5,"
                        "matching.coarse_to_fine=false", "--json", str(out)]) == 0
    table = capsys.readouterr().out
    assert "| preset |" in table and "| fused |" in table
    rows = json.loads(out.read_text())["rows"]
    assert len(rows["preset"]["ok"]) == len(rows["fused"]["ok"]) == 1
    assert 0 < rows["fused"]["n"][0] <= 300
    assert 0 <= rows["fused"]["inl"][0] <= rows["fused"]["n"][0]


def test_fusion_sweep_refuses_negative_settings_with_exit_2(capsys):
    spec = importlib.util.spec_from_file_location("fusion_sweep", _HERE / "fusion_sweep.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    cfg = str(_EXP / "indoor-training" / "compare-attention-k2c.yaml")
    assert mod.main([cfg, "default", "--weights-fused", "-1", "0.5", "--one-way", "-2"]) == 2
    assert mod.main([str(_ROOT / "nope.yaml"), "default"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["error: --weights-fused must be >= 0, got -1.0; --one-way must be >= 0, got -2",
                   f"error: training config not found: {_ROOT / 'nope.yaml'}"]


def _second_pose_sweep():
    spec = importlib.util.spec_from_file_location("second_pose_sweep", _HERE / "second_pose_sweep.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.slow
def test_second_pose_sweep_equals_the_full_pipeline_per_variant(tmp_path, capsys, data_root):
    """Each variant's pose from the sweep (one registration a pair) is the pose of a full
    registration with that variant's settings; the preset's is the plain registration's."""
    from riga.evaluation.metrics import rmse_rms
    from riga.pipeline import Registrator
    from riga.training.config import load_train_config
    from riga.training.datasets import held_out_pairs, held_out_sets

    cfg = str(_EXP / "tuning-sets" / "validate-real-fragments.yaml")
    weights = str(_ROOT / "src" / "riga" / "weights" / "riga-indoor.safetensors")
    mod = _second_pose_sweep()
    out = tmp_path / "s.json"
    variants = {"fine": {"matching": {"fpfh_pose_icp_scales": [1]}},
                "few": {"matching": {"fpfh_pose_points": 800}}}
    argv = [cfg, weights, "--pairs", "1", "--first", "9", "--json", str(out)]
    for name, ch in variants.items():
        (key, value), = ch["matching"].items()
        argv += ["--variant", f"{name}:matching.{key}={value}".replace(" ", "")]
    assert mod.main(argv) == 0
    assert "| fine |" in capsys.readouterr().out
    row = json.loads(out.read_text())["rows"][0]
    assert row["second_pose"] and set(row["records"]) == {"preset", "fine", "few"}
    assert row["records"]["few"]["support"]["num_fpfh"] < row["records"]["preset"]["support"]["num_fpfh"]
    setup = load_train_config(cfg, [])
    _, val = held_out_sets(setup.data, 10, None)
    (_, pair), = list(held_out_pairs(val, 9, 1))
    for name, changes in {"preset": {}, **variants}.items():
        res = Registrator(setup.config.replace(**changes), weights=weights).register(pair.source, pair.target)
        ok = rmse_rms(pair.source.points, pair.transform, res.transformation) < setup.run.rr_threshold
        assert ok == row["ok"][name], name
    assert row["ok"]["fine"] and not row["ok"]["preset"]  # this crop pair: the short ICP keeps the right FPFH pose


def test_second_pose_sweep_refuses_other_sections_with_exit_2(capsys):
    cfg = str(_EXP / "tuning-sets" / "validate-real-fragments.yaml")
    assert _second_pose_sweep().main([cfg, "default", "--variant", "x:estimator.icp=false"]) == 2
    assert "the second pose's settings only" in capsys.readouterr().err
