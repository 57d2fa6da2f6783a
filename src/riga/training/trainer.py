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
    out_dir/checkpoints/step-000123/    model.safetensors + state.pt (weights_only-loadable)
    out_dir/checkpoints/latest.txt      name of the newest checkpoint
    out_dir/riga-final.safetensors      written by export_weights / run_train
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
import shutil
import threading
import time
import warnings
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import asdict, dataclass, replace as dc_replace
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import torch
import yaml

from riga.atomic import atomic_write_text
from riga.errors import InputError, RigaError
from riga.config import RigaConfig
from riga.model.frame import Frame
from riga.model.matching import NodePairs, ranked_node_pairs
from riga.model.riga import RIGA
from riga.model.weights import load_weights, save_weights
from riga.registration.estimators import PoseProblem, build_estimator
from riga.training.checkpoint import global_rng_state, set_global_rng_state
from riga.training.config import DataConfig, TrainRunConfig, TrainSetup, load_train_config
from riga.training.datasets import RotateSource, build_datasets, prepare_training_pair, training_order
from riga.training.distributed import init_distributed
from riga.training.losses import LossTerms, coarse_loss, fine_nll, overlap_loss
from riga.model.targets import fine_targets, node_overlap, sample_node_pairs


LOG_FIELDS = ("kind", "step", "epoch", "loss", "coarse", "fine", "lr", "num_pairs", "node_pairs", "time_s",
              "val_loss", "val_coarse", "val_fine", "val_ir", "val_fmr", "val_rr", "val_rmse",
              "overlap", "val_overlap_auc")  # the last two with network.overlap_head


# ============================================================================ trainer


@dataclass
class PreparedPair:
    """Frames of one pair ready for the network (dtype of the run, on the CPU); ``T`` maps
    source into target; ``index``: the data-set row it came from."""

    src: Frame
    tgt: Frame
    T: np.ndarray
    index: int


