"""Holding the virtual scanner against real depth frames: depth statistics of both, compared.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from riga.data.synthetic.cameras import random_camera_pose
from riga.data.synthetic.raycast import as_scene
from riga.data.synthetic.rooms import ROOM_SHELL_TRIANGLES, make_room
from riga.data.synthetic.sensor import DepthNoise, Intrinsics, KINECT, scan
from riga.errors import InputError


# ----------------------------------------------------------------------------- realism check


def load_depth_png(path: str | Path, scale: float = 1000.0, max_valid: float = 10.0) -> np.ndarray:
    """A 16-bit depth PNG (millimetres, 0 = invalid) as float64 metres (0 = invalid)."""
    from PIL import Image

    p = Path(path)
    if not p.is_file():
        raise InputError(f"depth image not found: {p}")
    try:
        d = np.asarray(Image.open(p)).astype(np.float64) / scale
    except Exception as exc:
        raise InputError(f"{p}: cannot read depth image ({exc})") from exc
    if d.ndim != 2:
        raise InputError(f"{p}: expected a single-channel depth image, got shape {d.shape}")
    d[(d > max_valid) | ~np.isfinite(d)] = 0.0
    return d


DEPTH_BINS = (0.75, 1.25, 1.75, 2.25, 2.75, 3.25)


def depth_statistics(depth_m: np.ndarray, intrinsics: Sequence[float] = KINECT, patch: int = 8,
                     bins: Sequence[float] = DEPTH_BINS, half_width: float = 0.25) -> dict:
    """Realism statistics of one depth image (metres, 0 or non-finite = invalid).

    Returns a dict with:
        invalid_fraction: fraction of pixels without depth.
        edge_fraction: fraction of pixels in the depth-edge zone (their 15 x 15 window
            holds valid depths differing by more than max(10 cm, 5 % of depth)).
        invalid_at_edges / invalid_off_edges: invalid fraction inside / outside that zone.
        plane_residual_mm: {bin centre: median over fully valid ``patch`` x ``patch``
            blocks of the RMS distance to their least-squares plane} (mm).
        quant_step_mm: {bin centre: median gap between consecutive distinct depth
            values within ±2 % of the centre} (mm; only where >= 3 values occur).
        quant_k: median of step / z^2 over the bins (1/m).
        depth_p5, depth_p50, depth_p95: depth percentiles of valid pixels (m).
    """
    from scipy.ndimage import maximum_filter, minimum_filter

    K = Intrinsics(*intrinsics)
    d = np.asarray(depth_m, dtype=np.float64)
    valid = np.isfinite(d) & (d > 0)
    H, W = d.shape
    out: dict = {"invalid_fraction": float(1 - valid.mean())}
    zmax = maximum_filter(np.where(valid, d, -np.inf), size=15, mode="nearest")
    zmin = minimum_filter(np.where(valid, d, np.inf), size=15, mode="nearest")
    jump = np.isfinite(zmax) & np.isfinite(zmin) & (zmax - zmin > np.maximum(0.1, 0.05 * np.where(np.isfinite(zmin), zmin, 0)))
    out["edge_fraction"] = float(jump.mean())
    out["invalid_at_edges"] = float((~valid[jump]).mean()) if jump.any() else float("nan")
    out["invalid_off_edges"] = float((~valid[~jump]).mean()) if (~jump).any() else float("nan")
    # local plane fits
    hp, wp = H // patch, W // patch
    dz = d[: hp * patch, : wp * patch].reshape(hp, patch, wp, patch).transpose(0, 2, 1, 3).reshape(hp * wp, patch * patch)
    vv, uu = np.mgrid[0 : hp * patch, 0 : wp * patch].astype(np.float64)
    blk = lambda a: a.reshape(hp, patch, wp, patch).transpose(0, 2, 1, 3).reshape(hp * wp, patch * patch)  # noqa: E731
    U, Vv = blk(uu), blk(vv)
    full = np.all(np.isfinite(dz) & (dz > 0), axis=1)
    res: dict = {}
    if full.any():
        z = dz[full]
        X = np.stack([(U[full] - K.cx) / K.fx * z, (Vv[full] - K.cy) / K.fy * z, z], -1)
        Xc = X - X.mean(1, keepdims=True)
        C = np.einsum("pni,pnj->pij", Xc, Xc) / X.shape[1]
        lam = np.linalg.eigvalsh(C)[:, 0]
        r = np.sqrt(np.maximum(lam, 0)) * 1000
        zc = z.mean(1)
        for c in bins:
            sel = np.abs(zc - c) < half_width
            if sel.sum() >= 20:
                res[float(c)] = float(np.median(r[sel]))
    out["plane_residual_mm"] = res
    steps: dict = {}
    vals = d[valid]
    for c in bins:
        u = np.unique(np.round(vals[np.abs(vals - c) < 0.02 * c] * 1e4) / 1e4)
        if len(u) >= 3:
            steps[float(c)] = float(np.median(np.diff(u)) * 1000)
    out["quant_step_mm"] = steps
    ks = [steps[c] / 1000 / c**2 for c in steps]
    out["quant_k"] = float(np.median(ks)) if ks else float("nan")
    if valid.any():
        out["depth_p5"], out["depth_p50"], out["depth_p95"] = (float(x) for x in np.percentile(d[valid], [5, 50, 95]))
    return out


def _merge_stats(stats: list[dict]) -> dict:
    out: dict = {}
    for key in stats[0]:
        if isinstance(stats[0][key], dict):
            keys = sorted({k for s in stats for k in s[key]})
            out[key] = {k: float(np.nanmedian([s[key][k] for s in stats if k in s[key]])) for k in keys}
        else:
            out[key] = float(np.nanmean([s.get(key, np.nan) for s in stats]))
    return out


def synthetic_frames(n: int = 8, seed: int = 0, noise: DepthNoise | None = None,
                     intrinsics: Sequence[float] = KINECT) -> list[np.ndarray]:
    """``n`` depth images rendered in random rooms from random hand-held-like poses."""
    scene_ss, noise_ss = np.random.SeedSequence(seed).spawn(2)
    rng, nrng = np.random.default_rng(scene_ss), np.random.default_rng(noise_ss)  # noise never moves the cameras
    frames = []
    sc = None
    for i in range(n):
        if i % 2 == 0:
            sc = as_scene(make_room(rng, size_range=(3.0, 6.0)), ROOM_SHELL_TRIANGLES)
        pose, _ = random_camera_pose(sc, rng, intrinsics=intrinsics)
        frames.append(scan(sc, pose, intrinsics, noise, nrng).depth)
    return frames


def compare_with_real(frames_dir: str | Path, n_synthetic: int = 8, seed: int = 0, noise: DepthNoise | None = None,
                      max_frames: int = 50) -> str:
    """A table of :func:`depth_statistics` on real Kinect frames vs synthetic frames.

    ``frames_dir`` holds ``*.depth.png`` (16-bit mm) files, searched recursively.
    Scalars are averaged over frames, per-depth values are medians over frames.
    """
    files = sorted(Path(frames_dir).rglob("*.depth.png"))[:max_frames]
    if not files:
        raise InputError(f"no *.depth.png under {frames_dir}")
    real = _merge_stats([depth_statistics(load_depth_png(f)) for f in files])
    synth = _merge_stats([depth_statistics(d) for d in synthetic_frames(n_synthetic, seed, noise)])
    lines = [f"{'statistic':<28}{'real (' + str(len(files)) + ')':>14}{'synthetic (' + str(n_synthetic) + ')':>18}"]

    def row(name, a, b, fmt="{:.4f}"):
        fa = "-" if a is None or not np.isfinite(a) else fmt.format(a)
        fb = "-" if b is None or not np.isfinite(b) else fmt.format(b)
        lines.append(f"{name:<28}{fa:>14}{fb:>18}")

    for k in ("invalid_fraction", "edge_fraction", "invalid_at_edges", "invalid_off_edges", "depth_p5", "depth_p50", "depth_p95"):
        row(k, real.get(k), synth.get(k), "{:.3f}")
    row("quant_k (1/m)", real["quant_k"], synth["quant_k"], "{:.2e}")
    for c in DEPTH_BINS:
        row(f"quant step @{c:.2f} m (mm)", real["quant_step_mm"].get(c), synth["quant_step_mm"].get(c), "{:.1f}")
    for c in DEPTH_BINS:
        row(f"plane resid @{c:.2f} m (mm)", real["plane_residual_mm"].get(c), synth["plane_residual_mm"].get(c), "{:.2f}")
    return "\n".join(lines)
