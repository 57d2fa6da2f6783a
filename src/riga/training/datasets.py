"""The training and validation sets a :class:`DataConfig` names, and the source rotation
that augments each step.
"""

from __future__ import annotations

import math
import sys
from dataclasses import replace as dc_replace
from typing import Any

import numpy as np
import torch

from riga.errors import InputError, RigaError
from riga.config import RigaConfig
from riga.model.frame import Frame, prepare_frame
from riga.training.config import DataConfig, TrainRunConfig


# ============================================================================ data sets


class _Subset:
    def __init__(self, base, n: int | None):
        self.base = base
        self.n = len(base) if n is None else min(int(n), len(base))

    def __len__(self) -> int:
        return self.n

    def __getitem__(self, i: int):
        if not 0 <= int(i) < self.n:
            raise IndexError(i)
        return self.base[int(i)]

    def set_epoch(self, epoch: int) -> None:
        if hasattr(self.base, "set_epoch"):
            self.base.set_epoch(epoch)

    def __getattr__(self, name):  # deterministic / other flags of the base set
        if name in ("base", "n"):
            raise AttributeError(name)
        return getattr(self.base, name)


def _lazy(module: str, name: str, kind: str):
    import importlib

    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as e:
        raise InputError(f"data kind {kind!r} needs {module}.{name}, which is not available in this "
                         f"installation ({e})") from e


def build_datasets(data: DataConfig) -> tuple[Any, Any]:
    """(train set, validation set) for a :class:`DataConfig`; lazily imports the loaders."""
    opts = dict(data.options or {})
    vopts = dict(data.val_options if data.val_options is not None else opts)
    kind = data.kind
    if kind in ("synthetic-indoor", "synthetic-object"):
        SyntheticPairs = _lazy("riga.data.synthetic", "SyntheticPairs", kind)
        k = kind.split("-", 1)[1]
        vseed = data.validation_seed
        train = SyntheticPairs(kind=k, n=200 if data.train_pairs is None else int(data.train_pairs), seed=data.seed,
                               **opts)
        val = SyntheticPairs(kind=k, n=int(data.val_pairs or 0), seed=vseed, **vopts)
        return train, val
    if kind == "synthetic-shapes":  # procedural shapes and mesh files under the ModelNet protocol
        ShapePairs = _lazy("riga.data.synthetic.shape_pairs", "ShapePairs", kind)
        train = ShapePairs(n=200 if data.train_pairs is None else int(data.train_pairs), seed=data.seed,
                           root=data.root, **opts)
        return train, ShapePairs(n=int(data.val_pairs or 0), seed=data.validation_seed, root=data.root, **vopts)
    if kind == "real-crops":
        Pairs = _lazy("riga.data.real_crops", "RealCropPairs", kind)
        from riga.data.real_crops import VALIDATION_VIEWS

        if data.val_options is None:  # validation on views training never reads
            vopts = {**opts, "views": list(VALIDATION_VIEWS)}
        vseed = data.validation_seed
        train = Pairs(root=data.root, n=200 if data.train_pairs is None else int(data.train_pairs), seed=data.seed,
                      **opts)
        return train, Pairs(root=data.root, n=int(data.val_pairs or 0), seed=vseed, **vopts)
    if kind == "real-views":
        Pairs = _lazy("riga.data.real_views", "RealViewPairs", kind)
        train = Pairs(root=data.root, n=200 if data.train_pairs is None else int(data.train_pairs), seed=data.seed,
                      **opts)
        return train, Pairs(root=data.root, n=int(data.val_pairs or 0), seed=data.validation_seed, **vopts)
    if ":" in kind:  # a data set class of your own, "package.module:ClassName" (importable)
        module, _, name = kind.partition(":")
        Pairs = _lazy(module, name, kind)
        train = Pairs(root=data.root, n=200 if data.train_pairs is None else int(data.train_pairs), seed=data.seed,
                      **opts)
        return train, Pairs(root=data.root, n=int(data.val_pairs or 0), seed=data.validation_seed, **vopts)
    if kind == "posed-fragments":
        Pairs = _lazy("riga.data.posed_fragments", "PosedFragmentPairs", kind)
        vopts = {"split": "val", **vopts}  # validation on the held-out end of the walk unless told
        train = Pairs(root=data.root, n=200 if data.train_pairs is None else int(data.train_pairs), seed=data.seed,
                      **{"split": "train", **opts})
        return train, Pairs(root=data.root, n=int(data.val_pairs or 0), seed=data.validation_seed, **vopts)
    if kind == "mixed":
        MixedPairs = _lazy("riga.data.real_crops", "MixedPairs", kind)
        parts = mixed_parts(data)
        built = [build_datasets(p) for p, _ in parts]
        shares = [w for _, w in parts]
        vseed = data.validation_seed
        train = MixedPairs([b[0] for b in built], shares, len(built[0][0]), data.seed)
        val = MixedPairs([b[1] for b in built], shares, int(data.val_pairs or 0), vseed)
        return train, val
    if data.root is None:
        raise InputError(f"data kind {kind!r} needs data.root")
    if kind == "modelnet":
        ModelNet40Pairs = _lazy("riga.data.modelnet", "ModelNet40Pairs", kind)
        Protocol = _lazy("riga.data.modelnet", "ModelNetProtocol", kind)

        def make(split, o):
            o = dict(o)
            proto = o.pop("protocol", None)
            return ModelNet40Pairs(data.root, split=split, protocol=Protocol(**proto) if proto else None, **o)

        return _Subset(make("train", opts), data.train_pairs), _Subset(make("test", vopts), data.val_pairs)
    if kind == "3dmatch":
        Pairs = _lazy("riga.data.threedmatch", "ThreeDMatchPairs", kind)
        return (_Subset(Pairs(data.root, **opts), data.train_pairs),
                _Subset(Pairs(data.root, **vopts), data.val_pairs))
    if kind == "kitti":
        Pairs = _lazy("riga.data.kitti", "KittiPairs", kind)
        o = {"split": "train", **opts}
        v = {"split": "val", **vopts}
        return _Subset(Pairs(data.root, **o), data.train_pairs), _Subset(Pairs(data.root, **v), data.val_pairs)
    raise InputError(f"unknown data kind {kind!r}")


