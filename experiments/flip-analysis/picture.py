"""One flipped object pair before and after verification, as a PNG.

    OMP_NUM_THREADS=1 .venv/bin/python experiments/flip-analysis/picture.py obj-s2-00airplane_0627-2

Rows: the preset's pose (flipped) and the verified pose; columns: two views from the target's
PCA frame (riga.viz.render). The verified pose is the verification's choice with the options
verify_eval.py uses for objects (score `visibility`).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402
from questions import load  # noqa: E402
from verify_eval import candidates  # noqa: E402

from riga.geometry.se3 import transform_points  # noqa: E402
from riga.model.config import RigaConfig  # noqa: E402
from riga.registration.verify import VerifyOptions, verify_hypotheses  # noqa: E402
from riga.viz import render  # noqa: E402


def main() -> None:
    name = sys.argv[1] if len(sys.argv) > 1 else "obj-s2-00airplane_0627-2"
    out = Path(sys.argv[2]) if len(sys.argv) > 2 else common.HERE / "flipped-pair.png"
    rec = next(r for r in load("objects") if str(r["name"]) == name)
    cfg = RigaConfig.preset(str(rec["preset"]))
    cands, tags = candidates(rec, cfg, 3, 0, (180.0,))
    v = verify_hypotheses(cands, rec["src_points"], rec["src_normals"], rec["src_sensor"], rec["tgt_points"],
                          rec["tgt_normals"], rec["tgt_sensor"],
                          VerifyOptions(threshold=cfg.estimator.inlier_threshold, score="visibility"))
    rows = [("preset", rec["T_est"], v.scores[0]), (f"verified ({tags[v.index]})", v.transformation, v.scores[v.index])]
    src, tgt = rec["src_points"], rec["tgt_points"]
    size = (900, 800)
    fs = render._fontsize(size)
    fig = render.new_figure(size, 100)
    centre, frame = render.pca_frame(tgt)
    views = ["top", "oblique-1"]
    gs = fig.add_gridspec(2, 2, left=0.01, right=0.99, bottom=0.07, top=0.9, wspace=0.02, hspace=0.14)
    colors = np.concatenate([np.tile(render.SOURCE_COLOR, (len(src), 1)), np.tile(render.TARGET_COLOR, (len(tgt), 1))])
    for r, (label, T, s) in enumerate(rows):
        rre, rte = common.errors(rec["T_gt"], T)
        for c, view in enumerate(views):
            vname, B = render.view_basis(frame, view)
            ax = fig.add_subplot(gs[r, c])
            xyz = render.project(np.concatenate([transform_points(T, src), tgt]), centre, B)
            render.draw_points(ax, xyz, colors, render._marker_size(len(xyz) * 0.6, 400, 100))
            render._frame_axes(ax, xyz[:, :2])
            ax.set_title(f"{label} · {vname}\nRRE {rre:.1f}°, RTE {rte:.2f}; fitness {s.fitness:.2f}, "
                         f"free space {s.free_space:.2f}", fontsize=fs * 0.8, pad=2)
    render._legend(fig, [("source", render.SOURCE_COLOR, "point"), ("target", render.TARGET_COLOR, "point")], fs)
    fig.suptitle(f"{name}: ModelNet noise protocol, object preset, before / after verification",
                 fontsize=fs * 0.9, y=0.99, va="top")
    render.save_figure(fig, out)
    print(out, out.stat().st_size, "bytes")


if __name__ == "__main__":
    main()
