"""A training YAML, typed: the method's :class:`~riga.config.RigaConfig` (loss included, in
``training:``), plus ``data:`` (:class:`DataConfig`) and ``run:`` (:class:`TrainRunConfig`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import yaml

from riga.errors import InputError
from riga.config import RigaConfig, build_dataclass, deep_merge, preset_dict, read_config_yaml


LOSS_KEYS = ("node_pair_weighting", "circle_overlap_weighting", "circle_normalize", "fine_reduction", "coarse_loss",
             "coarse_temperature", "coarse_global_weight")
DATA_KINDS = ("synthetic-indoor", "synthetic-object", "synthetic-shapes", "real-crops", "real-views", "posed-fragments", "mixed", "modelnet", "3dmatch", "kitti")


# ============================================================================ configuration


@dataclass
class DataConfig:
    """The ``data:`` section of a training YAML.

    kind: synthetic-indoor | synthetic-object | synthetic-shapes | real-crops | real-views | posed-fragments | mixed |
        modelnet | 3dmatch | kitti, or "package.module:ClassName", a data set class of your own
        (called as ``ClassName(root=, n=, seed=, **options)``; pairs are RegistrationPair).
        real-crops: two crops of one real view of ``train-real/`` (riga.data.real_crops;
        validation on views training never reads); real-views: two different real views of
        ``train-real/`` under self-made labels, cut to a drawn overlap (riga.data.real_views;
        validation: other cuts of the same labelled pairs); posed-fragments: fragments fused from a posed
        depth sequence (riga.data.posed_fragments; default the HoloLens office walk of
        train-real, its last fifth held out for validation); mixed: ``options.parts`` is a list of
        ``{kind, share, options}``, pair i drawn from one part by the shares; synthetic-shapes:
        procedural shapes of many families and mesh files (``options.meshes``, relative to
        ``root``, default the data root) under the ModelNet protocol (riga.data.synthetic.shape_pairs).
    root: data folder (modelnet, 3dmatch, kitti; real-crops, real-views: default $RIGA_DATA/train-real).
    train_pairs / val_pairs: use the first this many pairs (None: all; synthetic: required
        size of the generated sets).
    seed: seed of the synthetic training pairs (validation uses ``val_seed``, default
        seed + 1, so the two sets differ).
    options / val_options: keyword arguments for the data-set constructor (val_options
        default to options). For 3dmatch put ``metadata:`` (a train / val pickle) in each.
    """

    kind: str = "synthetic-indoor"
    root: str | None = None
    train_pairs: int | None = 200
    val_pairs: int | None = 16
    seed: int = 0
    val_seed: int | None = None
    options: dict = field(default_factory=dict)
    val_options: dict | None = None

    @property
    def validation_seed(self) -> int:
        """The seed of the validation pairs: ``val_seed``, else ``seed + 1``."""
        return self.seed + 1 if self.val_seed is None else int(self.val_seed)

    def with_val_overlap(self, overlap: tuple[float, float]) -> "DataConfig":
        """Draw the validation pairs in the overlap range (lo, hi) instead (e.g. 3DLoMatch's 0.1-0.3)."""
        vopts = dict(self.val_options if self.val_options is not None else self.options or {})
        vopts["overlap_range"] = [float(x) for x in overlap]
        self.val_options = vopts
        return self


@dataclass
class TrainRunConfig:
    """The ``run:`` section of a training YAML: everything that is not the method's config.

    out_dir: output folder. checkpoint_every: optimizer steps between checkpoints (0: only
    at epoch ends and on exit); keep_checkpoints: newest kept (0: all). val_every: epochs
    between validations (0: never). max_steps: stop after this many optimizer steps;
    max_minutes: after this many minutes of training wall time (both: whichever comes first).
    num_workers: threads preparing the next batch's frames ahead of time (0: inline).
    augment_rotation / rotation_max_deg: random rotation of the source frame per step
    (Euler angles in [0, max) as 3DMatch training; the network is invariant, but the xyz
    ablations are not). cache_frames: keep prepared frames (None: when the data set is
    deterministic, i.e. has no ``set_epoch``). rr_threshold: RR success if the RMSE over
    the source points is below it (0.2 m for scans; in the data's units, so scale it for
    objects in the unit sphere); ir_threshold: inlier distance of IR (0.1 m);
    fmr_threshold: IR above which a pair
    counts for FMR (0.05). val_estimator: ransac | lgr | svd (None: the config's).
    grad_clip: max gradient norm (None: no clipping, as the paper). device: auto|cpu|cuda.
    dtype: float32 | float64. use_file_normals: take normals from the data set.
    """

    out_dir: str = "runs/riga"
    checkpoint_every: int = 500
    keep_checkpoints: int = 3
    val_every: int = 1
    max_steps: int | None = None
    max_minutes: float | None = None  # stop after this much wall time of fit() (a time-boxed run)
    num_workers: int = 0
    augment_rotation: bool = True
    rotation_max_deg: float = 360.0
    cache_frames: bool | None = None
    rr_threshold: float = 0.2
    ir_threshold: float = 0.1
    fmr_threshold: float = 0.05
    val_estimator: str | None = None
    val_loss: bool = True
    grad_clip: float | None = None
    device: str = "auto"
    dtype: str = "float32"
    use_file_normals: bool = False
    quiet: bool = False
    # persistent on-disk pool of prepared pairs (riga.training.pool), shared by runs on the
    # same data and filled ahead by `python -m riga.training.pool`; None: no pool
    pool_dir: str | None = None


@dataclass
class TrainSetup:
    """A parsed training YAML."""

    config: RigaConfig
    data: DataConfig
    run: TrainRunConfig

    def to_dict(self) -> dict:
        return {**self.config.to_dict(), "data": asdict(self.data), "run": asdict(self.run)}


def read_train_yaml(path: str | Path) -> dict:
    """The raw mapping of a training YAML, ``extends:`` resolved
    (:func:`~riga.config.read_config_yaml`)."""
    return read_config_yaml(path, "training config")


def load_train_config(path: str | Path, overrides: Sequence[str] = ()) -> TrainSetup:
    """Read a training YAML: RigaConfig sections (optionally on a ``base:`` preset), plus
    ``data:`` (:class:`DataConfig`) and ``run:`` (:class:`TrainRunConfig`); ``extends:`` builds
    on another training YAML (:func:`read_train_yaml`); ``overrides``: ``section.key=value``
    items applied last (:func:`set_option`)."""
    p = Path(path)
    raw = read_train_yaml(p)
    for item in overrides:
        set_option(raw, item)
    from riga.training.checks import check_raw_yaml

    check_raw_yaml(raw, p)
    return setup_from_dict(raw)


def setup_from_dict(raw: dict) -> TrainSetup:
    raw = dict(raw)
    data = build_dataclass(DataConfig, raw.pop("data", None) or {}, "data")
    run_raw = raw.pop("run", None) or {}
    moved = sorted(set(run_raw) & set(LOSS_KEYS)) if isinstance(run_raw, dict) else []
    if moved:
        raise InputError(f"run: {', '.join(moved)} belong to the training: section now (the loss is part of "
                         "the method's config, stored with the weights)")
    run = build_dataclass(TrainRunConfig, run_raw, "run")
    base = raw.pop("base", None)
    cfg_dict = deep_merge(preset_dict(base), raw) if base else raw
    cfg = RigaConfig.from_dict(cfg_dict).validate()
    if data.kind not in DATA_KINDS and ":" not in str(data.kind):
        raise InputError(f"data.kind must be one of {', '.join(DATA_KINDS)} or package.module:ClassName, "
                         f"got {data.kind!r}")
    return TrainSetup(cfg, data, run)


def set_option(raw: dict, item: str) -> dict:
    """Apply one ``section.key=value`` override (value parsed as YAML) to a raw training YAML dict."""
    key, _, value = item.partition("=")
    if not key or not value:
        raise InputError(f"an override needs section.key=value, got {item!r}")
    *path, last = key.split(".")
    d = raw
    for part in path:
        d = d.setdefault(part, {})
    d[last] = yaml.safe_load(value)
    return raw
