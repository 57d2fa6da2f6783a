"""What the PointNets read: the PPF signatures (RIGA) or an ablation variant (Table 6), and
Ψf's per-point PPFs (``network.point_features``)."""

from __future__ import annotations

import math

import torch

from riga.errors import InputError
from riga.geometry.ppf import global_ppf_signature, local_ppf_signature, nearest_partner_index, sign_free_features
from riga.config import NetworkConfig
from riga.model.frame import Frame

SINUSOIDAL_FREQUENCIES = 8


def ppf_dim(encoding: str = "signed") -> int:
    """Width of one encoded PPF: 4 (the paper's distance + three angles) or 5 (sign-free)."""
    return 5 if encoding == "sign-free" else 4


def local_input_dim(kind: str, encoding: str = "signed") -> int:
    p = ppf_dim(encoding)
    return {"ppf": p, "xyz": 3, "relative-xyz": 3, "xyz+ppf": 3 + p, "relative-xyz+ppf": 3 + p}[kind]


def global_input_dim(kind: str, encoding: str = "signed") -> int:
    return {"ppf": ppf_dim(encoding), "none": 0, "xyz": 3, "relative-xyz": 3,
            "sinusoidal": 6 * SINUSOIDAL_FREQUENCIES}[kind]


def encode_ppf(ppf: torch.Tensor, distance_scale: float, encoding: str = "signed") -> torch.Tensor:
    """What a PointNet reads of (..., 4) PPFs: the distance in units of ``distance_scale``,
    angles / π; ``encoding`` "sign-free" first makes them blind to the normals' signs
    (:func:`~riga.geometry.ppf.sign_free_features`, 5 wide)."""
    if encoding == "sign-free":
        f = sign_free_features(ppf)
        return torch.cat([f[..., :1] / distance_scale, f[..., 1:4] / math.pi, f[..., 4:]], dim=-1)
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
        parts.append(encode_ppf(sig, cfg.local_distance_scale, cfg.ppf_encoding))
    return torch.cat(parts, dim=-1)


def structural_partners(frame: Frame, cfg: NetworkConfig) -> torch.Tensor:
    """(N', M) long: the nodes each node's structural descriptor reads: the frame's partners
    (``network.structural_neighbors`` 0), else each node's k nearest nodes."""
    if cfg.structural_neighbors == 0:
        return frame.partner_index
    nodes = frame.node_points
    return nearest_partner_index(nodes, min(cfg.structural_neighbors, len(nodes) - 1))


def global_inputs(frame: Frame, cfg: NetworkConfig) -> torch.Tensor | None:
    """(N', M, D) features of each node's global context; the PPF variant is Eq. 6."""
    kind = cfg.global_input
    nodes = frame.node_points
    if kind == "none":
        return None
    if kind == "ppf":
        return _node_signature(frame, cfg, structural_partners(frame, cfg))
    if kind == "xyz":
        return nodes.unsqueeze(1)
    if kind == "relative-xyz":
        return nodes[structural_partners(frame, cfg)] - nodes.unsqueeze(1)
    freqs = 2.0 ** torch.arange(SINUSOIDAL_FREQUENCIES, dtype=nodes.dtype, device=nodes.device)
    ang = nodes.unsqueeze(-1) * freqs  # (N', 3, F)
    return torch.cat([ang.sin(), ang.cos()], -1).reshape(len(nodes), 1, -1)


def neighborhood_inputs(frame: Frame, cfg: NetworkConfig) -> torch.Tensor | None:
    """(N', k, D) PPFs of each node to its ``network.neighborhood_nodes`` nearest nodes, what
    Ψn reads (Eq. 6's signature over a local partner set), or None when Ψn is off."""
    k = cfg.neighborhood_nodes
    if k == 0:
        return None
    return _node_signature(frame, cfg, nearest_partner_index(frame.node_points, min(k, len(frame.node_points) - 1)))


def _node_signature(frame: Frame, cfg: NetworkConfig, partners: torch.Tensor) -> torch.Tensor:
    """(N', M, D) encoded PPFs of each node to its (N', M) ``partners`` (Eq. 6)."""
    sig = global_ppf_signature(frame.node_points, frame.normals[frame.node_index], partners)
    return encode_ppf(sig, cfg.global_distance_scale, cfg.ppf_encoding)


def point_inputs(frame: Frame, cfg: NetworkConfig) -> torch.Tensor:
    """(N, kf, D) PPFs of every point w.r.t. its ``sampling.point_neighbors`` nearest points,
    what Ψf reads (``network.point_features`` "interpolated+ppf")."""
    idx = frame.point_neighbor_index
    if idx is None:
        raise InputError("network.point_features 'interpolated+ppf' needs frames grouped with "
                         "sampling.point_neighbors > 0")
    rows = torch.arange(len(frame.points), device=idx.device)
    sig = local_ppf_signature(frame.points, frame.normals, rows, idx)
    return encode_ppf(sig, cfg.point_distance_scale, cfg.ppf_encoding)
