"""Pictures and statistics of the real training fragments (issue 38, item 1).

    .venv/bin/python experiments/real-posed-training/pictures.py --out docs/img

Writes ``posed-fragment.png`` (a fused HoloLens fragment beside a real 3DMatch fragment, both at
2.5 cm), ``posed-low-overlap-pair.png`` (a 10-30 % fragment pair of the walk, before / after its
ground-truth pose) and prints the plane-share statistic (the share of points within 2 cm of the 3
largest planes, Open3D ``segment_plane``, 2.5 cm voxels) of the walk's fragments against the
3DMatch fragments of the data root and the virtual scanner's.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np


def plane_share(points: np.ndarray, planes: int = 3, distance: float = 0.02) -> float:
    """Share of ``points`` within ``distance`` of the ``planes`` largest RANSAC planes, found one after another."""
    import open3d as o3d

    o3d.utility.random.seed(0)
    rest = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    on = 0
    for _ in range(planes):
        if len(rest.points) < 3:
            break
        _, idx = rest.segment_plane(distance, 3, 1000)
        on += len(idx)
        rest = rest.select_by_index(idx, invert=True)
    return on / len(points)


def threedmatch_fragments(root: Path) -> list[np.ndarray]:
    import torch

    out = []
    for p in sorted((root / "3dmatch" / "fragments" / "7-scenes-redkitchen").glob("cloud_bin_*.pth")):
        out.append(np.asarray(torch.load(p, weights_only=False), dtype=np.float64))  # trusted data (MANIFEST)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/img")
    ap.add_argument("--fragments", type=int, default=12, help="walk fragments in the statistic")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from riga.data import synthetic as S
    from riga.data.posed_fragments import PosedFragmentPairs
    from riga.paths import data_root
    from riga.viz.render import render_pair, save_figure

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    walk = PosedFragmentPairs(split="all", overlap_range=(0.1, 0.3), n=1, seed=0)
    frags3 = threedmatch_fragments(data_root())
    fused = walk.fragment(len(walk.runs) // 2)

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.6), dpi=110)
    for ax, pts, title in ((axes[0], fused, f"HoloLens office, frames {walk.runs[len(walk.runs) // 2][0]}-"
                            f"{walk.runs[len(walk.runs) // 2][-1]} fused ({len(fused)} points)"),
                           (axes[1], frags3[0], f"3DMatch redkitchen fragment 0 ({len(frags3[0])} points)")):
        c = pts - pts.mean(0)
        basis = np.linalg.svd(c, full_matrices=False)[2]
        xy = c @ basis[:2].T
        depth = c @ basis[2]
        ax.scatter(xy[:, 0], xy[:, 1], s=0.4, c=depth, cmap="viridis", linewidths=0)
        ax.set_aspect("equal")
        ax.set_axis_off()
        ax.set_title(title, fontsize=9)
    fig.suptitle("A fused real training fragment beside a real evaluation fragment (2.5 cm voxels, seen along "
                 "the normal of their main plane)", fontsize=10)
    save_figure(fig, out / "posed-fragment.png")

    pair = walk[0]
    fig = render_pair(pair.source.points, pair.target.points, pair.transform, size=(1500, 900),
                      title=f"a real low-overlap training pair of the walk ({pair.overlap:.0%} overlap): "
                            f"before, and under its ground truth")
    save_figure(fig, out / "posed-low-overlap-pair.png")

    walk_all = PosedFragmentPairs(split="all", overlap_range=(0.1, 1.0), n=1, seed=0)
    ks = np.linspace(0, len(walk_all.runs) - 1, min(args.fragments, len(walk_all.runs))).round().astype(int)
    shares = {"HoloLens walk fragments": [plane_share(walk_all.fragment(int(k))) for k in ks],
              "3DMatch redkitchen fragments": [plane_share(f) for f in frags3]}
    synth = [S.make_indoor_pair(seed, overlap_range=(0.3, 1.0)).source.points for seed in range(4)]
    shares["virtual-scanner fragments"] = [plane_share(p) for p in synth]
    print("| fragments | n | plane share (3 planes, 2 cm): min / median / max |")
    print("|---|---:|---|")
    for name, v in shares.items():
        print(f"| {name} | {len(v)} | {min(v):.2f} / {np.median(v):.2f} / {max(v):.2f} |")
    print(f"\npictures: {out / 'posed-fragment.png'}, {out / 'posed-low-overlap-pair.png'}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
