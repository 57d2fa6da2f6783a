"""One point cloud prepared for the network, in one call: :func:`prepare_frame`.

    cloud (user's points) -> preprocess: checks, voxel downsampling, oriented normals
                          -> group: FPS nodes, support areas, vicinities, partners, interpolation
                          -> PreparedFrame (NumPy float64 geometry + the network's Frame tensors)

Everything here is geometry on the cloud, done once per cloud and outside the network, so
it can be timed, cached and tested on its own. The pipeline, the trainer and the studies
all call :func:`prepare_frame`; the two stages stay public for tests that need one alone.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass, field, fields

import numpy as np
import torch
from scipy.spatial import cKDTree

from riga.errors import InputError
from riga.geometry.cloud import PointCloud
from riga.geometry.neighbors import knn, support_areas, vicinities
from riga.geometry.normals import check_not_degenerate, normals_and_spacing, orient_normals
from riga.geometry.ppf import global_partner_index
from riga.geometry.sampling import farthest_point_sampling, grid_rows
from riga.config import MatchingConfig, RigaConfig, SamplingConfig


@dataclass
class Frame:
    """Tensors of one cloud. N points, N' nodes, K support, M partners, V vicinity, k interp.

    points, normals: (N, 3); node_index: (N',); support_index/support_mask: (N', K);
    partner_index: (N', M); vicinity_index/vicinity_mask: (N', V);
    interp_index/interp_distance: (N, k) nearest nodes of every point;
    point_neighbor_index: (N, kf) nearest other points of every point, or None
    (``sampling.point_neighbors``: only the per-point PPF features read it).
    """

    points: torch.Tensor
    normals: torch.Tensor
    node_index: torch.Tensor
    support_index: torch.Tensor
    support_mask: torch.Tensor
    partner_index: torch.Tensor
    vicinity_index: torch.Tensor
    vicinity_mask: torch.Tensor
    interp_index: torch.Tensor
    interp_distance: torch.Tensor
    point_neighbor_index: torch.Tensor | None = None

    @property
    def num_nodes(self) -> int:
        return int(self.node_index.shape[0])

    @property
    def node_points(self) -> torch.Tensor:
        return self.points[self.node_index]

    def to(self, device=None, dtype=None) -> "Frame":
        out = {}
        for f in fields(self):
            t = getattr(self, f.name)
            if t is None:
                out[f.name] = None
            elif t.is_floating_point():
                out[f.name] = t.to(device=device, dtype=dtype)
            else:
                out[f.name] = t.to(device=device)
        return Frame(**out)


def point_neighbors(points: np.ndarray, k: int, tree: cKDTree | None = None) -> np.ndarray:
    """(N, k) rows of the k nearest *other* points of every point, ties broken by row (so a
    moved copy gets the same rows; :func:`~riga.geometry.neighbors.knn`). Clouds with k or
    fewer points repeat their last neighbour."""
    pts = np.asarray(points, dtype=np.float64)
    n = len(pts)
    kk = min(k + 1, n)
    # a voxel grid has whole shells of equidistant points at the cut (18 within √2 spacings on a
    # cubic grid): fetch enough beyond k that the shell is complete and ties go by row
    _, idx = knn(pts, pts, kk, tree, extra=k + 8)
    rows = np.arange(n)[:, None]
    # drop the point itself; when duplicates of it push it out of the k + 1, drop the last
    order = np.argsort(idx == rows, axis=1, kind="stable")  # self to the end, others in order
    idx = np.take_along_axis(idx, order, 1)[:, : kk - 1]
    if idx.shape[1] == 0:
        idx = rows.copy()
    if idx.shape[1] < k:
        idx = np.concatenate([idx, np.repeat(idx[:, -1:], k - idx.shape[1], 1)], 1)
    return idx.astype(np.int64)


def with_point_neighbors(frame: Frame, k: int) -> Frame:
    """``frame`` with :attr:`Frame.point_neighbor_index` for ``k`` neighbours (k = 0: none).
    The pair pool stores frames without it; it is recomputed on load (tens of ms)."""
    if k <= 0:
        return dataclasses.replace(frame, point_neighbor_index=None)
    if frame.point_neighbor_index is not None and frame.point_neighbor_index.shape[1] == k:
        return frame
    idx = point_neighbors(frame.points.detach().cpu().double().numpy(), k)
    return dataclasses.replace(frame, point_neighbor_index=torch.as_tensor(idx, device=frame.points.device))


def group(
    points: np.ndarray,
    normals: np.ndarray,
    sampling: SamplingConfig,
    matching: MatchingConfig,
    seed: int = 0,
    dtype: torch.dtype = torch.float32,
    name: str = "cloud",
) -> Frame:
    """Sample nodes (FPS), group support areas and vicinities, find interpolation neighbours.

    With fewer points than ``sampling.num_nodes`` every point becomes a node (a warning
    says so); with fewer than ``sampling.min_points`` the cloud is refused.

    Args:
        points: (N, 3) float64; normals: (N, 3) oriented unit normals.
        seed: chooses the FPS start row and the random subsets of large support areas.
            Both depend only on row indices, so a moved copy gets identical choices.
    """
    pts = np.asarray(points, dtype=np.float64)
    nrm = np.asarray(normals, dtype=np.float64)
    n = len(pts)
    if n < sampling.min_points:
        raise InputError(f"{name} has {n} points; at least {sampling.min_points} are needed")
    num_nodes = sampling.num_nodes
    if n < num_nodes:
        warnings.warn(f"{name} has only {n} points: using all of them as nodes instead of {num_nodes}")
        num_nodes = n
    rng = np.random.default_rng(seed)
    start = int(rng.integers(n))
    priority = rng.random(n)
    node_index = farthest_point_sampling(pts, num_nodes, start_index=start)
    tree = cKDTree(pts)
    support = support_areas(pts, node_index, sampling.support_radius, sampling.support_points, priority, tree)
    vic = vicinities(pts, pts[node_index], sampling.vicinity_points)
    dist, idx = knn(pts, pts[node_index], matching.interpolation_k)
    partners = global_partner_index(num_nodes, sampling.global_partners)
    neighbors = point_neighbors(pts, sampling.point_neighbors, tree) if sampling.point_neighbors > 0 else None
    return Frame(
        points=torch.as_tensor(pts, dtype=dtype),
        normals=torch.as_tensor(nrm, dtype=dtype),
        node_index=torch.as_tensor(node_index),
        support_index=torch.as_tensor(support.index),
        support_mask=torch.as_tensor(support.mask),
        partner_index=partners,
        vicinity_index=torch.as_tensor(vic.index),
        vicinity_mask=torch.as_tensor(vic.mask),
        interp_index=torch.as_tensor(idx),
        interp_distance=torch.as_tensor(dist, dtype=dtype),
        point_neighbor_index=None if neighbors is None else torch.as_tensor(neighbors),
    )


@dataclass
class PreparedCloud:
    """A cloud after preprocessing (for RIGA, or a baseline's own).

    rows: (N,) rows of the user's input cloud that were kept; points/normals: (N, 3) float64;
    sensor: (3,) or None; spacing: (N,) each point's distance to its nearest other point, where
    the normals' neighbour query found it (None for normals from the file).
    """

    rows: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    sensor: np.ndarray | None
    spacing: np.ndarray | None = field(default=None, kw_only=True)


def check_units(points: np.ndarray, cfg: SamplingConfig, name: str) -> None:
    """Refuse clouds whose point spacing says they are in other units than the preset.

    If the median distance to the nearest neighbour exceeds half the support radius, a
    support area holds about one point and every descriptor is meaningless; this is what
    a cloud in millimetres with a metre preset looks like.
    """
    sample = points[:: max(1, len(points) // 2000)]
    d, _ = cKDTree(points).query(sample, k=2)
    spacing = float(np.median(d[:, 1]))
    if spacing > 0.5 * cfg.support_radius:
        extent = float(np.ptp(points, axis=0).max())
        if 1.0 <= extent / cfg.support_radius <= 300.0:  # the size fits the preset's units: too few points
            raise InputError(
                f"{name}: too sparse for this preset: {len(points)} points over an extent of {extent:.4g} "
                f"have a median spacing of {spacing:.4g}, more than half the support radius "
                f"{cfg.support_radius:g}; give a denser cloud"
            )
        raise InputError(
            f"{name}: median point spacing {spacing:.4g} is larger than half the support radius "
            f"{cfg.support_radius:g} (cloud extent {extent:.4g}); the cloud is in other units than the "
            "preset expects (metres for indoor/outdoor, unit sphere for object) or far too sparse"
        )


def preprocess(cloud: PointCloud, cfg: SamplingConfig, name: str = "cloud", use_file_normals: bool = False,
               seed: int = 0) -> PreparedCloud:
    """Voxel-downsample, check, and estimate + orient normals (see :mod:`riga.geometry.normals`).

    Normals from the file (``use_file_normals``) are used as they are. The sensor defaults to the cloud's own origin (right for scanner output and 3DMatch
    fragments) under the ``sensor`` rule; the ``centroid`` rule needs no sensor.
    """
    if len(cloud) == 0:
        raise InputError(f"{name} contains no points")
    if not np.all(np.isfinite(cloud.points)):
        raise InputError(f"{name} has non-finite coordinates")
    if len(cloud) < cfg.min_points:
        raise InputError(f"{name} has only {len(cloud)} points; at least {cfg.min_points} are needed")
    check_not_degenerate(cloud.points, name)
    rows = grid_rows(cloud.points, cfg.voxel_size, cfg.resample)
    if cfg.max_points is not None and len(rows) > cfg.max_points:
        rng = np.random.default_rng(seed)
        rows = np.sort(rng.choice(rows, cfg.max_points, replace=False))
    pts = cloud.points[rows]
    if len(pts) < cfg.min_points:
        raise InputError(
            f"{name} has {len(pts)} points after voxel downsampling at {cfg.voxel_size:g}; "
            f"at least {cfg.min_points} are needed (use a smaller --voxel-size)"
        )
    check_units(pts, cfg, name)
    if use_file_normals and cloud.normals is not None:
        normals = cloud.normals[rows]
        norm = np.linalg.norm(normals, axis=1, keepdims=True)
        if not np.all(np.isfinite(normals)) or np.any(norm < 1e-6):
            raise InputError(f"{name}: the normals in the file are not all finite and non-zero")
        normals = normals / norm  # trusted as oriented by whoever made the file
        spacing = None
    else:
        normals, spacing = normals_and_spacing(pts, k=cfg.normal_k, radius=cfg.normal_radius)
        normals = orient_normals(pts, normals, cfg.normal_orientation, cloud.sensor)
    return PreparedCloud(rows=rows, points=pts, normals=normals, sensor=cloud.sensor, spacing=spacing)


@dataclass
class PreparedFrame(PreparedCloud):
    """A cloud ready for the network: the :class:`PreparedCloud` (float64 geometry that pose
    estimation and ICP use) and ``frame``, the network's :class:`Frame` of the same points
    (float64 tensors on the CPU until ``frame.to``)."""

    frame: Frame


def preprocess_seeded(cfg: SamplingConfig) -> bool:
    """Whether :func:`preprocess` depends on its seed (only through the subset above
    ``max_points``); if not, one preprocessing serves every node sampling of a cloud."""
    return cfg.max_points is not None


def prepare_frame(cloud: PointCloud, config: RigaConfig, name: str = "cloud", use_file_normals: bool = False,
                  seed: int = 0, prep: PreparedCloud | None = None) -> PreparedFrame:
    """Preprocess ``cloud`` (:func:`preprocess`) and group it (:func:`group`) under ``config``'s
    sampling and matching settings. ``seed`` chooses the random subset above ``max_points``,
    the FPS start and the support subsets; all depend on rows only, so a moved copy of the
    cloud gets the same choices. ``prep``: this cloud's :func:`preprocess` under the same
    settings, done before (restarts reuse it where :func:`preprocess_seeded` is false)."""
    if prep is None:
        prep = preprocess(cloud, config.sampling, name, use_file_normals, seed)
    frame = group(prep.points, prep.normals, config.sampling, config.matching, seed, torch.float64, name)
    return PreparedFrame(prep.rows, prep.points, prep.normals, prep.sensor, frame, spacing=prep.spacing)
