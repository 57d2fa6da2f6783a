"""Safe weights I/O: safetensors only, never unpickling.

A weights file carries its configuration in the safetensors metadata (JSON), so a
file trained with one network size cannot silently be loaded into another.
"""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path

import torch

from riga.errors import InputError, WeightsError
from riga.config import RigaConfig, read_config_yaml

WEIGHTS_DIR = Path(__file__).resolve().parents[1] / "weights"


# Which shipped file a preset uses. "outdoor" is the indoor model at a 12x rescaled
# resolution (its YAML multiplies every length), so it shares the indoor weights.
SHIPPED_WEIGHTS = {"indoor": "riga-indoor", "outdoor": "riga-indoor", "object": "riga-object"}

# Network fields that define tensor shapes or what the tensors mean. The distance scales
# are input units, not architecture: a model may be run at a rescaled resolution.
ARCHITECTURE_KEYS = ("descriptor_dim", "pointnet_widths", "pointnet_norm", "pointnet_pool", "num_blocks", "num_heads",
                     "head_widths", "local_input", "global_input", "sequential_cross", "attention_centering",
                     "point_features", "point_widths", "ppf_encoding", "neighborhood_nodes", "overlap_head")


# Settings a model's tensors were trained to read, beside the architecture: how normals are
# oriented, how many points a vicinity holds, and the ratio of the two PPF distance scales (a
# uniform rescale, as outdoor = 12 x indoor, keeps it). Weights trained under other values load
# (the shapes fit) but describe nonsense, so they are refused.
# (and, for weights with Ψf, sampling.point_neighbors and the point/local distance-scale ratio)
MEANING_KEYS = (("sampling", "normal_orientation"), ("sampling", "vicinity_points"))

_CARD_SHA = re.compile(r"sha256 `([0-9a-f]{64})`")


def shipped_sha256(path: str | Path) -> str | None:
    """The sha256 on the card beside a shipped weights file, or None if ``path`` is not shipped."""
    p = Path(path).resolve()
    card = p.with_suffix(".md")
    if p.parent != WEIGHTS_DIR or not card.is_file():
        return None
    m = _CARD_SHA.search(card.read_text(encoding="utf-8"))
    return m.group(1) if m else None


def tensors_sha256(state: dict[str, torch.Tensor]) -> str:
    """sha256 over the tensors' names, dtypes, shapes and bytes, in name order."""
    h = hashlib.sha256()
    for k in sorted(state):
        t = state[k].detach().to("cpu").contiguous()
        h.update(f"{k}|{t.dtype}|{tuple(t.shape)}|".encode())
        h.update(t.reshape(-1).view(torch.uint8).numpy().tobytes() if t.numel() else b"")
    return h.hexdigest()


def shipped_weights(preset: str | None) -> Path | None:
    """The weights shipped for a preset (``riga/weights/riga-<name>.safetensors``), if any."""
    name = SHIPPED_WEIGHTS.get(preset or "")
    p = WEIGHTS_DIR / f"{name}.safetensors" if name else None
    return p if p is not None and p.is_file() else None


def file_sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def save_weights(model: torch.nn.Module, path: str | Path, config: RigaConfig, extra: dict | None = None) -> Path:
    from safetensors.torch import save_file

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = {"riga_config": json.dumps(config.to_dict()), "riga_preset": config.name}
    for k, v in (extra or {}).items():
        meta[k] = v if isinstance(v, str) else json.dumps(v)
    state = {k: v.detach().to("cpu").contiguous() for k, v in model.state_dict().items()}
    meta["riga_tensors_sha256"] = tensors_sha256(state)
    from riga.atomic import atomic_path

    with atomic_path(path) as tmp:
        save_file(state, str(tmp), metadata=meta)
    return path


