"""The flags of ``riga batch`` and the executor flags it shares with ``riga map``.

Standard library only: building the parser (``riga batch --help``, an argument error)
imports neither torch nor NumPy. Every number is bounded (:mod:`riga.argtypes`).
"""

from __future__ import annotations

import argparse

from riga.argtypes import ESTIMATOR_NAMES, bounds, count, real, seed

METHODS = ("riga", "fpfh")
MAX_WORKERS = 256
MAX_THREADS = 256
MAX_VOXEL = 1e4


def add_executor_arguments(p: argparse.ArgumentParser) -> None:
    """``--workers N``, ``--ray [ADDRESS]``, ``--ray-send`` and the model options (shared with ``riga map``)."""
    p.add_argument("--method", choices=METHODS, default="riga",
                   help="riga, or fpfh (Open3D FPFH + RANSAC + ICP, the baseline) (default: riga)")
    p.add_argument("--preset", default="indoor", help="a preset name or a YAML config (default: indoor)")
    p.add_argument("--weights", default="default", help="'default', a .safetensors path, or 'none'")
    p.add_argument("--voxel-size", type=real(0.0, MAX_VOXEL), default=None, metavar="M",
                   help=f"voxel size in the scans' units, in {bounds(0.0, MAX_VOXEL)}; 0 keeps every point "
                        "(default: the preset's)")
    p.add_argument("--seed", type=seed, default=0, help="in [0, 2**32) (default 0)")
    p.add_argument("--estimator", choices=ESTIMATOR_NAMES, default=None)
    p.add_argument("--icp", action=argparse.BooleanOptionalAction, default=None)
    p.add_argument("--workers", type=count(1, MAX_WORKERS), default=1, metavar="N",
                   help=f"local processes, each holding one model, in {bounds(1, MAX_WORKERS)} "
                        "(with --ray: the number of actors)")
    p.add_argument("--ray", nargs="?", const="local", default=None, metavar="ADDRESS",
                   help="run on Ray actors: no ADDRESS starts a local instance, 'auto' joins a running "
                        "cluster, or host:port / ray://host:port (needs riga[cluster]); a cluster that does not "
                        "answer within 15 s is an error")
    p.add_argument("--ray-send", choices=("path", "object"), default="path",
                   help="path: workers read scans from shared storage; object: the driver ships them "
                        "through Ray's object store (default: path)")
    p.add_argument("--threads", type=count(1, MAX_THREADS), default=1,
                   help=f"torch threads per worker, in {bounds(1, MAX_THREADS)} (default: 1)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def add_batch_arguments(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    p.add_argument("pairs", metavar="PAIRS", help="folder of scans, 'source target' list, gt.log or pairs.json")
    p.add_argument("--out", required=True, metavar="DIR", help="results.sqlite and <scene>/est.log go here")
    p.add_argument("--pairs", dest="mode", choices=("all", "sequence"), default="all",
                   help="for a folder: every pair (all) or neighbours in id order (sequence)")
    p.add_argument("--scans", metavar="DIR", help="for a gt.log: the folder of its cloud_bin_N fragments")
    p.add_argument("--redo-failed", action="store_true", help="register the pairs stored as failed again")
    p.add_argument("--limit", type=count(1, 10**9), default=None, metavar="K",
                   help="register at most K pending pairs, K in [1, 10**9]")
    add_executor_arguments(p)
    return p