# set by riga train's SIGTERM handler; fit() stops at the next step boundary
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
        self._cache: dict[tuple[str, int], PreparedPair] = {}
        self._futures: dict[tuple[str, int, int], Future] = {}
        self._pool = ThreadPoolExecutor(self.run.num_workers) if self.run.num_workers > 0 else None
        self._bad: set[int] = set()
        self._log_fields: tuple[str, ...] | None = None  # train_log.csv's columns, once known
        self.pool = None
        if self.run.pool_dir:
            if data is None:
                raise InputError("run.pool_dir needs the data config (Trainer(..., data=...)) to key the pool")
            from riga.training.pool import open_pool

            self.pool = open_pool(TrainSetup(self.config, data, self.run))

        self.step = 0  # optimizer steps done
        self.epoch = 0  # current epoch
        self.batch_in_epoch = 0  # batches of the current epoch done
        self.history: list[dict] = []  # rows logged by this process (rank 0)
        self.last_val: dict | None = None
        self._last_ckpt_step = -1

    # ------------------------------------------------------------------ preparation
    def _prepare_pair(self, pair, index: int) -> PreparedPair:
        src, tgt, T = prepare_training_pair(pair, index, self.config, self.run)
        return PreparedPair(src.to(dtype=self.dtype), tgt.to(dtype=self.dtype), T, index)

    def _pooled_or_prepared(self, split: str, index: int) -> PreparedPair:
        """Pair ``index`` from the on-disk pool when it holds it, else prepared (and stored)."""
        if self.pool is not None:
            hit = self.pool.get(split, index)
            if hit is not None:
                return PreparedPair(hit.src.to(dtype=self.dtype), hit.tgt.to(dtype=self.dtype), hit.T, index)
        ds = self.train_set if split == "train" else self.val_set
        pair = ds[index]
        src, tgt, T = prepare_training_pair(pair, index, self.config, self.run)
        if self.pool is not None:
            self.pool.put(split, index, src, tgt, T)
        return PreparedPair(src.to(dtype=self.dtype), tgt.to(dtype=self.dtype), T, index)

    def prepared_pair(self, split: str, index: int, epoch: int = 0) -> PreparedPair:
        """Prepared (unaugmented) frames of pair ``index``; unusable pairs are replaced by
        the next usable one (deterministically), with a warning."""
        ds = self.train_set if split == "train" else self.val_set
        cacheable = self.cache_train if split == "train" else True
        tries = 0
        i = index
        while True:
            if (split, i) in self._cache:
                return self._cache[(split, i)]
            fut = self._futures.pop((split, i, epoch), None)
            try:
                prepared = fut.result() if fut is not None else self._pooled_or_prepared(split, i)
                if cacheable:
                    self._cache[(split, i)] = prepared
                return prepared
            except RigaError as e:
                if split == "train" and i not in self._bad:
                    warnings.warn(f"training pair {i} is unusable ({e}); using the next pair instead")
                self._bad.add(i)
                tries += 1
                if tries >= min(len(ds), 20):
                    raise
                i = (i + 1) % len(ds)

    def preload(self, split: str, index: int, prepared: PreparedPair) -> None:
        """Use ``prepared`` (e.g. from a study's own cache on disk) as pair ``index`` of ``split``."""
        self._cache[(split, int(index))] = prepared

    def _prefetch(self, indices: Sequence[int], epoch: int) -> None:
        if self._pool is None:
            return
        for i in indices:
            key = ("train", int(i), epoch)
            if ("train", int(i)) in self._cache or key in self._futures:
                continue
            self._futures[key] = self._pool.submit(self._prepare_index, int(i))

    def _prepare_index(self, index: int) -> PreparedPair:
        """Worker-thread job: read pair ``index`` and prepare its frames (the data set's
        ``__getitem__`` must tolerate being called from a second thread)."""
        return self._pooled_or_prepared("train", index)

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
                        self._prefetch(batches[b + 1], epoch)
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
                    self._futures.clear()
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

    def _validation_matches(self, model, src, tgt, ds, dt):
        """The model's test-time matching, with node pairs by the config's ranking alone: node
        consensus (``matching.consensus_candidates``) and its arbiter are test-time choices of the
        Registrator on top of the descriptors, so validation measures the descriptors the same
        way whether a preset uses them or not."""
        return model.match(src, tgt, ds, dt, ranked_node_pairs(ds.node_proj, dt.node_proj, self.config.matching,
                                                               prior=model.node_prior(ds, dt)))

    def _validate(self) -> dict:
        from riga.evaluation.metrics import feature_match_recall, inlier_ratio, rmse_rms
        from riga.evaluation.metrics import descriptors_overlap_auc

        model = self.model
        was_training = model.training
        model.eval()
        irs, rr, rmses, losses, aucs = [], [], [], [], []
        try:
            for i in range(len(self.val_set)):
                try:
                    p = self.prepared_pair("val", i, 0)
                except RigaError as e:
                    warnings.warn(f"validation pair {i} skipped: {e}")
                    continue
                src, tgt = p.src.to(self.device), p.tgt.to(self.device)
                if self.run.val_loss:
                    terms, _ = self.pair_loss(src, tgt, p.T, np.random.default_rng([self.seed, i, 0x7A1]), net=model)
                    losses.append([float(t) for t in terms[:3]])
                ds, dt = model.describe(src, tgt)  # once, for the head's AUC and the matches
                if model.overlap_head is not None:
                    ov = node_overlap(src, tgt, p.T, self.config.training.overlap_threshold)
                    aucs.append(descriptors_overlap_auc(ds, dt, ov))
                out = self._validation_matches(model, src, tgt, ds, dt)
                sp = src.points.double().cpu().numpy()
                tp = tgt.points.double().cpu().numpy()
                xs, ys = sp[out.src_rows.cpu().numpy()], tp[out.tgt_rows.cpu().numpy()]
                irs.append(inlier_ratio(xs, ys, p.T, self.run.ir_threshold) if len(xs) else 0.0)
                T_est = self.val_estimator(PoseProblem(xs, ys, out.confidence.double().cpu().numpy(),
                                                       out.matches.pair.cpu().numpy())).transformation
                e = rmse_rms(sp, p.T, T_est)
                rmses.append(e)
                rr.append(e < self.run.rr_threshold)
        finally:
            model.train(was_training)
        res = {"val_ir": float(np.mean(irs)) if irs else 0.0,
               "val_fmr": feature_match_recall(irs, self.run.fmr_threshold),
               "val_rr": float(np.mean(rr)) if rr else 0.0,
               "val_rmse": float(np.median(rmses)) if rmses else float("nan")}
        if losses:
            m = np.mean(np.asarray(losses), 0)
            res.update(val_loss=float(m[0]), val_coarse=float(m[1]), val_fine=float(m[2]))
        if aucs and np.isfinite(aucs).any():
            res["val_overlap_auc"] = float(np.nanmean(aucs))
        return res

    # ------------------------------------------------------------------ logging
    def _log(self, row: dict) -> None:
        if not self.dist.main:
            return
        self.history.append(row)
        path = self.out_dir / "train_log.csv"
        self.out_dir.mkdir(parents=True, exist_ok=True)
        new = not path.exists()
        if new:
            self._log_fields = LOG_FIELDS
        elif self._log_fields is None:  # a log begun by an older riga keeps its own columns (read once)
            with open(path, newline="") as f:
                self._log_fields = tuple(next(csv.reader(f), LOG_FIELDS)) or LOG_FIELDS
        with open(path, "a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=self._log_fields, extrasaction="ignore")
            if new:
                w.writeheader()
            w.writerow({k: (f"{v:.8g}" if isinstance(v, float) else v) for k, v in row.items()})

    def _truncate_log(self) -> None:
        """After a resume: drop log rows of steps after the checkpoint (they will be redone)."""
        path = self.out_dir / "train_log.csv"
        if not self.dist.main or not path.exists():
            return
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
        keep = [r for r in rows if r.get("step", "") == "" or int(r["step"]) <= self.step]
        with open(path, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=LOG_FIELDS, extrasaction="ignore")
            w.writeheader()
            w.writerows(keep)
        self._log_fields = LOG_FIELDS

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
            "format": "riga-train-state-1",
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
        d = self.checkpoint_dir / f"step-{self.step:06d}"
        if self._last_ckpt_step == self.step and d.is_dir():
            return d
        tmp = self.checkpoint_dir / f".tmp-step-{self.step:06d}"
        if tmp.exists():
            shutil.rmtree(tmp)
        tmp.mkdir(parents=True)
        save_weights(self.model, tmp / "model.safetensors", self.config,
                     {"step": self.step, "epoch": self.epoch})
        torch.save(self.state_dict(), tmp / "state.pt")
        if d.exists():
            shutil.rmtree(d)
        os.replace(tmp, d)
        latest = self.checkpoint_dir / "latest.txt"
        (self.checkpoint_dir / "latest.tmp").write_text(d.name + "\n")
        os.replace(self.checkpoint_dir / "latest.tmp", latest)
        self._last_ckpt_step = self.step
        keep = int(self.run.keep_checkpoints)
        if keep > 0:
            old = sorted(p for p in self.checkpoint_dir.glob("step-*") if p.is_dir())
            for p in old[:-keep]:
                if p != d:
                    shutil.rmtree(p, ignore_errors=True)
        return d

    def latest_checkpoint(self) -> Path | None:
        f = self.checkpoint_dir / "latest.txt"
        if f.is_file():
            d = self.checkpoint_dir / f.read_text().strip()
            if (d / "state.pt").is_file():
                return d
        cands = sorted(p for p in self.checkpoint_dir.glob("step-*") if (p / "state.pt").is_file())
        return cands[-1] if cands else None

    def resume(self, path: str | Path | None = None) -> Path:
        """Continue from a checkpoint folder (default: the newest in ``out_dir``)."""
        d = Path(path) if path is not None else self.latest_checkpoint()
        if d is None:
            raise InputError(f"no checkpoint to resume from in {self.checkpoint_dir}")
        if d.is_file():
            d = d.parent
        if not (d / "state.pt").is_file() or not (d / "model.safetensors").is_file():
            raise InputError(f"{d} is not a checkpoint folder (model.safetensors + state.pt)")
        load_weights(self.model, d / "model.safetensors", self.config)
        self.model.to(device=self.device, dtype=self.dtype)
        from riga.training.checks import load_state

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
        self._truncate_log()
        return d

    def export_weights(self, path: str | Path | None = None) -> Path | None:
        """Write the current model as safetensors (config in the metadata); rank 0 only."""
        if not self.dist.main:
            return None
        path = Path(path) if path is not None else self.out_dir / "riga-final.safetensors"
        return save_weights(self.model, path, self.config, {"step": self.step, "epoch": self.epoch,
                                                            "trained_by": "riga.training"})

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None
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


# ============================================================================ command line


def add_train_arguments(parser) -> None:
    """Arguments of ``riga train`` (the lead wires this into the CLI)."""
    parser.add_argument("--config", required=True, metavar="FILE",
                        help="training YAML: RigaConfig sections (optionally 'base: <preset>'), "
                             "'data:' and 'run:' sections (see configs/train-indoor.yaml)")
    parser.add_argument("--resume", nargs="?", const=True, default=None, metavar="CHECKPOINT",
                        help="continue from the newest checkpoint in the output folder, or from CHECKPOINT")
    parser.add_argument("--out", metavar="DIR", default=None, help="output folder (overrides run.out_dir)")
    parser.add_argument("--max-steps", type=int, default=None, metavar="N",
                        help="stop after N optimizer steps in total (overrides run.max_steps)")
    parser.add_argument("--max-minutes", type=float, default=None, metavar="M",
                        help="stop after M minutes of training (overrides run.max_minutes); weights are written")
    parser.add_argument("--quiet", action="store_true", help="no progress bar or validation printout")
    parser.add_argument("--device", default=None, help="auto | cpu | cuda (overrides run.device)")
    parser.add_argument("--init-weights", default=None, metavar="FILE",
                        help="start from these safetensors weights instead of a random initialisation")


def run_train(args) -> int:
    """``riga train``: returns 0 when done, 130 after Ctrl-C or SIGTERM (a checkpoint is written)."""
    import signal

    def _stop(signum, frame):  # background jobs ignore SIGINT: make `kill PID` stop cleanly
        # only note it: fit() raises KeyboardInterrupt after the step in hand. Raising here could
        # unwind the main thread while SciPy's KD-tree worker threads (pair preparation) still
        # read its arrays, which crashed `riga batch` the same way (riga.batch.run)
        STOP_REQUESTED["sigterm"] = True

    STOP_REQUESTED["sigterm"] = False
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _stop)
    setup = load_train_config(args.config)
    run = setup.run
    if getattr(args, "out", None):
        run.out_dir = str(args.out)
    if getattr(args, "max_steps", None) is not None:
        run.max_steps = args.max_steps
    if getattr(args, "max_minutes", None) is not None:
        run.max_minutes = args.max_minutes
    if getattr(args, "quiet", False):
        run.quiet = True
    if getattr(args, "device", None):
        run.device = args.device
    from riga.training.checks import check_setup

    check_setup(setup, getattr(args, "resume", None))  # every refusal before any work
    train_set, val_set = build_datasets(setup.data)
    trainer = Trainer(setup.config, train_set, val_set, run=run, data=setup.data,
                      init_weights=getattr(args, "init_weights", None))
    try:
        resume = getattr(args, "resume", None)
        if resume:
            d = trainer.resume(None if resume is True else resume)
            if not run.quiet and trainer.dist.main:
                print(f"resuming from {d} (step {trainer.step}, epoch {trainer.epoch})")
        try:
            trainer.fit()
        except KeyboardInterrupt:
            return 130
        path = trainer.export_weights()
        if path is not None and not run.quiet:
            print(f"weights written to {path}")
        return 0
    finally:
        trainer.close()
