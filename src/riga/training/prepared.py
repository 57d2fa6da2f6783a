"""Frames of the training and validation pairs, prepared once: a memory cache, worker
threads that prepare the next batch during a step, and the on-disk pair pool."""

from __future__ import annotations

import warnings
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import torch

from riga.errors import RigaError
from riga.model.frame import Frame
from riga.training.datasets import prepare_training_pair


@dataclass
class PreparedPair:
    """Frames of one pair ready for the network (dtype of the run, on the CPU); ``T`` maps
    source into target; ``index``: the data-set row it came from."""

    src: Frame
    tgt: Frame
    T: np.ndarray
    index: int


class PreparedPairs:
    """Prepared (unaugmented) frames of the pairs of ``train_set`` and ``val_set``.

    Args:
        config, run: the method's configuration and the run section (what preparation reads).
        dtype: the run's floating-point type.
        cache_train: keep training pairs in memory (validation pairs are always kept).
        pool: the on-disk pool (:func:`riga.training.pool.open_pool`, or None), read before preparing and
            filled after.
        workers: threads that prepare the pairs :meth:`prefetch` names (0: none).
    """

    def __init__(self, train_set, val_set, config, run, dtype: torch.dtype, cache_train: bool,
                 pool=None, workers: int = 0):
        self.sets = {"train": train_set, "val": val_set}
        self.config, self.run, self.dtype = config, run, dtype
        self.cache_train = bool(cache_train)
        self.pool = pool
        self._cache: dict[tuple[str, int], PreparedPair] = {}
        self._futures: dict[tuple[str, int, int], Future] = {}
        self._workers = ThreadPoolExecutor(workers) if workers > 0 else None
        self._bad: set[int] = set()

    def _pooled_or_prepared(self, split: str, index: int) -> PreparedPair:
        """Pair ``index`` from the on-disk pool when it holds it, else prepared (and stored)."""
        if self.pool is not None:
            hit = self.pool.get(split, index)
            if hit is not None:
                return PreparedPair(hit.src.to(dtype=self.dtype), hit.tgt.to(dtype=self.dtype), hit.T, index)
        pair = self.sets[split][index]
        src, tgt, T = prepare_training_pair(pair, index, self.config, self.run)
        if self.pool is not None:
            self.pool.put(split, index, src, tgt, T)
        return PreparedPair(src.to(dtype=self.dtype), tgt.to(dtype=self.dtype), T, index)

    def get(self, split: str, index: int, epoch: int = 0) -> PreparedPair:
        """Pair ``index`` of ``split``; unusable pairs are replaced by the next usable one
        (deterministically), with a warning."""
        ds = self.sets[split]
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
        self._cache[(split, int(index))] = prepared

    def prefetch(self, indices: Sequence[int], epoch: int) -> None:
        """Start preparing training pairs ``indices`` in the worker threads (the data set's
        ``__getitem__`` must tolerate being called from a second thread)."""
        if self._workers is None:
            return
        for i in indices:
            key = ("train", int(i), epoch)
            if ("train", int(i)) in self._cache or key in self._futures:
                continue
            self._futures[key] = self._workers.submit(self._pooled_or_prepared, "train", int(i))

    def end_epoch(self) -> None:
        """Forget the prefetches of the epoch just done (an epoch's pairs are keyed by it)."""
        self._futures.clear()

    def close(self) -> None:
        if self._workers is not None:
            self._workers.shutdown(wait=False, cancel_futures=True)
            self._workers = None