def read_weights(path: str | Path) -> tuple[dict[str, torch.Tensor], dict[str, str]]:
    """(state dict, metadata) of a safetensors file; WeightsError for anything unreadable."""
    from safetensors import safe_open

    p = Path(path)
    if not p.is_file():
        raise WeightsError(f"weights file not found: {p}")
    if p.suffix not in (".safetensors", ".st"):
        raise WeightsError(f"weights must be a .safetensors file (pickled checkpoints are refused): {p}")
    expected = shipped_sha256(p)
    if expected is not None and file_sha256(p) != expected:
        raise WeightsError(f"shipped weights {p} are corrupt: their sha256 differs from the card's {expected[:12]}...; "
                           "reinstall riga")
    try:
        with safe_open(str(p), framework="pt") as f:
            meta = f.metadata() or {}
            state = {k: f.get_tensor(k) for k in f.keys()}
    except Exception as e:  # safetensors raises several types for corrupt files
        raise WeightsError(f"weights file {p} is corrupt or not safetensors: {str(e).splitlines()[0][:120] if str(e) else type(e).__name__}") from None
    stored = meta.get("riga_tensors_sha256")
    if stored is not None and tensors_sha256(state) != stored:
        raise WeightsError(f"weights file {p} is corrupt: its tensors differ from the checksum saved with them")
    return state, meta


def weights_config(path: str | Path) -> RigaConfig | None:
    _, meta = read_weights(path)
    if "riga_config" not in meta:
        return None
    return RigaConfig.from_dict(json.loads(meta["riga_config"]))


# Parts a checkpoint without them grows into (zero-initialised last layers), with the network
# settings that bring them in: Ψf, Ψn and the overlap head MLP_o.
GROWABLE_PARTS = {"point_net.": ("point_features", "point_widths"), "neighborhood_net.": ("neighborhood_nodes",),
                  "overlap_head.": ("overlap_head",)}


def load_weights(model: torch.nn.Module, path: str | Path, config: RigaConfig | None = None,
                 allow_new_blocks: bool = False) -> dict[str, str]:
    """Load ``path`` into ``model``; WeightsError when it does not fit.

    ``allow_new_blocks``: the model may have more parts than the file (training only): more
    attention blocks (a K = 0 checkpoint grown to K >= 1), and Ψf when the file has none
    (``network.point_features``), and Ψn when the file has none (``network.neighborhood_nodes``).
    Only tensors of the extra blocks (``context.blocks.<i>.``, i >= the file's K), of Ψf
    (``point_net.``) and of Ψn (``neighborhood_net.``) may be missing; they keep their
    initialisation, which (zero-initialised last layers) makes the grown model compute
    exactly what the file's model did.

    Returns the file's metadata.
    """
    state, meta = read_weights(path)
    grown: list[str] = []
    grown_keys: tuple[str, ...] = ()  # network settings the grown parts may change
    if allow_new_blocks:
        stored_blocks = {int(k.split(".")[2]) for k in state if k.startswith("context.blocks.")}
        first_new = max(stored_blocks) + 1 if stored_blocks else 0
        grown = [k for k in model.state_dict() if k.startswith("context.blocks.") and k not in state
                 and int(k.split(".")[2]) >= first_new]
        grown_keys = ("num_blocks", "attention_centering") if grown else ()
        for prefix, keys in GROWABLE_PARTS.items():  # a whole part the file lacks
            part = [k for k in model.state_dict() if k.startswith(prefix)]
            if part and not any(k.startswith(prefix) for k in state):
                grown, grown_keys = grown + part, grown_keys + keys
    if config is not None and "riga_config" in meta:
        stored = json.loads(meta["riga_config"]).get("network", {})
        mine = config.to_dict()["network"]
        keys = [k for k in ARCHITECTURE_KEYS if k not in grown_keys]
        diff = [k for k in keys if k in stored and k in mine and _norm(stored[k]) != _norm(mine[k])]
        if diff:
            details = ", ".join(f"{k}: file {stored[k]!r} vs config {mine[k]!r}" for k in diff[:4])
            fix = " ".join(f"network.{k}={_yaml_value(stored[k])}" for k in diff)
            raise WeightsError(f"weights {path} were trained with another network configuration ({details}); "
                               f"use a config whose network section matches the file (its weight card names "
                               f"one), or set {fix}")
        _check_meaning(json.loads(meta["riga_config"]), config.to_dict(), meta.get("riga_preset"), path)
    own = model.state_dict()
    missing = sorted(set(own) - set(state) - set(grown))
    unexpected = sorted(set(state) - set(own))
    shape = [k for k in own if k in state and tuple(own[k].shape) != tuple(state[k].shape)]
    if missing or unexpected or shape:
        parts = []
        if missing:
            parts.append(f"missing {len(missing)} tensors (e.g. {missing[0]})")
        if unexpected:
            parts.append(f"{len(unexpected)} unexpected tensors (e.g. {unexpected[0]})")
        if shape:
            k = shape[0]
            parts.append(f"shape mismatch for {k}: file {tuple(state[k].shape)} vs model {tuple(own[k].shape)}")
        raise WeightsError(f"weights {path} do not match the model configuration: " + "; ".join(parts))
    bad = [k for k, v in state.items() if v.is_floating_point() and not torch.isfinite(v).all()]
    if bad:
        raise WeightsError(f"weights {path} contain non-finite values (e.g. in {bad[0]})")
    model.load_state_dict({k: v.to(own[k].dtype) for k, v in state.items()}, strict=not grown)
    return meta


