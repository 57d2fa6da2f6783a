"""Small test inputs shared by the model tests: the tiny training config and a bumpy sphere."""

from __future__ import annotations

from pathlib import Path

import numpy as np

TINY = Path(__file__).resolve().parents[1] / "tests" / "fixtures" / "train-tiny.yaml"


def tiny_config():
    """The RIGA config of ``tests/fixtures/train-tiny.yaml``."""
    from riga.training.config import load_train_config

    return load_train_config(TINY).config


def bumpy_sphere(n: int = 400, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) points on a bumpy sphere (a closed, curved surface) and their (n, 3) outward
    directions, used as normals."""
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    r = 1.0 + 0.15 * np.sin(3 * d[:, 0]) * np.cos(2 * d[:, 1])
    return d * r[:, None], d
