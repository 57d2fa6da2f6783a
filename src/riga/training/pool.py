"""A persistent on-disk pool of prepared training pairs, filled by background processes.

Generating a synthetic pair (virtual scan, fusion) and preparing its frames (normals, FPS,
grouping) costs more than a training step on a CPU. The pool stores each prepared pair
once, as a safetensors file, so that

* worker processes can fill it ahead of training (``python -m riga.training.pool``),
  using the cores a single training process leaves idle;
* several runs on the same data (a comparison, a resume, a second stage) reuse the pairs
  instead of generating them again.

A pool folder is keyed by everything that decides a prepared pair: the ``data:`` section
(without the set sizes: pair ``i`` of a synthetic set depends only on ``(seed, i)``), the
sampling config, the training seed (FPS start and support subsets) and whether file normals
are used. Files hold tensors only and load with safetensors, so a pool is never unpickled.
Writes go to a temporary file, then a rename: a killed worker leaves no half pair behind.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from riga.errors import InputError, RigaError
from riga.model.frame import Frame, with_point_neighbors

# what a pool entry stores: every Frame tensor but the point neighbourhoods, which are cheap to
# recompute and depend on sampling.point_neighbors alone (so runs with and without Ψf share a pool)
_FRAME_FIELDS = tuple(f.name for f in dataclasses.fields(Frame) if f.name != "point_neighbor_index")


def pool_key(data: dict, sampling: dict, seed: int, use_file_normals: bool) -> str:
    """12 hex digits naming what decides a prepared pair (not the set sizes)."""
    d = {k: v for k, v in data.items() if k not in ("train_pairs", "val_pairs")}
    sampling = {k: v for k, v in sampling.items() if k != "point_neighbors"}  # not stored (see _FRAME_FIELDS)
    blob = json.dumps({"data": d, "sampling": sampling, "seed": int(seed), "file_normals": bool(use_file_normals),
                       "format": 1}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:12]


@dataclass
class PooledPair:
    """A prepared pair as stored: source and target frames (float64) and the 4x4 T."""

    src: Frame
    tgt: Frame
    T: np.ndarray
    index: int


class PairPool:
    """``root/<key>/<split>_<index>.safetensors``; :meth:`get` returns None when absent."""

    def __init__(self, root: str | Path, key: str, point_neighbors: int = 0):
        self.dir = Path(root) / key
        self.point_neighbors = int(point_neighbors)  # recomputed on load (with_point_neighbors)
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise InputError(f"cannot create the pair pool folder {self.dir}: {e}") from e

    def path(self, split: str, index: int) -> Path:
        return self.dir / f"{split}_{int(index):06d}.safetensors"

    def __contains__(self, item: tuple[str, int]) -> bool:
        return self.path(*item).is_file()

    def get(self, split: str, index: int) -> PooledPair | None:
        from safetensors import safe_open

        p = self.path(split, index)
        if not p.is_file():
            return None
        try:
            with safe_open(str(p), framework="pt") as f:
                t = {k: f.get_tensor(k) for k in f.keys()}
        except Exception:  # a corrupt entry is regenerated, never trusted
            p.unlink(missing_ok=True)
            return None
        frames = [with_point_neighbors(Frame(**{n: t[f"{side}.{n}"] for n in _FRAME_FIELDS}), self.point_neighbors)
                  for side in ("src", "tgt")]
        return PooledPair(frames[0], frames[1], t["T"].numpy().astype(np.float64), int(index))

    def put(self, split: str, index: int, src: Frame, tgt: Frame, T: np.ndarray) -> None:
        from safetensors.torch import save_file

        tensors = {f"{side}.{n}": getattr(fr, n).detach().cpu().contiguous()
                   for side, fr in (("src", src), ("tgt", tgt)) for n in _FRAME_FIELDS}
        tensors["T"] = torch.as_tensor(np.asarray(T, dtype=np.float64))
        p = self.path(split, index)
        tmp = p.with_name(f".{p.name}.{os.getpid()}.tmp")
        save_file(tensors, str(tmp))
        os.replace(tmp, p)

    def count(self, split: str = "train") -> int:
        return len(list(self.dir.glob(f"{split}_*.safetensors")))


# ---------------------------------------------------------------------------- filling


def _fill_worker(config_path: str, split: str, indices: list[int], rank: int) -> int:
    torch.set_num_threads(1)
    from riga.training.config import load_train_config
    from riga.training.datasets import build_datasets
    from riga.training.datasets import prepare_training_pair

    setup = load_train_config(config_path)
    train_set, val_set = build_datasets(setup.data)
    pool = open_pool(setup)
    ds = train_set if split == "train" else val_set
    done = 0
    for i in indices:
        if (split, i) in pool:
            continue
        try:
            src, tgt, T = prepare_training_pair(ds[i], i, setup.config, setup.run)
        except RigaError:
            continue  # the trainer skips unusable pairs the same way
        pool.put(split, i, src, tgt, T)
        done += 1
    return done


class MixedPool:
    """The pool of a ``mixed`` data set: pair i lives in the pool of the part it comes from
    (:func:`riga.data.real_crops.mixed_part`), so a mixed run reuses every pair its parts' own
    runs prepared, and the other way round."""

    def __init__(self, pools: list[PairPool], shares, seeds: dict[str, int], sizes: dict[str, int]):
        from riga.data.real_crops import normalised_shares

        self.pools, self.p, self.seeds, self.sizes = pools, normalised_shares(shares), seeds, sizes
        self.dir = pools[0].dir.parent

    def _pool(self, split: str, index: int) -> PairPool:
        from riga.data.real_crops import mixed_part

        return self.pools[mixed_part(self.seeds[split], index, self.p)]

    def __contains__(self, item: tuple[str, int]) -> bool:
        return item in self._pool(*item)

    def path(self, split: str, index: int) -> Path:
        return self._pool(split, index).path(split, index)

    def get(self, split: str, index: int) -> PooledPair | None:
        return self._pool(split, index).get(split, index)

    def put(self, split: str, index: int, src: Frame, tgt: Frame, T: np.ndarray) -> None:
        self._pool(split, index).put(split, index, src, tgt, T)

    def count(self, split: str = "train") -> int:
        return sum(1 for i in range(self.sizes[split]) if (split, i) in self)


def open_pool(setup) -> PairPool | MixedPool:
    """The pool of a :class:`~riga.training.config.TrainSetup` (``run.pool_dir`` must be set)."""
    if not setup.run.pool_dir:
        raise InputError("run.pool_dir is not set in this training config")
    sampling = dataclasses.asdict(setup.config.sampling)

    def one(data) -> PairPool:
        key = pool_key(dataclasses.asdict(data), sampling, setup.config.training.seed, setup.run.use_file_normals)
        return PairPool(setup.run.pool_dir, key, setup.config.sampling.point_neighbors)

    if setup.data.kind == "mixed":
        from riga.training.datasets import mixed_parts

        d = setup.data
        parts = mixed_parts(d)
        return MixedPool([one(p) for p, _ in parts], [w for _, w in parts],
                         {"train": d.seed, "val": d.validation_seed},
                         {"train": int(d.train_pairs or 0), "val": int(d.val_pairs or 0)})
    return one(setup.data)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m riga.training.pool",
        description="Fill a training config's pair pool (run.pool_dir) with worker processes, ahead of training.")
    ap.add_argument("--config", required=True, help="training YAML with run.pool_dir set")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--first", type=int, default=0, help="skip this many pairs of the training order")
    ap.add_argument("--count", type=int, default=None, help="pairs to fill (default: all)")
    ap.add_argument("--split", choices=("train", "val"), default="train")
    args = ap.parse_args(argv)
    try:
        from riga.training.config import load_train_config

        setup = load_train_config(args.config)
        pool = open_pool(setup)
        total = (setup.data.train_pairs if args.split == "train" else setup.data.val_pairs) or 0
        last = total if args.count is None else min(total, args.first + args.count)
        if args.workers < 1 or args.first < 0 or last <= args.first:
            raise InputError("need --workers >= 1 and a non-empty index range")
    except RigaError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    # in the order the trainer reads them (epoch 0), so the pool fills where training is
    from riga.training.datasets import training_order

    order = training_order(setup.config.training.seed, total, 0) if args.split == "train" else np.arange(total)
    indices = [int(i) for i in order[args.first:last]]
    # interleaved shares: every worker moves along the training order, so the pool fills
    # from the front, where training reads first
    shares = [indices[r::args.workers] for r in range(args.workers)]
    from concurrent.futures import ProcessPoolExecutor

    t0 = time.time()
    before = pool.count(args.split)
    with ProcessPoolExecutor(args.workers) as ex:
        futs = [ex.submit(_fill_worker, args.config, args.split, s, r) for r, s in enumerate(shares)]
        while not all(f.done() for f in futs):
            time.sleep(10)
            n = pool.count(args.split)
            rate = (n - before) / max(time.time() - t0, 1e-9) * 3600
            print(f"pool {pool.dir}: {n} {args.split} pairs ({rate:.0f} pairs/h)", flush=True)
        for f in futs:
            f.result()
    print(f"pool {pool.dir}: {pool.count(args.split)} {args.split} pairs, {time.time() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