def held_out_sets(data: DataConfig, n: int, val_overlap: tuple[float, float] | None = None) -> tuple[Any, Any]:
    """(train set, validation set) of ``data`` with at least ``n`` validation pairs, drawn in
    the overlap range ``val_overlap`` when given (``data`` is updated to say so, so pools key
    them right). For the measuring scripts (``experiments/tools/node_hit_rate.py`` and its siblings)."""
    if val_overlap is not None:
        data.with_val_overlap(val_overlap)
    data.val_pairs = max(int(data.val_pairs or 0), int(n))
    train_set, val_set = build_datasets(data)
    if val_set is None or len(val_set) < n:
        raise InputError(f"the config has fewer than {n} validation pairs")
    return train_set, val_set


def add_held_out_arguments(parser, pairs: int = 30) -> None:
    """The arguments of a measuring script over held-out pairs (an ``argparse`` parser): the
    training config and weights, ``--pairs`` (default ``pairs``), ``--first`` and
    ``--val-overlap LO HI`` (for :func:`held_out_sets` and :func:`held_out_pairs`)."""
    parser.add_argument("config", help="training YAML whose data: section gives the validation pairs")
    parser.add_argument("weights", help="a .safetensors file, or 'default'")
    parser.add_argument("--pairs", type=int, default=pairs)
    parser.add_argument("--first", type=int, default=0)
    parser.add_argument("--val-overlap", type=float, nargs=2, default=None, metavar=("LO", "HI"),
                        help="draw the validation pairs in this overlap range")


def held_out_pairs(val_set, first: int, count: int, skipped=None):
    """(i, pair) for pairs ``first`` … ``first + count − 1`` of ``val_set``; a pair its generator
    cannot make (a RigaError) is skipped, as training skips it, and ``skipped(i, error)`` is told
    (default: one line on stderr). For the measuring scripts."""
    for i in range(first, first + count):
        try:
            pair = val_set[i]
        except RigaError as e:
            if skipped is None:
                print(f"pair {i} skipped: {e}", file=sys.stderr, flush=True)
            else:
                skipped(i, e)
            continue
        yield i, pair