def _yaml_value(v) -> str:
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, (list, tuple)):
        return "[" + ",".join(_yaml_value(x) for x in v) + "]"
    return str(v)


def _norm(v):
    return list(v) if isinstance(v, (list, tuple)) else v


def parse_weights(value: str | Path | None) -> str | Path | None:
    """A user's weights setting (``--weights``) -> what :class:`~riga.Registrator` takes:
    ``default`` (or nothing) -> ``"default"``; ``none`` / ``untrained`` -> None; else the path."""
    if value is None or str(value) in ("", "default"):
        return "default"
    return None if str(value).lower() in ("none", "untrained") else value
def _check_meaning(stored: dict, mine: dict, preset: str | None, path) -> None:
    """WeightsError when the file was trained to read other inputs than ``mine`` gives it."""
    diff = []
    for sec, key in MEANING_KEYS:
        a, b = stored.get(sec, {}).get(key), mine.get(sec, {}).get(key)
        if a is not None and b is not None and a != b:
            diff.append(f"{key}: file {a!r} vs config {b!r}")
    sn, mn = stored.get("network", {}), mine.get("network", {})
    try:
        ra = sn["global_distance_scale"] / sn["local_distance_scale"]
        rb = mn["global_distance_scale"] / mn["local_distance_scale"]
        if abs(ra - rb) > 1e-6 * max(abs(ra), abs(rb)):
            diff.append(f"global/local distance scale: file {ra:g} vs config {rb:g}")
    except (KeyError, TypeError, ZeroDivisionError):
        pass
    if sn.get("point_features", "interpolated") != "interpolated" and "point_distance_scale" in mn:
        a, b = stored.get("sampling", {}).get("point_neighbors"), mine.get("sampling", {}).get("point_neighbors")
        if a != b:
            diff.append(f"point_neighbors: file {a!r} vs config {b!r}")
        ra = sn["point_distance_scale"] / sn["local_distance_scale"]
        rb = mn["point_distance_scale"] / mn["local_distance_scale"]
        if abs(ra - rb) > 1e-6 * max(abs(ra), abs(rb)):
            diff.append(f"point/local distance scale: file {ra:g} vs config {rb:g}")
    if diff:
        who = f" (preset {preset or stored.get('name')!r})" if (preset or stored.get("name")) else ""
        raise WeightsError(f"weights {path}{who} do not fit configuration {mine.get('name')!r}: "
                           + "; ".join(diff[:3]) + ": pass the preset they were trained for")


def yaml_weights(path: str | Path) -> Path | None:
    """The weights file a YAML config names with a top-level ``weights:`` key, or None.

    A bare name (no folder, no suffix: ``weights: riga-indoor-768``) is a file shipped in
    ``riga/weights/``; anything else is a path relative to the YAML file that names it
    (``base:`` chains pass the key on, relative to the file that names it). Refuses a name that is not a string
    or a file that does not exist, so a config never falls back to other weights silently."""
    data = read_config_yaml(path)
    name = data.get("weights")
    if name is None:
        return None
    if not isinstance(name, str) or not name.strip():
        raise InputError(f"config file {path}: weights must be a file name or path, got {name!r}")
    if "/" not in name and "\\" not in name and not name.endswith((".safetensors", ".st")):
        p = WEIGHTS_DIR / f"{name}.safetensors"
        what = f"shipped weights {name!r} ({p})"
    else:
        p = Path(path).parent / Path(name).expanduser()
        what = f"weights file {p}"
    if not p.is_file():
        raise InputError(f"config file {path} names {what}, which does not exist")
    return p
