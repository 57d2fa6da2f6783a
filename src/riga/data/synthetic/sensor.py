"""The virtual depth camera: pinhole intrinsics, the Kinect-v1-like noise model, one scan.

Cameras are OpenCV/Open3D pinholes: x right, y down, z forward; a ``camera_pose`` is the
(4, 4) camera-to-world transform. ``depth`` is the z coordinate in the camera frame (what a
Kinect reports), not the range along the ray.

Noise model (:class:`DepthNoise`), tuned against 50 real Kinect frames of 7-Scenes
(:func:`riga.data.synthetic.calibration.compare_with_real`):

* axial noise ``sigma(z) = a + b (z - z0)^2`` (Nguyen, Izadi & Lovell 2012:
  a = 1.2 mm, b = 1.9 mm/m^2, z0 = 0.4 m), Gaussian, optionally spatially correlated
  (the Kinect block matcher smooths its disparity over a window);
* lateral noise: each ray leaves through a pixel position jittered by a Gaussian of
  ``lateral_px`` pixels but its depth is reported at the nominal pixel;
* disparity quantisation: ``1/z`` is rounded to a lattice of step ``quant_k``
  (so that ``dz ~ quant_k z^2``), then depth is rounded to millimetres like the
  16-bit PNGs. The real 7-Scenes frames sit on exactly such a lattice with
  ``quant_k = 2.897e-3 / m`` (11 mm steps at 2 m, 26 mm at 3 m);
* missing returns: the projector shadow (rays from a projector ``shadow_baseline``
  to the side of the camera that cannot reach the surface point, the main source
  of Kinect holes at depth edges), invalidation near depth discontinuities,
  grazing-angle dropout (probability ramps from 0 at ``grazing_start_deg`` to 1 at
  ``grazing_end_deg``), random single-pixel dropout and random hole blobs (dark or
  specular patches); optional flying pixels at edges; range limits 0.4-4.5 m.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import NamedTuple, Sequence

import numpy as np

from riga.data.synthetic.raycast import as_scene
from riga.errors import InputError
from riga.geometry.cloud import PointCloud
from riga.geometry.se3 import rotate_vectors


# ----------------------------------------------------------------------------- camera


class Intrinsics(NamedTuple):
    """Pinhole intrinsics (pixels). Pixel (u, v) looks along ((u - cx)/fx, (v - cy)/fy, 1)."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def scaled(self, s: float) -> "Intrinsics":
        """The same field of view at ``s`` times the resolution."""
        w, h = max(1, int(round(self.width * s))), max(1, int(round(self.height * s)))
        sx, sy = w / self.width, h / self.height
        return Intrinsics(self.fx * sx, self.fy * sy, (self.cx + 0.5) * sx - 0.5, (self.cy + 0.5) * sy - 0.5, w, h)


#: Kinect v1 depth camera as in 7-Scenes / 3DMatch (the real frames use these numbers).
KINECT = Intrinsics(585.0, 585.0, 320.0, 240.0, 640, 480)


