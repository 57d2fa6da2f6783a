"""Training checkpoints on disk: one folder per optimizer step, written whole or not at all.

Layout::

    checkpoints/step-000123/model.safetensors   the weights (config in the metadata)
    checkpoints/step-000123/state.pt            optimizer, scheduler, counters, RNG states
    checkpoints/latest.txt                      name of the newest checkpoint

``state.pt`` holds only tensors, numbers, strings, lists and dicts, so
``torch.load(weights_only=True)`` reads it: NumPy generators travel as text, the global
torch / NumPy / Python RNG states as tensors.
"""

from __future__ import annotations

import json
import os
import random
import shutil
from pathlib import Path

import numpy as np
import torch

from riga.errors import InputError
from riga.model.weights import save_weights

STATE_FORMAT = "riga-train-state-1"


# ============================================================================ folders


def checkpoint_name(step: int) -> str:
    return f"step-{int(step):06d}"


def write_checkpoint(checkpoints: Path, step: int, model: torch.nn.Module, config, state: dict,
                     meta: dict, keep: int = 0) -> Path:
    """Write ``checkpoints/step-XXXXXX/{model.safetensors,state.pt}`` and point ``latest.txt``
    at it; keep the newest ``keep`` checkpoints (0: all).

    The folder is written under a temporary name and renamed, so a run killed mid-write
    leaves the previous checkpoint as the newest complete one.
    """
    d = checkpoints / checkpoint_name(step)
    tmp = checkpoints / f".tmp-{d.name}"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True)
    save_weights(model, tmp / "model.safetensors", config, meta)
    torch.save(state, tmp / "state.pt")
    if d.exists():
        shutil.rmtree(d)
    os.replace(tmp, d)
    (checkpoints / "latest.tmp").write_text(d.name + "\n")
    os.replace(checkpoints / "latest.tmp", checkpoints / "latest.txt")
    if keep > 0:
        old = sorted(p for p in checkpoints.glob("step-*") if p.is_dir())
        for p in old[:-keep]:
            if p != d:
                shutil.rmtree(p, ignore_errors=True)
    return d


def latest_checkpoint(checkpoints: Path) -> Path | None:
    """The folder ``latest.txt`` names, else the newest ``step-*`` with a ``state.pt``."""
    latest = checkpoints / "latest.txt"
    cands = [checkpoints / latest.read_text().strip()] if latest.is_file() else []
    cands += sorted(checkpoints.glob("step-*"), reverse=True)
    return next((c for c in cands if (c / "state.pt").is_file()), None)


def find_checkpoint(checkpoints: Path, path: str | Path | None = None) -> Path:
    """The checkpoint folder to resume from: ``path`` (a folder, or a file in one), else the
    newest in ``checkpoints``. InputError when there is none or it lacks one of its files."""
    if path is None:
        d = latest_checkpoint(checkpoints)
        if d is None:
            raise InputError(f"no checkpoint to resume from in {checkpoints}")
    else:
        d = Path(path)
        if d.is_file():
            d = d.parent
    if not (d / "state.pt").is_file() or not (d / "model.safetensors").is_file():
        raise InputError(f"{d} is not a checkpoint folder (model.safetensors + state.pt)")
    return d


def load_state(path: Path) -> dict:
    """``torch.load(weights_only=True)`` of a training state; InputError if it is corrupt."""
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # truncated zip, bad pickle: torch raises several types
        raise InputError(f"cannot resume from {path}: the file is corrupt or truncated "
                         f"({type(exc).__name__})") from None
    if not isinstance(state, dict) or state.get("format") != STATE_FORMAT:
        raise InputError(f"{path} is not a riga training state")
    return state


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
