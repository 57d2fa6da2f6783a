"""experiments/judge-own-pose/before_after.py: the old choice rule recomputed from a run of the new one."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

_SCRIPT = Path(__file__).resolve().parent / "before_after.py"


def _mod():
    spec = importlib.util.spec_from_file_location("before_after", _SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _row(pair, bench, success, riga_rmse, fpfh_rmse, support, normals=None, chosen=False):
    choice = {"estimated": True, "chosen": chosen, "choice": "inliers+normals", "support": support}
    if normals is not None:
        choice["normal_fitness"] = normals
    return {"method": "riga-sc2", "pair": pair, "benchmark": bench, "variant": "rotated", "success": success,
            "ir": 0.05, "own": {"success": riga_rmse < 0.2}, "oracle_success": min(riga_rmse, fpfh_rmse) < 0.2,
            "fpfh_kept": chosen, "candidates": {"riga": riga_rmse, "fpfh": fpfh_rmse}, "choice": choice}


def test_the_old_rule_is_recomputed_and_the_ship_rule_pooled(tmp_path, capsys):
    m = _mod()
    more = {"riga_on_riga": 4, "riga_on_fpfh": 12, "fpfh_on_riga": 2, "fpfh_on_fpfh": 15}  # FPFH: 17 > 16
    fewer = {**more, "fpfh_on_fpfh": 10}
    pairs = [
        # the normals veto a wrong FPFH pose the old rule kept: new registers, old does not
        _row("a", "3DLoMatch", True, 0.05, 2.0, more, {"riga": 0.19, "fpfh": 0.0}),
        # both rules keep a right FPFH pose
        _row("b", "3DLoMatch", True, 1.5, 0.06, more, {"riga": 0.1, "fpfh": 0.2}, chosen=True),
        # the poses agree (no normal fitness recorded): both keep RIGA's even with more FPFH inliers
        _row("c", "3DMatch", True, 0.04, 0.045, more),
        # fewer FPFH inliers: RIGA's pose under both rules
        _row("d", "3DMatch", False, 1.0, 0.05, fewer, {"riga": 0.1, "fpfh": 0.3}),
        {"method": "riga-sc2", "pair": "e", "benchmark": "3DMatch", "variant": "rotated", "success": True, "ir": 0.2,
         "own": {"success": True}, "oracle_success": True, "fpfh_kept": False, "candidates": {},
         "choice": {"estimated": False}},
        {"method": "fpfh-sc2", "pair": "a", "benchmark": "3DLoMatch", "variant": "rotated", "success": True},
    ]
    run = tmp_path / "after-seed7"
    run.mkdir()
    (run / "real-scans.json").write_text(json.dumps({"seed": 7, "pairs": pairs}))
    recs = {r["pair"]: r for r in m.pair_records(run, "rotated")}
    assert (recs["a"]["old_kept"], recs["a"]["old"], recs["a"]["new"]) == (True, False, True)
    assert recs["b"]["old_kept"] and recs["b"]["old"] and recs["b"]["new_kept"]
    assert not recs["c"]["old_kept"] and recs["c"]["old"]
    assert not recs["d"]["old_kept"] and not recs["d"]["old"] and recs["d"]["oracle"]
    assert recs["e"]["old"] and recs["a"]["fpfh_sc2"] and recs["b"]["fpfh_sc2"] is None
    text, pooled = m.table(list(recs.values()))
    assert pooled["3DLoMatch"]["old"] == 1 and pooled["3DLoMatch"]["new"] == 2 and pooled["3DMatch"]["old"] == 2
    assert m.main([str(run)]) == 0
    out = capsys.readouterr().out
    assert "Pairs where the two rules end differently: 1" in out and "passes (NOT the planned seeds" in out