@dataclass(frozen=True)
class DepthNoise:
    """Kinect-v1-like depth noise and missing returns (see the module docstring).

    Set a field to 0 to switch that effect off; :meth:`none` is a perfect sensor
    (range limits only).
    """

    axial_a: float = 0.0012  # m
    axial_b: float = 0.0019  # m / m^2
    axial_z0: float = 0.4  # m
    axial_scale: float = 0.8  # multiplies sigma(z); 0.8 with the smoothing below matches 7-Scenes
    correlation_px: float = 2.0  # std of the Gaussian smoothing of the noise field (pixels); 0 = white
    lateral_px: float = 0.3  # std of the ray jitter (pixels)
    quant_k: float = 2.897e-3  # disparity lattice step on 1/z (1/m); 0 = no quantisation
    quant_phase: float = 0.80  # lattice offset (fraction of a step), fitted to 7-Scenes
    round_mm: bool = True
    min_depth: float = 0.4
    max_depth: float = 4.5
    grazing_start_deg: float = 65.0
    grazing_end_deg: float = 85.0
    shadow_baseline: float = 0.075  # projector offset along camera +x (m); 0 = no shadows
    edge_threshold: float = 0.04  # relative depth jump (dz / z) that is a discontinuity
    edge_px: int = 1  # half-width of the band invalidated around a discontinuity
    edge_drop: float = 0.3  # probability a pixel of that band is invalid
    flying_pixels: float = 0.0  # probability an edge pixel gets a depth between fg and bg
    dropout: float = 0.004  # random single-pixel dropout probability
    blob_px: float = 4.0  # grazing/edge dropouts come in blobs of about this size (pixels); 0 = per pixel
    invalid_right_px: int = 8  # Kinect v1 frames have no depth in their last 8 columns
    holes_per_frame: float = 8.0  # Poisson mean number of hole blobs per 640x480 frame
    hole_radius_px: tuple[float, float] = (4.0, 30.0)

    @classmethod
    def none(cls, min_depth: float = 0.4, max_depth: float = 4.5) -> "DepthNoise":
        """A perfect sensor: no noise, no quantisation, no dropout (range limits kept)."""
        return cls(
            axial_scale=0.0, lateral_px=0.0, quant_k=0.0, round_mm=False, min_depth=min_depth,
            max_depth=max_depth, grazing_start_deg=90.0, grazing_end_deg=90.0, shadow_baseline=0.0,
            edge_drop=0.0, flying_pixels=0.0, dropout=0.0, holes_per_frame=0.0, invalid_right_px=0,
        )

    def sigma(self, z: np.ndarray) -> np.ndarray:
        """Axial noise std (m) at depth ``z`` (m)."""
        z = np.asarray(z, dtype=np.float64)
        return self.axial_scale * (self.axial_a + self.axial_b * (z - self.axial_z0) ** 2)

    def quantize(self, z: np.ndarray) -> np.ndarray:
        """Disparity-lattice quantisation (and millimetre rounding) of depths ``z`` > 0."""
        z = np.asarray(z, dtype=np.float64)
        out = z
        if self.quant_k > 0:
            with np.errstate(divide="ignore", invalid="ignore"):
                n = np.round(1.0 / z / self.quant_k - self.quant_phase)
                out = 1.0 / ((n + self.quant_phase) * self.quant_k)
        if self.round_mm:
            out = np.round(out * 1000.0) / 1000.0
        return out


@dataclass
class Scan:
    """One rendered depth frame.

    Attributes:
        depth: (H, W) float64 depth in metres, 0 where there is no return.
        points: (N, 3) valid points, in ``frame`` ("camera" or "world").
        normals: (N, 3) true surface normals of the mesh, flipped toward the sensor.
        pixels: (N, 2) int (row, column) of each point.
        cos_incidence: (N,) |cos| of the angle between the viewing ray and the surface.
        ranges: (N,) distance from the sensor to each point.
        sensor: (3,) sensor position in ``frame`` (the origin for "camera").
        pose: (4, 4) camera-to-world.
        frame: "camera" or "world".
    """

    depth: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    pixels: np.ndarray
    cos_incidence: np.ndarray
    ranges: np.ndarray
    sensor: np.ndarray
    pose: np.ndarray
    frame: str = "camera"

    def cloud(self) -> PointCloud:
        return PointCloud(self.points, sensor=self.sensor, extra={"true_normals": self.normals})


def _noise_field(rng: np.random.Generator, shape: tuple[int, int], corr_px: float) -> np.ndarray:
    e = rng.standard_normal(shape, dtype=np.float32)
    if corr_px > 0.3:
        from scipy.ndimage import gaussian_filter

        e = gaussian_filter(e, corr_px, mode="reflect")
        # unit variance again: the smoothing kernel's energy is 1 / (4 pi s^2) in 2-D
        e *= math.sqrt(4 * math.pi) * corr_px
    return e


def _smooth_uniform(rng: np.random.Generator, H: int, W: int, scale_px: float) -> np.ndarray:
    """(H, W) values uniform on [0, 1] and spatially correlated over ~``scale_px``."""
    if scale_px < 1.0:
        return rng.random((H, W), dtype=np.float32)
    from scipy.ndimage import zoom
    from scipy.special import ndtr

    h, w = int(math.ceil(H / scale_px)) + 1, int(math.ceil(W / scale_px)) + 1
    g = zoom(rng.standard_normal((h, w), dtype=np.float32), (H / h * (h / (h - 1)) , W / w * (w / (w - 1))), order=1,
             grid_mode=False)[:H, :W]
    if g.shape != (H, W):
        g = np.pad(g, ((0, H - g.shape[0]), (0, W - g.shape[1])), mode="edge")
    g = (g - g.mean()) / max(float(g.std()), 1e-6)
    return ndtr(g).astype(np.float32)


