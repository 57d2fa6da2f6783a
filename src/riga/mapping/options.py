"""The flags of ``riga map`` (standard library only, like :mod:`riga.batch.options`)."""

from __future__ import annotations

import argparse

from riga.argtypes import bounds, real

MAX_MAP_VOXEL = 1e3


def add_map_arguments(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    from riga.batch.options import add_executor_arguments

    p.add_argument("scans", nargs="+", metavar="SCANS", help="scan files in sequence order, or one folder")
    p.add_argument("--out", required=True, metavar="DIR", help="poses, trajectory.log, map.ply, map.png go here")
    p.add_argument("--loops", default="auto",
                   help="loop-closure candidates: auto (all up to 15 scans, else spatial:3), all, none, "
                        "window:K (up to K apart, K >= 1 an integer), spatial:R (centroids within R > 0 m "
                        "under odometry)")
    p.add_argument("--map-voxel", type=real(0.0, MAX_MAP_VOXEL, lo_open=True), default=0.025, metavar="M",
                   help=f"voxel of the merged map and of the edges' information matrices, in "
                        f"{bounds(0.0, MAX_MAP_VOXEL, lo_open=True)} and below a tenth of the largest scan's extent "
                        "(default 0.025)")
    p.add_argument("--sensors", metavar="FILE",
                   help="text file, one 'x y z' line per scan: its sensor position in its own frame "
                        "(default: each scan's origin)")
    p.add_argument("--html", metavar="FILE", help="also an interactive view (riga.viz.save_map_html)")
    add_executor_arguments(p)
    return p
