"""PointNets Ψg and Ψs (paper Eq. 4 and 7): shared per-point MLP, masked max-pool
(optionally max and mean)."""

from __future__ import annotations

import torch
from torch import nn


class MaskedInstanceNorm(nn.Module):
    """Instance norm over the points of each set, ignoring padded slots.

    x: (B, K, C), mask: (B, K) bool. Statistics per set and channel over valid points,
    so padding (which repeats a member) never changes the result.
    """

    def __init__(self, channels: int, eps: float = 1e-5):
        super().__init__()
        self.eps = eps
        self.weight = nn.Parameter(torch.ones(channels))
        self.bias = nn.Parameter(torch.zeros(channels))

    def forward(self, x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        m = mask.unsqueeze(-1).to(x.dtype)
        count = m.sum(1, keepdim=True).clamp_min(1.0)
        mean = (x * m).sum(1, keepdim=True) / count
        var = (((x - mean) * m) ** 2).sum(1, keepdim=True) / count
        return (x - mean) / torch.sqrt(var + self.eps) * self.weight + self.bias


class PointNet(nn.Module):
    """Ψ: a set of feature vectors -> one descriptor.

    Per-point linear layers (1x1 convs) ``in -> widths...``, norm + ReLU after each but
    the last, masked max-pool over the set (``pool="max+mean"``: max and masked mean,
    concatenated), a linear map to ``out_dim``, optional L2 normalisation.
    Order-invariant and blind to padding.
    """

    def __init__(self, in_dim: int, widths: tuple[int, ...], out_dim: int, norm: str = "instance",
                 l2_normalize: bool = True, pool: str = "max"):
        super().__init__()
        dims = (in_dim, *widths)
        self.layers = nn.ModuleList(nn.Linear(a, b) for a, b in zip(dims[:-1], dims[1:]))
        make = (lambda c: MaskedInstanceNorm(c)) if norm == "instance" else (lambda c: nn.LayerNorm(c))
        self.norm_kind = norm
        self.norms = nn.ModuleList(make(c) for c in widths[:-1])
        if pool not in ("max", "max+mean"):
            raise ValueError(f"pool must be 'max' or 'max+mean', got {pool!r}")
        self.pool = pool
        self.out = nn.Linear(widths[-1] * (2 if pool == "max+mean" else 1), out_dim)
        self.l2_normalize = l2_normalize

    def forward(self, x: torch.Tensor, mask: torch.Tensor | None = None) -> torch.Tensor:
        """x: (B, K, in_dim); mask: (B, K) bool or None (every slot valid). Returns (B, out_dim).

        Without a mask the pooling skips the masking, with the same result bit for bit."""
        full = mask is None
        if full and self.norm_kind == "instance":
            mask = torch.ones(x.shape[:2], dtype=torch.bool, device=x.device)
        h = x
        for i, layer in enumerate(self.layers):
            h = layer(h)
            if i < len(self.norms):
                norm = self.norms[i]
                h = norm(h, mask) if self.norm_kind == "instance" else norm(h)
                h = torch.relu(h)
        pooled = h.amax(1) if full else h.masked_fill(~mask.unsqueeze(-1), float("-inf")).amax(1)
        if self.pool == "max+mean":
            if full:
                mean = h.sum(1) / float(max(h.shape[1], 1))
            else:
                m = mask.unsqueeze(-1).to(h.dtype)
                mean = (h * m).sum(1) / m.sum(1).clamp_min(1.0)
            pooled = torch.cat([pooled, mean], -1)
        h = self.out(pooled)
        return nn.functional.normalize(h, dim=-1) if self.l2_normalize else h