def _holes(rng: np.random.Generator, H: int, W: int, mean: float, rad: tuple[float, float]) -> np.ndarray:
    mask = np.zeros((H, W), dtype=bool)
    n = rng.poisson(mean * (H * W) / (640 * 480))
    for _ in range(int(n)):
        cy, cx = rng.uniform(0, H), rng.uniform(0, W)
        ry, rx = rng.uniform(*rad), rng.uniform(*rad)
        ang = rng.uniform(0, math.pi)
        r = int(math.ceil(max(rx, ry))) + 1
        y0, y1 = max(int(cy) - r, 0), min(int(cy) + r + 1, H)
        x0, x1 = max(int(cx) - r, 0), min(int(cx) + r + 1, W)
        if y0 >= y1 or x0 >= x1:
            continue
        yy, xx = np.mgrid[y0:y1, x0:x1]
        dy, dx = yy - cy, xx - cx
        c, s = math.cos(ang), math.sin(ang)
        a, bb = c * dx + s * dy, -s * dx + c * dy
        mask[y0:y1, x0:x1] |= (a / rx) ** 2 + (bb / ry) ** 2 <= 1.0
    return mask


def _pixel_rays(K: Intrinsics) -> np.ndarray:
    """(H*W, 3) float64 camera-frame ray directions with z = 1 (read-only, memoised per intrinsics)."""
    return _pixel_grid(*(float(x) for x in K))


@functools.lru_cache(maxsize=8)
def _pixel_grid(fx: float, fy: float, cx: float, cy: float, width: float, height: float) -> np.ndarray:
    v, u = np.mgrid[0 : int(height), 0 : int(width)].astype(np.float64)
    d = np.stack([(u - cx) / fx, (v - cy) / fy, np.ones_like(u)], -1).reshape(-1, 3)
    d.setflags(write=False)
    return d


def _rowdot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", a, b)


