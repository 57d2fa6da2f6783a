"""What a picture of a registration says about it, shared by the PNG (:mod:`riga.viz.report`)
and HTML (:mod:`riga.viz.html`) views: the inlier threshold to colour by, the title line, and
the t-SNE colours of the described points."""

from __future__ import annotations

import numpy as np

from riga.errors import InputError
from riga.viz.render import as_transform
from riga.viz.tsne import TSNE_POINTS, tsne_colors


def inlier_threshold(result, threshold: float | None) -> float:
    """The inlier threshold to colour by: the caller's, else the one the result was scored with
    (``info["inlier_threshold"]``), else its preset's, else the indoor preset's."""
    from riga.errors import RigaError
    from riga.config import RigaConfig

    if threshold is not None:
        return float(threshold)
    if "inlier_threshold" in result.info:
        return float(result.info["inlier_threshold"])
    try:
        return float(RigaConfig.preset(result.info.get("config", "indoor")).estimator.inlier_threshold)
    except RigaError:  # a custom config's name is no preset
        return float(RigaConfig.preset("indoor").estimator.inlier_threshold)


def result_title(result, gt_transform) -> str:
    """One line: estimator, inliers, fitness, success and, with ``gt_transform``, RRE / RTE."""
    parts = [f"{result.estimator}", f"{result.num_inliers}/{result.num_correspondences} inliers",
             f"fitness {result.fitness:.2f}", "success" if result.success else "NOT successful"]
    if gt_transform is not None:
        from riga.geometry.se3 import rotation_angle

        T = as_transform(gt_transform, "ground-truth transform")
        D = np.linalg.inv(T) @ result.transformation
        parts.append(f"vs ground truth: RRE {np.rad2deg(rotation_angle(D[:3, :3])):.2f} deg, "
                     f"RTE {np.linalg.norm(result.transformation[:3, 3] - T[:3, 3]):.3f}")
    return " · ".join(parts)



def result_tsne_colors(result, seed: int = 0, max_points: int = TSNE_POINTS, which: str = "point_desc"):
    """(src_points, tgt_points, rgb_src, rgb_tgt) of the described points of ``result``."""
    sd, td = result.source_descriptors, result.target_descriptors
    if sd is None or td is None:
        raise InputError("the result carries no descriptors: register with keep_descriptors=True")
    if which not in ("point_desc", "point_desc_proj"):
        raise InputError(f"which must be point_desc or point_desc_proj, got {which!r}")
    rgb_s, rgb_t = tsne_colors(getattr(sd, which), getattr(td, which), seed=seed, max_points=max_points)
    return result.source.points[sd.point_rows], result.target.points[td.point_rows], rgb_s, rgb_t
