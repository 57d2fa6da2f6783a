"""Draw docs/img/layout.png: riga's packages by layer, and the path of one pair through them.

    .venv/bin/python experiments/tools/layout_picture.py [OUT.png]
"""

from __future__ import annotations

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch  # noqa: E402

# (name, caption, x, y, width) in layer rows, bottom = imported by everything above
BOXES = [
    ("geometry/", "io · cloud · se3 · sampling · neighbors · normals · ppf · overlap", 0.5, 0.5, 11.0),
    ("model/", "config · frame (prepare_frame) · pointnet · attention · matching · riga · weights", 0.5, 2.0, 6.6),
    ("data/", "threedmatch · kitti · modelnet · augment · synthetic/", 7.4, 2.0, 4.1),
    ("registration/", "estimators (one interface) · result · pipeline (Registrator)", 0.5, 3.5, 6.6),
    ("training/", "config · datasets · targets · losses · checkpoint · trainer", 7.4, 3.5, 4.1),
    ("evaluation/", "metrics · baselines · methods → scoring → tables → suites", 0.5, 5.0, 6.6),
    ("viz/", "render · t-SNE · html · report", 7.4, 5.0, 4.1),
    ("cli.py", "riga register | demo | evaluate | benchmark | train | visualize", 0.5, 6.5, 11.0),
]
PATH = [("files", "geometry.io"), ("PointCloud", "geometry.cloud"), ("prepare_frame", "model.frame"),
        ("describe", "model.riga"), ("match", "model.riga"), ("estimator", "registration.estimators"),
        ("RegistrationResult", "registration.result")]


def main(out: str = "docs/img/layout.png") -> None:
    fig, ax = plt.subplots(figsize=(11, 7.2), dpi=110)
    for name, caption, x, y, w in BOXES:
        ax.add_patch(FancyBboxPatch((x, y), w, 1.05, boxstyle="round,pad=0.02", fc="#e8eef7", ec="#34507a"))
        ax.text(x + 0.15, y + 0.7, name, fontsize=12, weight="bold", color="#1d2f4d")
        ax.text(x + 0.15, y + 0.25, caption, fontsize=8.5, color="#333333")
    # the path of one pair, left to right, above the boxes it passes through
    width = [0.1 * len(label) + 0.3 for label, _ in PATH]
    gap = (11.0 - sum(width)) / (len(PATH) - 1)
    left = 0.5
    for i, ((label, where), w) in enumerate(zip(PATH, width)):
        x = left + w / 2
        ax.text(x, 8.05, label, ha="center", va="center", fontsize=9,
                bbox=dict(boxstyle="round,pad=0.25", fc="#fff4d6", ec="#b8860b"))
        ax.text(x, 7.65, where, ha="center", va="center", fontsize=7, color="#8a6508")
        if i:
            ax.add_patch(FancyArrowPatch((left - gap + 0.05, 8.05), (left - 0.05, 8.05), arrowstyle="-|>",
                                         mutation_scale=12, color="#b8860b"))
        left += w + gap
    ax.text(0.5, 8.6, "one pair of clouds, one way:", fontsize=10, color="#8a6508")
    ax.text(0.5, -0.25, "a package imports only packages drawn below it (training also calls registration's "
            "estimators, evaluation also training's targets)", fontsize=9, color="#555555")
    ax.set_xlim(0, 12)
    ax.set_ylim(-0.5, 9)
    ax.axis("off")
    fig.tight_layout()
    fig.savefig(out)


if __name__ == "__main__":
    main(*sys.argv[1:])