def scan(
    mesh_or_scene,
    camera_pose: np.ndarray,
    intrinsics: Sequence[float] = KINECT,
    noise: DepthNoise | None = None,
    rng: np.random.Generator | int | None = None,
    frame: str = "camera",
) -> Scan:
    """Render one depth frame of a mesh with the virtual depth camera.

    Args:
        mesh_or_scene: an Open3D TriangleMesh or a :class:`RayScene` (faster when reused).
        camera_pose: (4, 4) camera-to-world (OpenCV axes: x right, y down, z forward).
        intrinsics: (fx, fy, cx, cy, width, height); Kinect v1 by default.
        noise: :class:`DepthNoise` (default Kinect-like); ``DepthNoise.none()`` for exact depth.
        rng: seed or generator for the noise.
        frame: "camera" (points and sensor in the camera frame, sensor at the origin)
            or "world".
    Returns:
        a :class:`Scan` (depth image with 0 = no return, and the valid points with
        their true normals, pixels, incidence and range).
    """
    if frame not in ("camera", "world"):
        raise InputError(f"frame must be 'camera' or 'world', got {frame!r}")
    sc = as_scene(mesh_or_scene)
    K = Intrinsics(*intrinsics)
    nz = DepthNoise() if noise is None else noise
    rng = np.random.default_rng(rng)
    P = np.asarray(camera_pose, dtype=np.float64)
    R, t = P[:3, :3], P[:3, 3]
    H, W = int(K.height), int(K.width)
    ps = K.fx / KINECT.fx  # pixel-unit noise parameters refer to the Kinect's native pixels
    d_cam = _pixel_rays(K)
    if nz.lateral_px > 0:
        d_cam = d_cam.copy()
        jit = rng.standard_normal((2, H * W), dtype=np.float32) * np.float32(nz.lateral_px * ps)
        d_cam[:, 0] += jit[0] / K.fx
        d_cam[:, 1] += jit[1] / K.fy
    d_w = rotate_vectors(R, d_cam).astype(np.float32)
    z_all, n_all = sc.cast(np.broadcast_to(t, d_w.shape), d_w)
    hit = np.isfinite(z_all) & (z_all > 0)
    if hit.all():
        idx = np.arange(H * W)
        z, d, n = z_all.astype(np.float64), d_w, n_all
    else:
        idx = np.flatnonzero(hit)  # hit pixels (flat index)
        z, d, n = z_all[idx].astype(np.float64), d_w[idx], n_all[idx]
    cos_inc = np.abs(_rowdot(n, d)) / np.sqrt(_rowdot(d, d))
    keep = np.ones(len(idx), dtype=bool)
    blob = None
    if nz.grazing_start_deg < 90 or nz.edge_drop > 0:
        blob = _smooth_uniform(rng, H, W, nz.blob_px * ps).reshape(-1)[idx]
    # grazing-angle dropout: probability ramps linearly in angle from start to end
    if nz.grazing_start_deg < 90:
        c0 = math.cos(math.radians(nz.grazing_start_deg))
        g = np.flatnonzero(cos_inc < c0)
        if len(g):
            ang = np.degrees(np.arccos(np.clip(cos_inc[g], 0.0, 1.0)))
            span = max(nz.grazing_end_deg - nz.grazing_start_deg, 1e-6)
            p = np.clip((ang - nz.grazing_start_deg) / span, 0.0, 1.0)
            keep[g[blob[g] < p]] = False
    # projector shadow: the pattern cannot reach the point from the projector
    if nz.shadow_baseline != 0:
        k = np.flatnonzero(keep)
        if len(k):
            dk = d if len(k) == len(d) else d[k]
            zk = z_all if len(k) == len(z_all) else z[k].astype(np.float32)
            proj = (R[:, 0] * nz.shadow_baseline).astype(np.float32)
            # ray from the projector to the surface point: (t + d z) - (t + proj)
            occ = sc.occluded(np.broadcast_to(t + proj, dk.shape), dk * zk[:, None] - proj, tfar=0.995)
            keep[k[occ]] = False
    zimg = np.zeros(H * W)
    zimg[idx] = z
    zimg = zimg.reshape(H, W)
    # axial noise (optionally spatially correlated like the block matcher's output)
    if nz.axial_scale > 0:
        e = _noise_field(rng, (H, W), nz.correlation_px * ps).reshape(-1)[idx]
        zn = z + nz.sigma(z) * e
    else:
        zn = z.copy()
    # depth discontinuities: the Kinect block matcher fails around them
    if nz.edge_drop > 0 or nz.flying_pixels > 0:
        from scipy.ndimage import maximum_filter, minimum_filter

        hit_img = zimg > 0
        zmin = minimum_filter(np.where(hit_img, zimg, np.inf), size=3, mode="nearest")
        zmax = maximum_filter(zimg, size=3, mode="nearest")
        edge = hit_img & (zmax - zmin > nz.edge_threshold * np.minimum(zmin, 10.0))
        if nz.edge_px > 1:
            edge = maximum_filter(edge, size=2 * nz.edge_px - 1)
        e_idx = np.flatnonzero(edge.reshape(-1)[idx])
        if nz.flying_pixels > 0 and len(e_idx):
            fly = e_idx[rng.random(len(e_idx)) < nz.flying_pixels]
            lam = rng.random(len(fly))
            fi = idx[fly]
            zn[fly] = lam * zmin.reshape(-1)[fi] + (1 - lam) * zmax.reshape(-1)[fi]
        if nz.edge_drop > 0 and len(e_idx):
            keep[e_idx[(1.0 - blob[e_idx]) < nz.edge_drop]] = False
    if nz.dropout > 0:
        keep &= rng.random(len(idx)) >= nz.dropout
    if nz.holes_per_frame > 0:
        keep &= ~_holes(rng, H, W, nz.holes_per_frame, (nz.hole_radius_px[0] * ps, nz.hole_radius_px[1] * ps)).reshape(-1)[idx]
    if nz.invalid_right_px > 0:
        keep &= (idx % W) < W - int(round(nz.invalid_right_px * ps))
    zq = nz.quantize(np.where(keep, zn, 1.0))
    keep &= (zq >= nz.min_depth) & (zq <= nz.max_depth) & np.isfinite(zq)
    sel = np.flatnonzero(keep)
    flat, zz = idx[sel], zq[sel]
    depth = np.zeros(H * W)
    depth[flat] = zz
    depth = depth.reshape(H, W)
    pts = _pixel_rays(K)[flat] * zz[:, None]  # reported at the nominal pixel
    nrm = n[sel].astype(np.float64)
    nrm[_rowdot(nrm, d[sel]) > 0] *= -1.0  # face the sensor
    ranges = np.sqrt(_rowdot(pts, pts))
    if frame == "world":
        pts, nrm_out, sensor = rotate_vectors(R, pts) + t, nrm, t.copy()
    else:
        nrm_out, sensor = rotate_vectors(R.T, nrm), np.zeros(3)
    rows, cols = np.divmod(flat, W)
    return Scan(
        depth=depth, points=pts, normals=nrm_out, pixels=np.stack([rows, cols], -1), cos_incidence=cos_inc[sel],
        ranges=ranges, sensor=sensor, pose=P.copy(), frame=frame,
    )
