"""What the two PointNets read: the PPF signatures (RIGA) or an ablation variant (Table 6)."""

from __future__ import annotations

import math

import torch

from riga.geometry.ppf import global_ppf_signature, local_ppf_signature
from riga.model.config import NetworkConfig
from riga.model.frame import Frame

SINUSOIDAL_FREQUENCIES = 8


def local_input_dim(kind: str) -> int:
    return {"ppf": 4, "xyz": 3, "relative-xyz": 3, "xyz+ppf": 7, "relative-xyz+ppf": 7}[kind]


def global_input_dim(kind: str) -> int:
    return {"ppf": 4, "none": 0, "xyz": 3, "relative-xyz": 3, "sinusoidal": 6 * SINUSOIDAL_FREQUENCIES}[kind]


def _scaled_ppf(ppf: torch.Tensor, distance_scale: float) -> torch.Tensor:
    # distance in units of the configured scale, angles in [0, 1]
    return torch.cat([ppf[..., :1] / distance_scale, ppf[..., 1:] / math.pi], dim=-1)


def local_inputs(frame: Frame, cfg: NetworkConfig) -> torch.Tensor:
    """(N', K, D) features of each node's support area; the PPF variant is Eq. 1."""
    kind = cfg.local_input
    parts = []
    sup = frame.points[frame.support_index]
    if kind.startswith("xyz"):
        parts.append(sup)
    if kind.startswith("relative-xyz"):
        parts.append(sup - frame.node_points.unsqueeze(1))
    if kind.endswith("ppf"):
        sig = local_ppf_signature(frame.points, frame.normals, frame.node_index, frame.support_index)
        parts.append(_scaled_ppf(sig, cfg.local_distance_scale))
    return torch.cat(parts, dim=-1)


def global_inputs(frame: Frame, cfg: NetworkConfig) -> torch.Tensor | None:
    """(N', M, D) features of each node's global context; the PPF variant is Eq. 6."""
    kind = cfg.global_input
    nodes = frame.node_points
    if kind == "none":
        return None
    if kind == "ppf":
        sig = global_ppf_signature(nodes, frame.normals[frame.node_index], frame.partner_index)
        return _scaled_ppf(sig, cfg.global_distance_scale)
    if kind == "xyz":
        return nodes.unsqueeze(1)
    if kind == "relative-xyz":
        return nodes[frame.partner_index] - nodes.unsqueeze(1)
    freqs = 2.0 ** torch.arange(SINUSOIDAL_FREQUENCIES, dtype=nodes.dtype, device=nodes.device)
    ang = nodes.unsqueeze(-1) * freqs  # (N', 3, F)
    return torch.cat([ang.sin(), ang.cos()], -1).reshape(len(nodes), 1, -1)
