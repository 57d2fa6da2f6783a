"""experiments/indoor-presets/compare_sweeps.py: gains, losses and the sign test of two estimator sweeps of the same registrations."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from riga.errors import InputError

_SCRIPT = Path(__file__).resolve().parent / "compare_sweeps.py"


def _mod():
    spec = importlib.util.spec_from_file_location("compare_sweeps", _SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _sweep(path: Path, rmse: list[float], draws=(0, 1, 2), icp=(4.0, 2.0, 1.0)) -> str:
    row = {"estimator": "sc2-groups", "nodes": 256, "node_pairs": 256, "matches_per_row": 0, "fpfh_matches": 0,
           "threshold": 0.1, "icp": list(icp), "icp_hypotheses": 0, "rmse": rmse, "num_inliers": [10.0] * len(rmse)}
    path.write_text(json.dumps({"rr_threshold": 0.2, "first": 0, "sampling_draws": list(draws), "rows": [row]}))
    return str(path)


def test_gains_losses_and_sign_test(tmp_path):
    mod = _mod()
    a = [0.1] * 6 + [0.5] * 4  # 6 of 10 registered
    b = [0.1] * 5 + [0.5] + [0.1] * 3 + [0.5]  # loses #5, gains #6-8: 8 of 10
    text = mod.compare(mod._read(_sweep(tmp_path / "a.json", a)), mod._read(_sweep(tmp_path / "b.json", b)), ("a", "b"))
    # binomial, 3 of 4 changes one way: p = 2 * (1 + 4) / 16 = 0.625
    assert "| sc2-groups, 0.1 m, ICP 4, 2, 1 | 10 | 6 | 8 | 3 | 1 | 0.625 |" in text
    assert mod.sign_test(0, 0) == 1.0 and mod.sign_test(10, 0) == pytest.approx(2 / 1024)


def test_refuses_sweeps_of_other_registrations(tmp_path):
    mod = _mod()
    a = mod._read(_sweep(tmp_path / "a.json", [0.1] * 4))
    with pytest.raises(InputError, match="differ in draws"):
        mod.compare(a, mod._read(_sweep(tmp_path / "b.json", [0.1] * 4, draws=(3,))))
    with pytest.raises(InputError, match="share no setting"):
        mod.compare(a, mod._read(_sweep(tmp_path / "c.json", [0.1] * 4, icp=(1.0,))))
    with pytest.raises(InputError, match="4 and 5 registrations"):
        mod.compare(a, mod._read(_sweep(tmp_path / "d.json", [0.1] * 5)))
    (tmp_path / "bad.json").write_text('{"rows": [{"estimator": 1}]}')
    with pytest.raises(InputError, match="not an estimator_sweep.py --json output"):
        mod._read(str(tmp_path / "bad.json"))
    with pytest.raises(InputError, match="not found"):
        mod._read(str(tmp_path / "missing.json"))
