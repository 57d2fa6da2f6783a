"""Random-generator state for checkpoints: NumPy generators as text, the global torch /
NumPy / Python states as tensors (``torch.load(weights_only=True)`` can read them).
"""

from __future__ import annotations

import json
import random

import numpy as np
import torch


# ============================================================================ state (de)serialisation


def global_rng_state() -> dict:
    np_key, np_keys, np_pos, np_has_gauss, np_gauss = np.random.get_state()
    py_version, py_internal, py_gauss = random.getstate()
    out = {
        "torch": torch.get_rng_state(),
        "numpy": {"key": str(np_key), "keys": torch.as_tensor(np.asarray(np_keys, dtype=np.int64)),
                  "pos": int(np_pos), "has_gauss": int(np_has_gauss), "cached_gaussian": float(np_gauss)},
        "python": {"version": int(py_version), "internal": torch.as_tensor(list(py_internal), dtype=torch.int64),
                   "gauss_next": py_gauss},
    }
    if torch.cuda.is_available() and torch.cuda.is_initialized():
        out["cuda"] = torch.cuda.get_rng_state_all()
    return out


def set_global_rng_state(s: dict) -> None:
    torch.set_rng_state(s["torch"])
    n = s["numpy"]
    np.random.set_state((n["key"], n["keys"].numpy().astype(np.uint32), n["pos"], n["has_gauss"],
                         n["cached_gaussian"]))
    p = s["python"]
    random.setstate((p["version"], tuple(int(x) for x in p["internal"].tolist()), p["gauss_next"]))
    if "cuda" in s and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(s["cuda"])


def generator_state(rng: np.random.Generator) -> str:
    """A NumPy Generator's state as a JSON string (its big integers survive exactly)."""
    return json.dumps(rng.bit_generator.state)


def generator_from_state(state: str) -> np.random.Generator:
    st = json.loads(state)
    bg = getattr(np.random, st["bit_generator"])()
    bg.state = st
    return np.random.Generator(bg)
