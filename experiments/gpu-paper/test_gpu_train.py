"""The prepared GPU run (gpu_train.py), dry-run on the CPU with the tests' tiny config."""

from __future__ import annotations

import pytest

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
TINY = HERE.parents[1] / "tests" / "fixtures" / "train-tiny.yaml"


@pytest.mark.slow
def test_gpu_script_dry_run_on_cpu(tmp_path):
    """gpu_train.py, the prepared GPU run: pool fill by worker processes, a time-boxed
    training, weights in --out. Run here on the CPU with the tiny config."""
    import yaml

    raw = yaml.safe_load(TINY.read_text())
    raw["data"].update(train_pairs=4, val_pairs=0)
    raw["run"].update(val_every=0, checkpoint_every=0)
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, str(HERE / "gpu_train.py"), "--config", str(cfg),
                        "--fill-minutes", "1", "--train-minutes", "0.05", "--out", str(out), "--device", "cpu",
                        "--workers", "2"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "pool: 4 of 4 training pairs" in r.stdout
    from riga.model.weights import read_weights

    state, meta = read_weights(out / "riga-final.safetensors")
    assert state and "riga_config" in meta
