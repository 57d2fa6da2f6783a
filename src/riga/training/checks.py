"""Checks of a training setup before any work: ``riga train`` refuses, in one line, what
would otherwise burn hours or gigabytes and then export untrained or corrupt weights."""

from __future__ import annotations

from pathlib import Path

from riga import validate
from riga.errors import InputError
from riga.training.checkpoint import find_checkpoint, load_state

# sections of a RigaConfig: a training YAML without ``base:`` must set the model itself
MODEL_SECTIONS = ("sampling", "network", "matching", "estimator", "training")


def check_raw_yaml(raw: dict, path) -> None:
    """An empty YAML (or one naming neither ``base:`` nor a model section) would train the
    paper's full sizes (13.7 GB for one step on this CPU): refuse it as ``--preset`` does."""
    if not raw:
        raise InputError(f"training config {path} is empty: give 'base: <preset>' (e.g. base: indoor) and the "
                         "sections to change")
    if "base" not in raw and not any(k in raw for k in ("sampling", "network")):
        raise InputError(f"training config {path} names no 'base:' preset and no sampling/network section: "
                         "it would train the paper's full-size model; add e.g. 'base: indoor'")


def check_setup(setup, resume=None) -> None:
    """Refuse settings that cannot train: raises InputError naming the setting."""
    t, d, r = setup.config.training, setup.data, setup.run
    validate.integer(t.epochs, "training.epochs", minimum=1)
    validate.integer(t.batch_size, "training.batch_size", minimum=1)
    validate.real(t.learning_rate, "training.learning_rate", minimum=0.0, strict=True)
    validate.real(t.lr_decay, "training.lr_decay", minimum=0.0, strict=True)
    validate.integer(t.lr_decay_every, "training.lr_decay_every", minimum=0)
    validate.integer(t.train_node_pairs, "training.train_node_pairs", minimum=1)
    validate.seed(t.seed, "training.seed")
    validate.seed(d.seed, "data.seed")
    if d.val_seed is not None:
        validate.seed(d.val_seed, "data.val_seed")
    if d.kind.startswith("synthetic"):
        validate.integer(d.train_pairs, "data.train_pairs", minimum=1)
    else:
        validate.integer(d.train_pairs, "data.train_pairs", minimum=1, allow_none=True)
    validate.integer(d.val_pairs, "data.val_pairs", minimum=0, allow_none=True)
    validate.integer(r.max_steps, "max_steps (--max-steps / run.max_steps)", minimum=1, allow_none=True)
    validate.real(r.max_minutes, "max_minutes (--max-minutes / run.max_minutes)", minimum=0.0, strict=True,
                  allow_none=True)
    validate.integer(r.num_workers, "run.num_workers", minimum=0)
    validate.integer(r.checkpoint_every, "run.checkpoint_every", minimum=0)
    validate.integer(r.keep_checkpoints, "run.keep_checkpoints", minimum=0)
    validate.integer(r.val_every, "run.val_every", minimum=0)
    if r.grad_clip is not None:
        validate.real(r.grad_clip, "run.grad_clip", minimum=0.0, strict=True)
    if r.dtype not in ("float32", "float64"):
        raise InputError(f"run.dtype must be float32 or float64, got {r.dtype!r}")
    if r.device != "auto":
        validate.torch_device(r.device, "device (--device / run.device)")
    validate.output_dir(r.out_dir, "output folder (--out / run.out_dir)")
    if resume:
        check_resume(Path(r.out_dir) / "checkpoints", None if resume is True else resume)


def check_resume(checkpoints: Path, path=None) -> None:
    """The checkpoint to resume from exists and its state.pt loads (a truncated one is refused)."""
    load_state(find_checkpoint(checkpoints, path) / "state.pt")
