"""The RIGA network: two prepared frames in, descriptors and correspondences out.

Pipeline (paper Fig. 3): Ψg(local PPF signature) = g, Ψs(global PPF signature) = s,
d0 = g + s, K attention blocks -> d~ (nodes), 3-NN interpolation -> d~ (points),
(optionally + Ψf(per-point PPFs), network.point_features), MLP_c / MLP_f projections -> d̂, top-K node pairs, slack Sinkhorn per pair, mutual max.
The network never sees a pose: training passes ground-truth node pairs in from outside.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from riga.model.attention import GlobalContext
from riga.config import MatchingConfig, NetworkConfig, RigaConfig
from riga.model.frame import Frame
from riga.model.inputs import (global_input_dim, global_inputs, local_input_dim, local_inputs, neighborhood_inputs,
                               point_inputs, ppf_dim)
from riga.model.interpolation import interpolate_descriptors, inverse_distance_weights
from riga.model.matching import Correspondences, Matches, NodePairs, SlackMatcher, fine_matches, overlap_prior, select_node_pairs
from riga.model.pointnet import PointNet


class ProjectionHead(nn.Module):
    """MLP_c / MLP_f: widths [c, 128, 64, 32] with ReLU between layers."""

    def __init__(self, in_dim: int, widths: tuple[int, ...]):
        super().__init__()
        dims = (in_dim, *widths)
        layers: list[nn.Module] = []
        for i, (a, b) in enumerate(zip(dims[:-1], dims[1:])):
            layers.append(nn.Linear(a, b))
            if i < len(widths) - 1:
                layers.append(nn.ReLU())
        self.mlp = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.mlp(x)


@dataclass
class FrameDescriptors:
    """Descriptors of one frame. N' nodes, N points.

    local: (N', c) g; structural: (N', c) s or None (ablation "none");
    node: (N', c) d~; point: (N, c) dense d~; node_proj: (N', 32) d̂ (L2-normalised);
    point_proj: (N, 32) d̂ of points; neighborhood: (N', c) n or None
    (``network.neighborhood_nodes`` 0); overlap: (N',) logits of the overlap head
    (σ = the probability that a node lies in the overlap) or None (``network.overlap_head`` off).
    """

    local: torch.Tensor
    structural: torch.Tensor | None
    node: torch.Tensor
    point: torch.Tensor
    node_proj: torch.Tensor
    point_proj: torch.Tensor
    neighborhood: torch.Tensor | None = None
    overlap: torch.Tensor | None = None


class OverlapHead(nn.Module):
    """MLP_o: d~ (N', c) -> (N',) logits that a node has a partner in the other frame (Predator's
    overlap score, on nodes; not in the paper). d~ has passed the cross-attention, so it can know
    the other frame. Its last layer starts at zero: every node at σ = ½, and a model grown from
    weights without the head ranks node pairs exactly as they did."""

    def __init__(self, in_dim: int, width: int = 64):
        super().__init__()
        self.mlp = ProjectionHead(in_dim, (width, 1))
        last = self.mlp.mlp[-1]
        nn.init.zeros_(last.weight)
        nn.init.zeros_(last.bias)

    def forward(self, d: torch.Tensor) -> torch.Tensor:
        return self.mlp(d).squeeze(-1)


@dataclass
class RigaOutput:
    """Everything one forward pass produces.

    node_pairs: the node correspondence set C; log_z: (|C|, V+1, V+1) confidence
    matrices; matches: slots of the mutual maxima; src_rows/tgt_rows: (C,) rows of the
    frames' points; confidence: (C,).
    """

    src: FrameDescriptors
    tgt: FrameDescriptors
    node_pairs: NodePairs
    log_z: torch.Tensor
    matches: Matches
    src_rows: torch.Tensor
    tgt_rows: torch.Tensor
    confidence: torch.Tensor


class RIGA(nn.Module):
    def __init__(self, network: NetworkConfig, matching: MatchingConfig):
        super().__init__()
        self.network_cfg = network
        self.matching_cfg = matching
        c = network.descriptor_dim
        self.local_net = PointNet(local_input_dim(network.local_input, network.ppf_encoding), network.pointnet_widths, c,
                                  network.pointnet_norm, pool=network.pointnet_pool)  # Ψg
        gdim = global_input_dim(network.global_input, network.ppf_encoding)
        self.structural_net = (
            PointNet(gdim, network.pointnet_widths, c, network.pointnet_norm, pool=network.pointnet_pool)
            if gdim else None
        )  # Ψs
        self.neighborhood_net = None  # Ψn (network.neighborhood_nodes > 0)
        if network.neighborhood_nodes > 0:
            self.neighborhood_net = PointNet(ppf_dim(network.ppf_encoding), network.pointnet_widths, c,
                                             network.pointnet_norm, l2_normalize=False, pool=network.pointnet_pool)
            nn.init.zeros_(self.neighborhood_net.out.weight)  # starts as the paper's d0 = g + s
            nn.init.zeros_(self.neighborhood_net.out.bias)
        self.context = GlobalContext(c, network.num_blocks, network.num_heads, network.sequential_cross,
                                     network.zero_init_residual, network.attention_centering)
        self.point_net = None  # Ψf (network.point_features "interpolated+ppf")
        if network.point_features == "interpolated+ppf":
            self.point_net = PointNet(ppf_dim(network.ppf_encoding), network.point_widths, c, network.pointnet_norm, l2_normalize=False,
                                      pool=network.pointnet_pool)
            nn.init.zeros_(self.point_net.out.weight)  # starts as the paper's path: d~_u unchanged
            nn.init.zeros_(self.point_net.out.bias)
        self.overlap_head = OverlapHead(c) if network.overlap_head else None  # MLP_o (not in the paper)
        self.node_head = ProjectionHead(c, network.head_widths)  # MLP_c
        self.point_head = ProjectionHead(c, network.head_widths)  # MLP_f
        self.matcher = SlackMatcher(matching.slack_init, matching.sinkhorn_iterations, matching.sinkhorn_mode)

    @classmethod
    def from_config(cls, cfg: RigaConfig) -> "RIGA":
        return cls(cfg.network, cfg.matching)

    # ---- description ----------------------------------------------------------------
    def local_descriptors(self, frame: Frame) -> torch.Tensor:
        """g = Ψg(S_l) (Eq. 4): (N', c)."""
        return self.local_net(local_inputs(frame, self.network_cfg), frame.support_mask)

    def structural_descriptors(self, frame: Frame) -> torch.Tensor | None:
        """s = Ψs(S_g) (Eq. 7): (N', c), or None when the global description is ablated."""
        x = global_inputs(frame, self.network_cfg)
        return None if x is None else self.structural_net(x)

    def neighborhood_descriptors(self, frame: Frame) -> torch.Tensor | None:
        """n = Ψn(PPFs to the k nearest nodes): (N', c), or None (the paper's d0)."""
        if self.neighborhood_net is None:
            return None
        return self.neighborhood_net(neighborhood_inputs(frame, self.network_cfg))

    def point_features(self, frame: Frame) -> torch.Tensor | None:
        """Ψf over the PPFs of each point's nearest points: (N, c), or None (the paper's path)."""
        if self.point_net is None:
            return None
        return self.point_net(point_inputs(frame, self.network_cfg))

    def describe(self, src: Frame, tgt: Frame) -> tuple[FrameDescriptors, FrameDescriptors]:
        enc = []
        for f in (src, tgt):
            g = self.local_descriptors(f)
            s = self.structural_descriptors(f)
            n = self.neighborhood_descriptors(f)
            d = g if s is None else g + s  # d0 = g ⊕ s
            enc.append((g, s, n, d if n is None else d + n))
        (gx, sx, nx, dx), (gy, sy, ny, dy) = enc
        dx, dy = self.context(dx, dy)
        out = []
        for f, g, s, n, d in ((src, gx, sx, nx, dx), (tgt, gy, sy, ny, dy)):
            w = inverse_distance_weights(f.interp_distance)
            point = interpolate_descriptors(d, f.interp_index, w)
            extra = self.point_features(f)
            if extra is not None:
                point = point + extra
            node_proj = nn.functional.normalize(self.node_head(d), dim=-1)
            overlap = None if self.overlap_head is None else self.overlap_head(d)
            out.append(FrameDescriptors(g, s, d, point, node_proj, self.point_head(point), n, overlap))
        return out[0], out[1]

    def node_prior(self, ds: FrameDescriptors, dt: FrameDescriptors) -> torch.Tensor | None:
        """The (N', M') overlap term of the node-pair ranking (``matching.overlap_weight``), or None."""
        return overlap_prior(ds.overlap, dt.overlap, self.matching_cfg.overlap_weight)

    # ---- matching -------------------------------------------------------------------
    def match(self, src: Frame, tgt: Frame, ds: FrameDescriptors, dt: FrameDescriptors,
              node_pairs: NodePairs | None = None) -> RigaOutput:
        """Coarse-to-fine matching of described frames (paper Sec. 3.6).

        Args:
            ds, dt: :meth:`describe` of ``src`` and ``tgt``.
            node_pairs: the node correspondence set; None at test time (top-K by
                similarity, or hub-corrected: ``matching.node_selection``), ground-truth
                pairs during training.
        """
        if node_pairs is None:
            node_pairs = select_node_pairs(ds.node_proj, dt.node_proj, self.matching_cfg, src.node_points, tgt.node_points,
                                           self.node_prior(ds, dt))
        vx = src.vicinity_index[node_pairs.src]  # (P, V)
        mx = src.vicinity_mask[node_pairs.src]
        vy = tgt.vicinity_index[node_pairs.tgt]
        my = tgt.vicinity_mask[node_pairs.tgt]
        log_z = self.matcher(ds.point_proj[vx], dt.point_proj[vy], mx, my)
        matches = fine_matches(log_z, mx, my, self.matching_cfg)
        return RigaOutput(
            src=ds,
            tgt=dt,
            node_pairs=node_pairs,
            log_z=log_z,
            matches=matches,
            src_rows=vx[matches.pair, matches.row],
            tgt_rows=vy[matches.pair, matches.col],
            confidence=matches.confidence,
        )

    def match_sets(self, src: Frame, tgt: Frame, ds: FrameDescriptors, dt: FrameDescriptors,
                   sets: list[NodePairs]) -> list[Correspondences]:
        """The correspondences of each node-pair set, from one fine matching of their union: a
        node pair's matches depend on that pair only, so each set's are exactly those of its own
        :meth:`match` (the arbiter's consensus and ranking sets share most pairs)."""
        n = int(tgt.node_points.shape[0])
        keys = [p.src * n + p.tgt for p in sets]
        union, ukey = sets[0], keys[0]
        for p, k in zip(sets[1:], keys[1:]):
            new = ~torch.isin(k, ukey)
            union = NodePairs(*(torch.cat([a, b[new]]) for a, b in zip(union, p)))
            ukey = union.src * n + union.tgt
        out = self.match(src, tgt, ds, dt, union)
        slots = [(k[:, None] == ukey[None, :]).to(torch.int8).argmax(1) for k in keys]  # each pair's slot in the union
        return [Correspondences.of(out, s) for s in slots]

    def forward(self, src: Frame, tgt: Frame, node_pairs: NodePairs | None = None) -> RigaOutput:
        """:meth:`describe` both frames, then :meth:`match` them."""
        ds, dt = self.describe(src, tgt)
        return self.match(src, tgt, ds, dt, node_pairs)
