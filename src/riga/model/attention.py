"""Attention blocks (paper Sec. 3.4, Eq. 8–11): intra-frame (self) then inter-frame (cross).

Everything acts in feature space, so rotation invariance of the inputs is kept.
"""

from __future__ import annotations

import torch
from torch import nn


class AttentionModule(nn.Module):
    """Multi-head attention message + residual MLP on [d, m] (Eq. 8–10).

    q, k, v: linear d -> d, split into ``heads``; softmax(q·k / sqrt(d/heads)); merged
    and projected to the message m; d' = d + MLP([d, m]) with MLP 2d -> 2d -> d.
    With ``centering``, d' = d + u - mean(u) for u = MLP([d, m]), the mean over the frame's
    nodes (NetworkConfig.attention_centering).
    """

    def __init__(self, dim: int, heads: int = 4, zero_init: bool = False, centering: bool = False):
        super().__init__()
        self.heads = heads
        self.centering = centering
        self.q = nn.Linear(dim, dim)
        self.k = nn.Linear(dim, dim)
        self.v = nn.Linear(dim, dim)
        self.merge = nn.Linear(dim, dim)
        self.mlp = nn.Sequential(nn.Linear(2 * dim, 2 * dim), nn.LayerNorm(2 * dim), nn.ReLU(),
                                 nn.Linear(2 * dim, dim))
        nn.init.zeros_(self.mlp[-1].bias)
        if zero_init:  # start as the identity d' = d (see NetworkConfig.zero_init_residual)
            nn.init.zeros_(self.mlp[-1].weight)

    def forward(self, x: torch.Tensor, source: torch.Tensor) -> torch.Tensor:
        """x: (N, d) the nodes to update; source: (M, d) the set S. Returns (N, d)."""
        n, d = x.shape
        h = self.heads
        q = self.q(x).view(n, h, d // h).transpose(0, 1)  # (h, N, d/h)
        k = self.k(source).view(-1, h, d // h).transpose(0, 1)
        v = self.v(source).view(-1, h, d // h).transpose(0, 1)
        attn = torch.softmax(q @ k.transpose(1, 2) / (d // h) ** 0.5, dim=-1)  # (h, N, M)
        m = self.merge((attn @ v).transpose(0, 1).reshape(n, d))
        u = self.mlp(torch.cat([x, m], dim=-1))
        if self.centering:
            # remove the update's frame-wide mean: a message can then tell a node about its
            # context but cannot shift a whole frame away from the other one (that shift lowers
            # the circle loss's hardest-negative terms without matching anything)
            u = u - u.mean(dim=0, keepdim=True)
        return x + u


class AttentionBlock(nn.Module):
    """One intra-frame module followed by one inter-frame module."""

    def __init__(self, dim: int, heads: int = 4, sequential_cross: bool = False, zero_init: bool = False,
                 centering: bool = False):
        super().__init__()
        self.intra = AttentionModule(dim, heads, zero_init, centering)
        self.inter = AttentionModule(dim, heads, zero_init, centering)
        self.sequential_cross = sequential_cross

    def forward(self, dx: torch.Tensor, dy: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        dx, dy = self.intra(dx, dx), self.intra(dy, dy)  # Eq. 10, S = own frame
        new_x = self.inter(dx, dy)  # Eq. 11, S = opposite frame
        new_y = self.inter(dy, new_x if self.sequential_cross else dx)
        return new_x, new_y


class GlobalContext(nn.Module):
    """K attention blocks: d0 -> d~ (globally-aware node descriptors)."""

    def __init__(self, dim: int, blocks: int, heads: int = 4, sequential_cross: bool = False,
                 zero_init: bool = False, centering: bool = False):
        super().__init__()
        self.blocks = nn.ModuleList(AttentionBlock(dim, heads, sequential_cross, zero_init, centering)
                                    for _ in range(blocks))

    def forward(self, dx: torch.Tensor, dy: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        for block in self.blocks:
            dx, dy = block(dx, dy)
        return dx, dy
