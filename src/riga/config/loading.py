"""Reading configs: YAML files with one inheritance key, presets, typed dataclasses from mappings.

A YAML config names what it builds on with ``base:`` — a preset name (``indoor``) or the path of
another YAML file, relative to it (``base: common.yaml``) — and overrides it section by section:
nested mappings merge, everything else (lists included) replaces. Presets live in
``riga/configs/<name>.yaml`` and build on one another the same way.

Older spellings of a few options (flattened estimator options such as ``sc2_seeds``, the policies
that lived under ``matching:``) are moved to their place by :func:`upgrade_legacy_keys`, so weights
files and configs written before still load; the dataclasses declare each option once.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from dataclasses import fields
from pathlib import Path
from typing import Any, get_args, get_origin, get_type_hints

import yaml

from riga.errors import InputError

PRESET_DIR = Path(__file__).resolve().parents[1] / "configs"
MAX_BASE_CHAIN = 32  # bases followed before a chain is refused (a loop is refused earlier)


def available_presets() -> list[str]:
    return sorted(p.stem for p in PRESET_DIR.glob("*.yaml"))


def is_yaml_path(value) -> bool:
    """Whether a ``base:`` value (or a ``--preset`` argument) names a file rather than a preset."""
    return isinstance(value, Path) or (isinstance(value, str) and (value.endswith((".yaml", ".yml")) or "/" in value))


def _load_mapping(p: Path, what: str) -> dict[str, Any]:
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{what} {p} is not UTF-8 text") from None
    except OSError as e:
        raise InputError(f"{what} {p} cannot be read ({e.strerror or e.__class__.__name__})") from None
    try:
        data = yaml.safe_load(text) or {}
    except RecursionError:
        raise InputError(f"{what} {p} is nested too deeply") from None
    except yaml.YAMLError as e:
        first = str(e).splitlines()[0] if str(e) else e.__class__.__name__
        raise InputError(f"{what} {p} is not valid YAML: {first}") from None
    if not isinstance(data, dict):
        raise InputError(f"{what} {p} must hold a mapping")
    if "extends" in data:
        raise InputError(f"{what} {p}: 'extends:' is now 'base:' (a preset name or a YAML path)")
    return upgrade_legacy_keys(data)  # per file, before merging, so a file's old spelling overrides its base


def read_config_yaml(path: str | Path, what: str = "config file") -> dict[str, Any]:
    """The mapping of a YAML config with its ``base:`` chain resolved (presets included), and
    without the ``base`` key. ``weights:`` is kept as the file names it (nearest file first)."""
    return _resolve(Path(path), what, ())


def _resolve(p: Path, what: str, chain: tuple[Path, ...]) -> dict[str, Any]:
    if not p.is_file():
        if chain:
            raise InputError(f"{what} {chain[-1]} has base {p}, which does not exist")
        raise InputError(f"{what} not found: {p}")
    if p.resolve() in chain:
        loop = " -> ".join(str(c) for c in (*chain, p.resolve()))
        raise InputError(f"{what}s build on each other in a loop: {loop}")
    if len(chain) >= MAX_BASE_CHAIN:
        raise InputError(f"{what} {p}: more than {MAX_BASE_CHAIN} bases in a chain")
    data = _load_mapping(p, what)
    base = data.pop("base", None)
    if base is None:
        return data
    if not isinstance(base, str) or not base:
        raise InputError(f"{what} {p}: base must be a preset name or the path of another YAML file, got {base!r}")
    if is_yaml_path(base):
        parent = _resolve(p.parent / base, what, (*chain, p.resolve()))
        if "weights" in parent and "weights" in data:
            parent = {k: v for k, v in parent.items() if k != "weights"}
        elif "weights" in parent:  # a parent's weights: path is relative to the parent's folder
            parent["weights"] = _relative_weights(parent["weights"], (p.parent / base).parent)
        return deep_merge(parent, data)
    return deep_merge(preset_dict(base), data)


def _relative_weights(value, parent_dir: Path):
    if not isinstance(value, str) or ("/" not in value and not value.endswith((".safetensors", ".st"))):
        return value  # a shipped file's name, or something the weights lookup refuses
    return str((parent_dir / value).resolve())


def preset_dict(name: str, _seen: tuple[str, ...] = ()) -> dict[str, Any]:
    """The resolved mapping of a shipped preset (its ``base`` chain merged), without ``base``."""
    p = PRESET_DIR / f"{name}.yaml"
    if not isinstance(name, str) or not name.replace("-", "").replace("_", "").isalnum() or not p.is_file():
        raise InputError(f"unknown preset {name!r}; available: {', '.join(available_presets())}")
    if name in _seen:
        raise InputError(f"presets build on each other in a loop: {' -> '.join((*_seen, name))}")
    data = _load_mapping(p, "preset")
    base = data.pop("base", None)
    return deep_merge(preset_dict(base, (*_seen, name)), data) if base else data


def yaml_base_presets(path: str | Path) -> list[str]:
    """The presets a YAML config builds on, nearest first (through any YAML bases, then each
    preset's own ``base``); empty when it reaches none."""
    chain: list[str] = []
    p, seen = Path(path), set()
    base = None
    while p is not None and p.resolve() not in seen and len(seen) < MAX_BASE_CHAIN:
        seen.add(p.resolve())
        base = _load_mapping(p, "config file").get("base") if p.is_file() else None
        p = p.parent / base if is_yaml_path(base) else None
    while isinstance(base, str) and base and base not in chain and (PRESET_DIR / f"{base}.yaml").is_file():
        chain.append(base)
        base = _load_mapping(PRESET_DIR / f"{base}.yaml", "preset").get("base")
    return chain


def deep_merge(a: dict, b: dict) -> dict:
    out = dict(a)
    for k, v in (b or {}).items():
        out[k] = deep_merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


# ---------------------------------------------------------------------------- older spellings

# old (section, key) -> new dotted paths (an old key may feed two options it used to drive)
LEGACY_KEYS: dict[tuple[str, str], tuple[str, ...]] = {
    ("estimator", "ransac_iterations"): ("estimator.ransac.iterations",),
    ("estimator", "ransac_confidence"): ("estimator.ransac.confidence",),
    ("estimator", "ransac_n"): ("estimator.ransac.sample_size",),
    ("estimator", "ransac_edge_length"): ("estimator.ransac.edge_length",),
    ("estimator", "lgr_min_correspondences"): ("estimator.lgr.min_correspondences", "estimator.icp.min_correspondences"),
    ("estimator", "lgr_refine_iterations"): ("estimator.lgr.refine_iterations", "estimator.sc2.refine_iterations"),
    ("estimator", "lgr_inlier_threshold"): ("estimator.lgr.inlier_threshold",),
    ("estimator", "sc2_threshold"): ("estimator.sc2.threshold",),
    ("estimator", "sc2_seeds"): ("estimator.sc2.seeds",),
    ("estimator", "sc2_k1"): ("estimator.sc2.k1",),
    ("estimator", "sc2_k2"): ("estimator.sc2.k2",),
    ("estimator", "sc2_max_correspondences"): ("estimator.sc2.max_correspondences",),
    ("estimator", "sc2_distinct_groups"): ("estimator.sc2.distinct_groups",),
    ("estimator", "icp_threshold"): ("estimator.icp.threshold",),
    ("estimator", "icp_iterations"): ("estimator.icp.iterations",),
    ("estimator", "icp_coarse_points"): ("estimator.icp.coarse_points",),
    ("estimator", "icp_keep_support"): ("estimator.icp.keep_support",),
    ("estimator", "icp_scales"): ("estimator.icp.scales",),
    ("estimator", "icp_hypotheses"): ("estimator.icp.hypotheses",),
    ("estimator", "icp_hypothesis_points"): ("estimator.icp.hypothesis_points",),
    ("estimator", "restarts"): ("policies.restarts",),
    ("matching", "consensus_arbiter"): ("policies.arbiter",),
    ("matching", "fpfh_pose"): ("policies.second_pose.enabled",),
    ("matching", "fpfh_pose_below"): ("policies.second_pose.below",),
    ("matching", "fpfh_pose_icp_scales"): ("policies.second_pose.icp_scales",),
    ("matching", "fpfh_pose_points"): ("policies.second_pose.points",),
    ("matching", "fpfh_matches"): ("policies.fpfh_matches.count",),
    ("matching", "fpfh_fusion"): ("policies.fpfh_matches.fusion",),
    ("matching", "fpfh_points"): ("policies.fpfh_matches.points",),
}


def upgrade_legacy_keys(data: dict[str, Any]) -> dict[str, Any]:
    """A copy of a config mapping with older spellings moved to their options (``LEGACY_KEYS``;
    ``estimator.icp: true`` -> ``estimator.icp.enabled``). A new spelling given beside an old one wins."""
    out = copy.deepcopy(dict(data or {}))
    est = out.get("estimator")
    if isinstance(est, dict) and isinstance(est.get("icp"), bool):
        est["icp"] = {"enabled": est["icp"]}
    match = out.get("matching")
    if isinstance(match, dict) and isinstance(match.get("coarse_to_fine"), bool):  # false: FPFH matches alone
        fm = out.setdefault("policies", {}).setdefault("fpfh_matches", {})
        fm.setdefault("only", not match.pop("coarse_to_fine"))
    moved: list[tuple[str, Any]] = []
    for (section, key), targets in LEGACY_KEYS.items():
        sec = out.get(section)
        if isinstance(sec, dict) and key in sec:
            value = sec.pop(key)
            moved += [(t, value) for t in targets]
    for target, value in moved:
        *path, last = target.split(".")
        d = out
        for part in path:
            if not isinstance(d.get(part), dict):
                d[part] = {}
            d = d[part]
        d.setdefault(last, value)
    return out


# ---------------------------------------------------------------------------- typed dataclasses


def build_dataclass(cls, data: dict, where: str):
    """``cls`` from a mapping: unknown keys refused, every value coerced to its field's type."""
    if not isinstance(data, dict):
        raise InputError(f"{where} must be a mapping, got {type(data).__name__}")
    hints = get_type_hints(cls)
    known = {f.name for f in fields(cls)}
    unknown = set(data) - known
    if unknown:
        raise InputError(f"unknown {where} keys: {', '.join(sorted(map(str, unknown)))}")
    kwargs = {}
    for f in fields(cls):
        if f.name not in data:
            continue
        v, tp = data[f.name], hints[f.name]
        if dataclasses.is_dataclass(tp):
            kwargs[f.name] = build_dataclass(tp, v, f"{where}.{f.name}")
        else:
            kwargs[f.name] = _coerce(v, tp, f"{where}.{f.name}")
    return cls(**kwargs)


def _coerce(v, tp, where):
    origin = get_origin(tp)
    args = get_args(tp)
    if v is None:
        if type(None) in args:
            return None
        raise InputError(f"{where} must not be null")
    if type(None) in args:  # Optional[X]
        tp = next(a for a in args if a is not type(None))
        origin, args = get_origin(tp), get_args(tp)
    if origin is tuple:  # tuple[X, ...]: every element coerced to X
        if not isinstance(v, (list, tuple)):
            raise InputError(f"{where} must be a list")
        kind = float if args and args[0] is float else int
        if not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
                   and (kind is float or float(x).is_integer()) for x in v):
            raise InputError(f"{where} must be a list of {'numbers' if kind is float else 'integers'}, got {v!r}")
        return tuple(kind(x) for x in v)
    try:
        if tp is bool:
            if not isinstance(v, bool):
                raise TypeError
            return v
        if tp in (int, float):
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise TypeError
            if tp is float:
                return float(v)
            if not math.isfinite(v) or not float(v).is_integer():
                raise ValueError
            return int(v)
        if tp is str:
            if not isinstance(v, str):
                raise TypeError
            return v
    except (TypeError, ValueError, OverflowError) as e:
        raise InputError(f"{where} has the wrong type: {v!r}") from e
    return v


def plain_lists(x):
    """Tuples as lists, recursively (for YAML output)."""
    if isinstance(x, dict):
        return {k: plain_lists(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain_lists(v) for v in x]
    return x