def mixed_parts(data: DataConfig) -> list[tuple[DataConfig, float]]:
    """(part DataConfig, share) of a ``mixed`` data config. Its ``options.parts`` is a list of
    ``{kind, share, root?, options?, val_options?}``; every part gets the mixed set's sizes and
    seeds, so a part is exactly the data set its own config would name (and shares its pool)."""
    parts = (data.options or {}).get("parts")
    other = sorted(set(data.options or {}) - {"parts"})
    if other:
        raise InputError(f"data kind 'mixed' takes only options.parts (each part has its own options), "
                         f"got options.{', options.'.join(other)}")
    if not isinstance(parts, list) or not parts:
        raise InputError("data kind 'mixed' needs options.parts: a list of {kind, share, options}")
    out = []
    for k, spec in enumerate(parts):
        if not isinstance(spec, dict) or "kind" not in spec or spec.get("kind") == "mixed":
            raise InputError(f"data.options.parts[{k}] must be a mapping with a kind other than 'mixed'")
        unknown = set(spec) - {"kind", "share", "root", "options", "val_options"}
        if unknown:
            raise InputError(f"data.options.parts[{k}]: unknown keys {', '.join(sorted(unknown))}")
        sub = DataConfig(kind=spec["kind"], root=spec.get("root"), train_pairs=data.train_pairs,
                         val_pairs=data.val_pairs, seed=data.seed, val_seed=data.val_seed,
                         options=dict(spec.get("options") or {}), val_options=spec.get("val_options"))
        out.append((sub, float(spec.get("share", 1.0))))
    return out


# ============================================================================ augmentation


def rotate_frame(frame: Frame, R: np.ndarray) -> Frame:
    """The frame with points and normals rotated by R about the origin.

    Every other field (nodes, groups, interpolation distances) depends only on distances
    and row indices, so it is unchanged -- the frame of a rotated copy of the cloud.
    """
    Rt = torch.as_tensor(np.asarray(R).T, dtype=torch.float64)
    pts = (frame.points.double() @ Rt).to(frame.points.dtype)
    nrm = (frame.normals.double() @ Rt).to(frame.normals.dtype)
    return dc_replace(frame, points=pts, normals=nrm)


class RotateSource:
    """Default augmentation hook: rotate the source frame by Euler angles in [0, max_deg).

    Hook signature: ``hook(src_frame, tgt_frame, T, rng) -> (src_frame, tgt_frame, T)``
    with T the (4, 4) source-to-target ground truth of the returned frames.
    """

    def __init__(self, max_deg: float = 360.0):
        self.max_deg = float(max_deg)

    def __call__(self, src: Frame, tgt: Frame, T: np.ndarray, rng: np.random.Generator):
        from riga.data.augment import random_euler_rotation

        R, _ = random_euler_rotation(rng, math.radians(self.max_deg))
        A = np.eye(4)
        A[:3, :3] = R
        return rotate_frame(src, R), tgt, T @ np.linalg.inv(A)


def training_order(seed: int, n: int, epoch: int) -> np.ndarray:
    """(n,) the order in which the trainer visits the pairs in ``epoch`` (before sharding)."""
    return np.random.default_rng([int(seed), int(epoch), 0xE90C]).permutation(n)


def prepare_training_pair(pair, index: int, config: RigaConfig, run: TrainRunConfig) -> tuple[Frame, Frame, np.ndarray]:
    """(source frame, target frame, T) of one data-set pair, float64 (what the pool stores)."""
    seed = int(config.training.seed)
    src, tgt = (prepare_frame(cloud, config, f"{pair.name or index} {name}", run.use_file_normals, seed).frame
                for cloud, name in ((pair.source, "source"), (pair.target, "target")))
    return src, tgt, np.asarray(pair.transform, dtype=np.float64)
