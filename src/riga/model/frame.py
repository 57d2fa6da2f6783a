"""One point cloud prepared for the network: nodes, groups and interpolation weights.

Everything here is geometry on the oriented cloud (NumPy, float64), done once per
cloud and outside the network, so it can be timed, cached and tested on its own.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, fields

import numpy as np
import torch
from scipy.spatial import cKDTree

from riga.errors import InputError
from riga.geometry.neighbors import knn, support_areas, vicinities
from riga.geometry.ppf import global_partner_index
from riga.geometry.sampling import farthest_point_sampling
from riga.model.config import MatchingConfig, SamplingConfig


@dataclass
class Frame:
    """Tensors of one cloud. N points, N' nodes, K support, M partners, V vicinity, k interp.

    points, normals: (N, 3); node_index: (N',); support_index/support_mask: (N', K);
    partner_index: (N', M); vicinity_index/vicinity_mask: (N', V);
    interp_index/interp_distance: (N, k) nearest nodes of every point.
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
            if t.is_floating_point():
                out[f.name] = t.to(device=device, dtype=dtype)
            else:
                out[f.name] = t.to(device=device)
        return Frame(**out)


def prepare_frame(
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
    )
