"""Training loop of RIGA (paper Sec. 3.7, 4.1): Adam, per-epoch exponential decay, L = L_c + λ L_f.

One pair at a time through the network (clouds differ in size); a batch is the mean
loss of ``batch_size`` pairs, accumulated by one backward pass per pair. Ground truth
(node overlaps, node pairs, fine assignments) comes from :mod:`riga.model.targets`;
the network only ever receives the sampled node pairs.

Determinism: every random choice of a training step (epoch order, augmentation
rotation, node-pair sampling) comes from a generator seeded by
``(training.seed, epoch, pair index)``, and frames are prepared with a fixed seed, so a
run resumed from a checkpoint continues with exactly the steps of an uninterrupted run.
The global torch / NumPy / Python RNG states are saved and restored as well, for hooks
that use them.

Multi-process: launched under ``torchrun`` (RANK / WORLD_SIZE set) the model is wrapped
in DistributedDataParallel (gloo on CPU, nccl on CUDA), each rank trains on its shard
of every epoch's order with ``batch_size`` pairs per step (global batch
``batch_size × world_size``), gradients are all-reduced once per step (``no_sync`` for
all but the last pair), and only rank 0 validates, logs and writes checkpoints.

Output folder::

    out_dir/config.yaml                 resolved RigaConfig + data + run sections
    out_dir/train_log.csv               kind,step,epoch,loss,coarse,fine,lr,... (+ val rows)
    out_dir/checkpoints/step-000123/    model.safetensors + state.pt (:mod:`riga.training.checkpoint`)
    out_dir/riga-final.safetensors      written by export_weights / ``riga train``

The pairs' frames are prepared by :mod:`riga.training.prepared`, the log written by
:mod:`riga.training.train_log`; ``riga train`` is :mod:`riga.training.command`.
"""

from __future__ import annotations

import contextlib
import json
import time
import warnings
from dataclasses import asdict, replace as dc_replace
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import torch
import yaml

from riga.atomic import atomic_write_text
from riga.errors import InputError
from riga.config import RigaConfig
from riga.model.frame import Frame
from riga.model.matching import NodePairs
from riga.model.riga import RIGA
from riga.model.targets import fine_targets, node_overlap, sample_node_pairs
from riga.model.weights import load_weights, save_weights
from riga.registration.estimators import build_estimator
from riga.training.checkpoint import (STATE_FORMAT, checkpoint_name, find_checkpoint, global_rng_state,
                                      latest_checkpoint, load_state, set_global_rng_state, write_checkpoint)
from riga.training.config import DataConfig, TrainRunConfig, TrainSetup
from riga.training.datasets import RotateSource, training_order
from riga.training.distributed import init_distributed
from riga.training.losses import LossTerms, coarse_loss, fine_nll, overlap_loss
from riga.training.prepared import PreparedPair, PreparedPairs
from riga.training.train_log import TrainLog
from riga.training.validation import validation_metrics

# set by riga train's SIGTERM handler (riga.training.command); fit() stops at the next step boundary
STOP_REQUESTED = {"sigterm": False}

# parameters of the fine level (training.trainable "fine"): Ψf, MLP_f and the slack score
FINE_LEVEL_PARTS = ("point_net.", "point_head.", "matcher.")


