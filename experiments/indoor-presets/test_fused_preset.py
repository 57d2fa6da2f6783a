"""experiments/indoor-presets/indoor-fused.yaml: FPFH fused with RIGA's descriptors, the FPFH matches alone."""

from __future__ import annotations

import pytest

import warnings
from pathlib import Path

import numpy as np

from riga.model.weights import shipped_weights
from riga.pipeline import Registrator


@pytest.mark.slow
def test_the_fused_preset_file_gets_the_shipped_weights_and_registers(moved_scan):
    src, tgt, T = moved_scan
    path = Path(__file__).resolve().parent / "indoor-fused.yaml"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no untrained fallback
        reg = Registrator(str(path))
    m = reg.config.policies.fpfh_matches
    assert (m.count, m.fusion, m.points, m.only) == (2500, 0.5, 10000, True)
    assert reg.weights_path == shipped_weights("indoor")
    res = reg.register(src, tgt)
    assert np.abs(res.transformation - T).max() < 0.01 and res.success
