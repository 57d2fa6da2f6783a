"""Relative poses of unposed real views, labelled by two independent registrations that agree.

    .venv/bin/python experiments/tuning-sets/self_labelled_pairs.py [--folder pcl-pairwise-kinect ...] [--out labels.json]

For every pair of clouds in each folder of ``train-real/`` (never ``3dmatch/`` or ``rgbd/``), RIGA
(``indoor``, 3 restarts) and FPFH + SC² each register the pair, ICP refines both poses at
10, 5 and 2 cm on 2 cm voxels, and the pair keeps a label only when the two refined poses agree
(RMS distance over the source points below ``--agree`` metres). The overlap under the label is
printed beside it. Such pairs are seen from different viewpoints, with their own occlusions,
which crops of one view (``data.kind: real-crops``) are not. The file ``--out`` writes is the
labels file of ``data.kind: real-views`` (paths relative to train-real/); the shipped one,
``src/riga/data/train_real_views.json``, is ``--folder pcl-pairwise-kinect pcl-grabber-kinect
pcl-room-scans``. Nothing here trains; it writes the labels.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import warnings
from pathlib import Path

import numpy as np


def main(argv: list[str] | None = None) -> int:
    from riga.evaluation.baselines import fpfh_sc2
    from riga.geometry.io import load_cloud
    from riga.geometry.normals import estimate_normals
    from riga.geometry.overlap import overlap_ratio
    from riga.geometry.sampling import voxel_downsample
    from riga.geometry.se3 import point_distances
    from riga.paths import data_root
    from riga.registration.estimators import refine_icp
    from riga.pipeline import Registrator

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--folder", nargs="+", default=["pcl-pairwise-kinect"], help="folders of train-real/")
    ap.add_argument("--data-root", type=Path, default=None, help="real-data folder (default $RIGA_DATA or ../shared/data)")
    ap.add_argument("--agree", type=float, default=0.005, help="largest RMS distance between the two poses (m)")
    ap.add_argument("--out", type=Path, default=None, help="write the agreed labels here (JSON)")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    root = (args.data_root or data_root()) / "train-real"
    reg = Registrator("indoor", restarts=3)
    labels, tried = [], 0
    print("| source | target | RIGA inliers | poses apart (m) | overlap (3 cm) | label |\n|---|---|---:|---:|---:|---|")
    for name in args.folder:
        folder = root / name
        files = sorted(p for p in folder.iterdir() if p.suffix.lower() in (".pcd", ".ply")) if folder.is_dir() else []
        if len(files) < 2:
            raise SystemExit(f"{folder}: needs at least two .pcd or .ply clouds")
        clouds = [load_cloud(p) for p in files]
        voxels = [c.points[voxel_downsample(c.points, 0.02)] for c in clouds]  # ICP's clouds, once per file
        normals: dict[int, np.ndarray] = {}
        for a, b in itertools.combinations(range(len(files)), 2):
            tried += 1
            s, t = clouds[a], clouds[b]
            sv, tv = voxels[a], voxels[b]
            if b not in normals:
                normals[b] = estimate_normals(tv)
            tn = normals[b]
            riga = reg.register(s, t)
            poses = [refine_icp(sv, tv, tn, T, (0.1, 0.05, 0.02))
                     for T in (riga.transformation, fpfh_sc2(s, t).transformation)]
            d = point_distances(poses[0], poses[1], sv)
            apart = float(np.sqrt(np.mean(d * d)))
            ov = overlap_ratio(sv, tv, poses[0], 0.03)
            ok = apart < args.agree
            print(f"| {name}/{files[a].name} | {files[b].name} | {riga.num_inliers} | {apart:.4f} | {ov:.2f} | "
                  f"{'kept' if ok else 'dropped'} |", flush=True)
            if ok:
                labels.append({"source": f"{name}/{files[a].name}", "target": f"{name}/{files[b].name}",
                               "transform": poses[0].tolist(), "poses_apart_m": round(apart, 6),
                               "overlap": round(ov, 3)})
    if args.out:
        made_by = f"experiments/tuning-sets/self_labelled_pairs.py --folder {' '.join(args.folder)} --agree {args.agree:g}"
        args.out.write_text(json.dumps({"made_by": made_by, "agree_m": args.agree, "pairs": labels}, indent=1))
    print(f"{len(labels)} of {tried} pairs labelled", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