class Trainer:
    """Trains RIGA on any indexable data set of :class:`~riga.data.pair.RegistrationPair`.

    Args:
        config: the method's configuration (sizes, matching, estimator, training section).
        train_set, val_set: ``len()`` + ``[i] -> RegistrationPair``; an optional
            ``set_epoch(epoch)`` is called at each epoch start (and disables frame caching
            by default, as such sets change per epoch). val_set may be None or empty.
        out_dir: output folder (overrides ``run.out_dir``).
        run: :class:`TrainRunConfig` (defaults if None); keyword overrides via ``**overrides``.
        augment: hook ``(src, tgt, T, rng) -> (src, tgt, T)``; None: :class:`RotateSource`
            when ``run.augment_rotation``; False: none.
        model: an existing model to train (default: ``RIGA.from_config`` seeded by
            ``training.seed``); init_weights: a safetensors file to start from.
    """

    def __init__(self, config: RigaConfig, train_set, val_set=None, out_dir: str | Path | None = None,
                 run: TrainRunConfig | None = None, augment: Callable | None | bool = None,
                 model: torch.nn.Module | None = None, init_weights: str | Path | None = None,
                 data: DataConfig | None = None, **overrides):
        self.config = config.validate()
        self.run = dc_replace(run or TrainRunConfig(), **overrides)
        if out_dir is not None:
            self.run.out_dir = str(out_dir)
        self.out_dir = Path(self.run.out_dir)
        self.data_cfg = data
        self.train_set = train_set
        self.val_set = val_set
        if len(train_set) == 0:
            raise InputError("the training set is empty")
        tc = self.config.training
        self.seed = int(tc.seed)

        dev = self.run.device
        if dev == "auto":
            dev = "cuda" if torch.cuda.is_available() else "cpu"
        self.dist = init_distributed("cuda" if str(dev).startswith("cuda") else "cpu")
        if str(dev) == "cuda" and self.dist.enabled:
            dev = f"cuda:{self.dist.local_rank}"
        self.device = torch.device(dev)
        if self.device.type == "cuda":
            torch.cuda.set_device(self.device)
        self.dtype = {"float32": torch.float32, "float64": torch.float64}[self.run.dtype]
        if self.dist.world > len(train_set):
            raise InputError(f"{len(train_set)} training pairs cannot be shared by {self.dist.world} processes")

        # bit-identical runs where PyTorch allows (ops without a deterministic kernel warn)
        torch.use_deterministic_algorithms(True, warn_only=True)
        # every random draw of training comes from generators seeded per pair and step; the
        # model's initial weights from training.seed, leaving the caller's generators alone
        if model is None:
            with torch.random.fork_rng(devices=[]):
                torch.manual_seed(self.seed)
                model = RIGA.from_config(self.config)
        self.model = model
        self.val_estimator = build_estimator(self.config, self.run.val_estimator, icp=False, seed=self.seed)
        if init_weights is not None:
            # a K = 0 checkpoint may start a model with attention blocks when these begin as
            # the identity (zero-initialised residuals): the grown model is the loaded one at step 0
            load_weights(self.model, init_weights, self.config,
                         allow_new_blocks=self.config.network.zero_init_residual)
        self.model.to(device=self.device, dtype=self.dtype)
        if tc.trainable == "fine":  # only the fine level learns; the node descriptors stay as loaded
            for name, p in self.model.named_parameters():
                p.requires_grad_(name.startswith(FINE_LEVEL_PARTS))
        elif tc.trainable == "overlap":  # only the overlap head learns: descriptors and matches stay as loaded
            for name, p in self.model.named_parameters():
                p.requires_grad_(name.startswith("overlap_head."))
        self.net = self.model
        if self.dist.enabled:
            from torch.nn.parallel import DistributedDataParallel as DDP

            ids = [self.device.index] if self.device.type == "cuda" else None
            self.net = DDP(self.model, device_ids=ids, find_unused_parameters=True)
        head = {id(p) for p in self.model.overlap_head.parameters()} if self.model.overlap_head is not None else set()
        learning = [p for p in self.model.parameters() if p.requires_grad]
        groups = [{"params": [p for p in learning if id(p) not in head]},  # training.overlap_head_lr (0: the
                  {"params": [p for p in learning if id(p) in head],      # shared rate); the scheduler decays both
                   "lr": tc.overlap_head_lr or tc.learning_rate}]
        groups = [g for g in groups if g["params"]]
        self.optimizer = torch.optim.Adam(groups, lr=tc.learning_rate)
        self.scheduler = torch.optim.lr_scheduler.ExponentialLR(self.optimizer, gamma=tc.lr_decay)

        if augment is None:
            augment = RotateSource(self.run.rotation_max_deg) if self.run.augment_rotation else False
        self.augment = augment or None
        cache = self.run.cache_frames
        if cache is None:
            cache = not hasattr(train_set, "set_epoch") and getattr(train_set, "deterministic", True)
        self.cache_train = bool(cache)
        self.pool = None
        if self.run.pool_dir:
            if data is None:
                raise InputError("run.pool_dir needs the data config (Trainer(..., data=...)) to key the pool")
            from riga.training.pool import open_pool

            self.pool = open_pool(TrainSetup(self.config, data, self.run))
        self.pairs = PreparedPairs(train_set, val_set, self.config, self.run, self.dtype, self.cache_train,
                                   self.pool, self.run.num_workers)
        self.train_log = TrainLog(self.out_dir / "train_log.csv")

        self.step = 0  # optimizer steps done
        self.epoch = 0  # current epoch
        self.batch_in_epoch = 0  # batches of the current epoch done
        self.history: list[dict] = []  # rows logged by this process (rank 0)
        self.last_val: dict | None = None
        self._last_ckpt_step = -1

    # ------------------------------------------------------------------ preparation
    def prepared_pair(self, split: str, index: int, epoch: int = 0) -> PreparedPair:
        """Prepared (unaugmented) frames of pair ``index``; unusable pairs are replaced by
        the next usable one (deterministically), with a warning."""
        return self.pairs.get(split, index, epoch)

    def preload(self, split: str, index: int, prepared: PreparedPair) -> None:
        """Use ``prepared`` (e.g. from a study's own cache on disk) as pair ``index`` of ``split``."""
        self.pairs.preload(split, index, prepared)

    def _pair_rng(self, epoch: int, index: int) -> np.random.Generator:
        return np.random.default_rng([self.seed, epoch, index, 0x5151])

    # ------------------------------------------------------------------ losses
    def pair_loss(self, src: Frame, tgt: Frame, T: np.ndarray, rng: np.random.Generator | None = None,
                  net: torch.nn.Module | None = None) -> tuple[LossTerms, int]:
        """Loss terms of one pair (frames on the model's device) and the number of node pairs."""
        tc = self.config.training
        net = net or self.net
        rng = rng if rng is not None else np.random.default_rng(0)
        ov = node_overlap(src, tgt, T, tc.overlap_threshold, tc.positive_overlap)
        pairs = sample_node_pairs(ov, tc.train_node_pairs, rng, tc.node_pair_weighting)
        P = len(pairs.src)
        if P == 0:  # nothing overlaps: one dummy pair keeps every parameter in the graph
            pairs = NodePairs(torch.zeros(1, dtype=torch.long), torch.zeros(1, dtype=torch.long), torch.zeros(1))
        dev = self.device
        pairs_dev = NodePairs(pairs.src.to(dev), pairs.tgt.to(dev), pairs.score.to(dev))
        out = net(src, tgt, pairs_dev)
        ft = fine_targets(src, tgt, pairs, T, tc.overlap_threshold)
        fine = fine_nll(out.log_z, ft.assignment.to(dev), tc.fine_reduction)
        if P == 0:
            fine = fine * 0.0
        ratio = torch.as_tensor(ov.ratio, device=dev)
        coarse = coarse_loss(out.src.node_proj, out.tgt.node_proj, ratio, tc)
        total = coarse + tc.fine_weight * fine
        if tc.overlap_loss_weight > 0:  # the overlap head (validated: network.overlap_head)
            ovl = overlap_loss(out.src.overlap, out.tgt.overlap, ratio)
            return LossTerms(total + tc.overlap_loss_weight * ovl, coarse, fine, ovl), P
        return LossTerms(total, coarse, fine), P

    def _train_frames(self, index: int, epoch: int) -> tuple[Frame, Frame, np.ndarray, np.random.Generator]:
        p = self.prepared_pair("train", index, epoch)
        rng = self._pair_rng(epoch, index)
        src, tgt, T = p.src, p.tgt, p.T
        if self.augment is not None:
            src, tgt, T = self.augment(src, tgt, T, rng)
        return src.to(self.device), tgt.to(self.device), np.asarray(T, dtype=np.float64), rng

    def train_step(self, indices: Sequence[int], epoch: int) -> dict:
        """One optimizer step on the pairs ``indices`` (this rank's part of the batch)."""
        self.model.train()
        self.optimizer.zero_grad(set_to_none=True)
        n = len(indices)
        sums = torch.zeros(4, dtype=torch.float64)
        node_pairs = 0
        for k, idx in enumerate(indices):
            sync = (not self.dist.enabled) or k == n - 1
            ctx = contextlib.nullcontext() if sync else self.net.no_sync()
            with ctx:
                src, tgt, T, rng = self._train_frames(int(idx), epoch)
                terms, P = self.pair_loss(src, tgt, T, rng)
                (terms.total / n).backward()
            sums += torch.stack([t.detach().double().cpu() for t in terms[:3]]
                                + [torch.zeros((), dtype=torch.float64) if terms.overlap is None
                                   else terms.overlap.detach().double().cpu()])
            node_pairs += P
        if self.run.grad_clip:
            torch.nn.utils.clip_grad_norm_(self.model.parameters(), self.run.grad_clip)
        self.optimizer.step()
        stats = torch.cat([sums / n, torch.tensor([float(node_pairs) / n])])
        if self.dist.enabled:
            import torch.distributed as dist

            t = stats.to(self.device if self.device.type == "cuda" else "cpu")
            dist.all_reduce(t)
            stats = t.cpu() / self.dist.world
        row = {"loss": float(stats[0]), "coarse": float(stats[1]), "fine": float(stats[2]),
               "node_pairs": float(stats[4]), "num_pairs": n * self.dist.world}
        if self.config.training.overlap_loss_weight > 0:
            row["overlap"] = float(stats[3])
        return row

    # ------------------------------------------------------------------ epochs
    def epoch_order(self, epoch: int) -> list[int]:
        """This rank's pair indices for ``epoch`` (same permutation on all ranks, sharded)."""
        n = len(self.train_set)
        perm = training_order(self.seed, n, epoch)
        w = self.dist.world
        perm = perm[: (n // w) * w]
        return [int(i) for i in perm[self.dist.rank::w]]

    def batches(self, epoch: int) -> list[list[int]]:
        order = self.epoch_order(epoch)
        bs = max(1, int(self.config.training.batch_size))
        return [order[i:i + bs] for i in range(0, len(order), bs)]

    def total_steps(self) -> int:
        per = len(self.batches(0))
        total = per * int(self.config.training.epochs)
        if self.run.max_steps is not None:
            total = min(total, int(self.run.max_steps))
        return total

    def _done(self) -> bool:
        if self.run.max_steps is not None and self.step >= int(self.run.max_steps):
            return True
        if self.run.max_minutes is None or getattr(self, "_fit_start", None) is None:
            return False
        over = time.perf_counter() - self._fit_start > 60.0 * float(self.run.max_minutes)
        if self.dist.enabled:  # every rank stops at the same step
            import torch.distributed as dist

            flag = torch.tensor([1.0 if over else 0.0], device=self.device if self.device.type == "cuda" else "cpu")
            dist.all_reduce(flag, op=dist.ReduceOp.MAX)
            over = bool(flag.item() > 0)
        return over

    def fit(self) -> list[dict]:
        """Train until ``training.epochs`` or ``run.max_steps``; checkpoint on exit (also on
        KeyboardInterrupt, which is then re-raised). Returns the logged rows."""
        from tqdm import tqdm

        if self.dist.main:
            self.out_dir.mkdir(parents=True, exist_ok=True)
            atomic_write_text(self.out_dir / "config.yaml", yaml.safe_dump(_plain(self._setup_dict()), sort_keys=False))
        quiet = self.run.quiet or not self.dist.main
        self._fit_start = time.perf_counter()
        bar = tqdm(total=self.total_steps(), initial=min(self.step, self.total_steps()), disable=quiet,
                   desc="train", dynamic_ncols=True)
        try:
            epochs = int(self.config.training.epochs)
            decay_every = int(self.config.training.lr_decay_every)
            while self.epoch < epochs and not self._done():
                epoch = self.epoch
                if hasattr(self.train_set, "set_epoch"):
                    self.train_set.set_epoch(epoch)
                batches = self.batches(epoch)
                for b in range(self.batch_in_epoch, len(batches)):
                    if self._done():
                        break
                    if b + 1 < len(batches):
                        self.pairs.prefetch(batches[b + 1], epoch)
                    t0 = time.perf_counter()
                    stats = self.train_step(batches[b], epoch)
                    self.step += 1
                    self.batch_in_epoch = b + 1
                    lr = self.optimizer.param_groups[0]["lr"]
                    if decay_every and self.step % decay_every == 0:
                        self.scheduler.step()
                    row = {"kind": "train", "step": self.step, "epoch": epoch, "lr": lr,
                           "time_s": time.perf_counter() - t0, **stats}
                    self._log(row)
                    bar.update(1)
                    bar.set_postfix(loss=f"{stats['loss']:.4f}", c=f"{stats['coarse']:.3f}",
                                    f=f"{stats['fine']:.3f}", lr=f"{lr:.2e}", ep=epoch)
                    if self.run.checkpoint_every and self.step % self.run.checkpoint_every == 0:
                        self.save_checkpoint()
                    if STOP_REQUESTED["sigterm"]:  # SIGTERM (run_train): stop as Ctrl-C does
                        raise KeyboardInterrupt
                if self.batch_in_epoch >= len(batches):  # epoch complete
                    if not decay_every:
                        self.scheduler.step()
                    self.epoch = epoch + 1
                    self.batch_in_epoch = 0
                    self.pairs.end_epoch()
                    if self.run.val_every and self.epoch % self.run.val_every == 0:
                        self.validate()
                    self.save_checkpoint()
        except KeyboardInterrupt:
            bar.close()
            if self.dist.main:
                path = self.save_checkpoint()
                print(f"\ninterrupted: checkpoint at step {self.step} written to {path}")
            raise
        finally:
            bar.close()
        self.save_checkpoint()
        return self.history

    # ------------------------------------------------------------------ validation
    @torch.no_grad()
    def validate(self) -> dict | None:
        """IR, FMR, RR (and the loss with ground-truth node pairs) on the validation set.

        Rank 0 computes; other ranks wait. RR: ``rmse_rms`` over the source frame points
        below ``run.rr_threshold``. Returns the metrics (None without a validation set).
        """
        if self.val_set is None or len(self.val_set) == 0:
            return None
        res = None
        if self.dist.main:
            res = self._validate()
            self.last_val = res
            self._log({"kind": "val", "step": self.step, "epoch": self.epoch,
                       "lr": self.optimizer.param_groups[0]["lr"], **res})
            if not self.run.quiet:
                print(f"\nval epoch {self.epoch} step {self.step}: " +
                      " ".join(f"{k}={v:.4f}" for k, v in res.items()))
        if self.dist.enabled:
            import torch.distributed as dist

            dist.barrier()
        return res

    def _validate(self) -> dict:
        def loss(src, tgt, T, rng):
            return self.pair_loss(src, tgt, T, rng, net=self.model)

        return validation_metrics(self.model, lambda i: self.prepared_pair("val", i, 0), len(self.val_set),
                                  self.config, self.run, self.val_estimator, self.device,
                                  loss if self.run.val_loss else None, self.seed)

    # ------------------------------------------------------------------ logging
    def _log(self, row: dict) -> None:
        if not self.dist.main:
            return
        self.history.append(row)
        self.train_log.append(row)

    def _setup_dict(self) -> dict:
        d = self.config.to_dict()
        if self.data_cfg is not None:
            d["data"] = asdict(self.data_cfg)
        d["run"] = asdict(self.run)
        return d

    # ------------------------------------------------------------------ checkpoints
    @property
    def checkpoint_dir(self) -> Path:
        return self.out_dir / "checkpoints"

    def state_dict(self) -> dict:
        """Training state: only tensors, numbers, strings, lists and dicts (weights_only)."""
        return {
            "format": STATE_FORMAT,
            "step": int(self.step),
            "epoch": int(self.epoch),
            "batch_in_epoch": int(self.batch_in_epoch),
            "optimizer": self.optimizer.state_dict(),
            "scheduler": self.scheduler.state_dict(),
            "rng": global_rng_state(),
            "world_size": int(self.dist.world),
            "config": json.dumps(self.config.to_dict()),
        }

    def save_checkpoint(self) -> Path | None:
        """Write ``checkpoints/step-XXXXXX/{model.safetensors,state.pt}`` (rank 0 only)."""
        if not self.dist.main:
            return None
        d = self.checkpoint_dir / checkpoint_name(self.step)
        if self._last_ckpt_step == self.step and d.is_dir():
            return d
        d = write_checkpoint(self.checkpoint_dir, self.step, self.model, self.config, self.state_dict(),
                             {"step": self.step, "epoch": self.epoch}, int(self.run.keep_checkpoints))
        self._last_ckpt_step = self.step
        return d

    def latest_checkpoint(self) -> Path | None:
        return latest_checkpoint(self.checkpoint_dir)

    def resume(self, path: str | Path | None = None) -> Path:
        """Continue from a checkpoint folder (default: the newest in ``out_dir``)."""
        d = find_checkpoint(self.checkpoint_dir, path)
        load_weights(self.model, d / "model.safetensors", self.config)
        self.model.to(device=self.device, dtype=self.dtype)
        state = load_state(d / "state.pt")
        self.optimizer.load_state_dict(state["optimizer"])
        self.scheduler.load_state_dict(state["scheduler"])
        self.step = int(state["step"])
        self.epoch = int(state["epoch"])
        self.batch_in_epoch = int(state["batch_in_epoch"])
        if int(state.get("world_size", 1)) != self.dist.world:
            warnings.warn(f"checkpoint was written by {state.get('world_size')} processes, resuming with "
                          f"{self.dist.world}: the epoch shards differ from an uninterrupted run")
        set_global_rng_state(state["rng"])
        self._last_ckpt_step = self.step
        if self.dist.main:
            self.train_log.truncate(self.step)
        return d

    def export_weights(self, path: str | Path | None = None) -> Path | None:
        """Write the current model as safetensors (config in the metadata); rank 0 only."""
        if not self.dist.main:
            return None
        path = Path(path) if path is not None else self.out_dir / "riga-final.safetensors"
        return save_weights(self.model, path, self.config, {"step": self.step, "epoch": self.epoch,
                                                            "trained_by": "riga.training"})

    def close(self) -> None:
        self.pairs.close()
        if self.dist.initialized_here:
            import torch.distributed as dist

            if dist.is_initialized():
                dist.destroy_process_group()
            self.dist.initialized_here = False


def _plain(x):
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    return x
