"""Dense point descriptors from node descriptors (paper Eq. 12)."""

from __future__ import annotations

import torch


def inverse_distance_weights(distances: torch.Tensor, eps: float = 1e-12) -> torch.Tensor:
    """w_i = (1/d_i) / Σ_l (1/d_l) over the k nearest nodes.

    Args:
        distances: (N, k) Euclidean distances of each point to its k nearest nodes.
    Returns:
        (N, k) weights summing to 1. A point that is itself a node takes that node's
        descriptor (its weight tends to 1).
    """
    inv = 1.0 / (distances + eps)
    return inv / inv.sum(-1, keepdim=True)


def interpolate_descriptors(node_desc: torch.Tensor, index: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    """d~_u = Σ_i w^u_i d~_i.

    Args:
        node_desc: (N', c).
        index: (N, k) node indices of each point's nearest nodes.
        weights: (N, k) from :func:`inverse_distance_weights`.
    Returns:
        (N, c) dense point descriptors.
    """
    return (node_desc[index] * weights.unsqueeze(-1)).sum(1)
