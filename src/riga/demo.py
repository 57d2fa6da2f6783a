"""``riga demo``: a registration on built-in data, checked against the known pose.

The pair is made by riga's own virtual scanner (:mod:`riga.data.synthetic`), so it
needs no download. The source is then turned by a large random rotation (≥ 120°) and
moved, with its sensor, so the registration has to work for any rotation.

With trained weights for the preset, the two clouds are two different partial scans.
Without them (untrained weights only prove invariance, not matching skill), the target
is an exact moved copy of the source, which invariant descriptors register exactly.
"""

from __future__ import annotations

import numpy as np

from riga.data.pair import RegistrationPair
from riga.geometry.se3 import axis_angle_to_matrix, make_transform, rotation_angle
from riga.model.weights import shipped_weights


def large_motion(rng: np.random.Generator, min_angle_deg: float = 120.0, max_translation: float = 1.0) -> np.ndarray:
    """A (4, 4) rigid motion whose rotation angle is at least ``min_angle_deg``."""
    axis = rng.normal(size=3)
    angle = np.radians(rng.uniform(min_angle_deg, 180.0))
    return make_transform(axis_angle_to_matrix(axis, angle), rng.uniform(-max_translation, max_translation, 3))


def demo_pair(preset: str, seed: int, trained: bool) -> tuple[RegistrationPair, str]:
    from riga.data import synthetic

    if preset == "object":
        pair = synthetic.make_object_pair(seed)
        what = "two partial views of a procedural object (unit sphere)"
    else:
        pair = synthetic.make_indoor_pair(seed)
        what = "two fused depth-camera fragments of a procedural room (2.5 cm voxels)"
    if not trained:
        pair = RegistrationPair(pair.source, pair.source, np.eye(4), 1.0, pair.name + "-copy")
        what = f"{what}, reduced to the source and an exact moved copy of it (no trained weights shipped)"
    rng = np.random.default_rng(seed + 1)
    M = large_motion(rng)
    moved = pair.source.transformed(M)  # the sensor moves along, as a real re-scan would
    pair = RegistrationPair(moved, pair.target, pair.transform @ np.linalg.inv(M), pair.overlap, pair.name)
    return pair, what


def run_demo(preset: str = "indoor", weights="default", seed: int = 0, estimator: str | None = None) -> dict:
    from riga import validate
    from riga.errors import InputError
    from riga.evaluation.metrics import relative_rotation_error, relative_translation_error, rmse_rms
    from riga.config import RigaConfig
    from riga.pipeline import register

    seed = validate.seed(seed, "seed")
    if preset not in ("indoor", "object"):
        raise InputError(f"the demo has an indoor and an object pair, not {preset!r}")
    if weights == "default":
        weights = shipped_weights(preset)
    pair, what = demo_pair(preset, seed, trained=weights is not None)
    result = register(pair.source, pair.target, preset=preset, weights=weights, seed=seed, estimator=estimator,
                      voxel_size=0.0)
    T, G = result.transformation, pair.transform
    est = RigaConfig.preset(preset).estimator
    bar = 2 * est.inlier_threshold  # indoor: 0.2 m, 3DMatch's registration-recall bar
    rre = float(relative_rotation_error(G[:3, :3], T[:3, :3]))
    rte = float(relative_translation_error(G[:3, 3], T[:3, 3]))
    rmse = float(rmse_rms(pair.source.points, G, T))
    angle = np.degrees(rotation_angle(G[:3, :3]))
    lines = [
        f"riga demo ({preset} preset, weights: {weights or 'untrained'})",
        f"pair: {what}",
        f"      {len(pair.source)} source / {len(pair.target)} target points, source rotated by {angle:.1f} deg",
        f"correspondences: {result.num_correspondences}, inliers: {result.num_inliers} within "
        f"{est.inlier_threshold:g} (success indicator: {result.success}; a hint that asks for at least "
        f"{est.min_inliers}, docs/results.md)",
        *_second_pose_lines(result, RigaConfig.preset(preset).policies.second_pose.below),
        f"errors against the known pose: RRE {rre:.3f} deg, RTE {rte:.4f} m, RMSE {rmse:.4f} "
        f"({'registered' if rmse < bar else 'NOT registered'}: RMSE {'<' if rmse < bar else '>='} {bar:g})",
        f"time: description {result.timings.description_s:.2f} s + registration "
        f"{result.timings.registration_s:.2f} s",
        "estimated transformation (source -> target):",
        *("  " + " ".join(f"{v: .5f}" for v in row) for row in T),
    ]
    return {"preset": preset, "pair": what, "rre_deg": rre, "rte": rte, "rmse": rmse,
            "rotation_deg": float(angle), "result": result.to_json(), "text": "\n".join(lines)}


def _second_pose_lines(result, below: int) -> list[str]:
    """What ``policies.second_pose`` did, in one line (none when it did not run)."""
    second = result.info.get("fpfh_pose") or {}
    if not second.get("estimated"):
        return []
    kept = "FPFH's pose kept" if second["chosen"] else "RIGA's pose kept"
    return [f"second pose from FPFH matches (RIGA's pose had {second['riga_inliers']} < {below} inliers): {kept}, "
            f"{result.timings.stages.get('fpfh_pose_s', 0.0):.2f} s"]
