"""The method's sections: preprocessing, the network, coarse-to-fine matching and training.

Every size and switch of the paper (and each measured alternative, off by default) is one field
of one dataclass; ``riga.config.RigaConfig`` holds them with the estimator and policies.
"""

from __future__ import annotations

from dataclasses import dataclass

LOCAL_INPUTS = ("ppf", "xyz", "relative-xyz", "xyz+ppf", "relative-xyz+ppf")
GLOBAL_INPUTS = ("ppf", "none", "xyz", "relative-xyz", "sinusoidal")
POINT_FEATURES = ("interpolated", "interpolated+ppf")
PPF_ENCODINGS = ("signed", "sign-free")


@dataclass
class SamplingConfig:
    """Preprocessing and grouping (paper Sec. 3.2, 3.6, 4.1)."""

    voxel_size: float = 0.025  # metres; 0 disables downsampling
    # "always": every cloud on the voxel grid; "auto": a cloud that the grid would leave with more
    # than half of its points is already at that resolution and keeps them all
    # (riga.geometry.sampling.grid_rows)
    resample: str = "always"
    num_nodes: int = 512  # N' (FPS)
    support_radius: float = 0.3  # r
    support_points: int = 512  # points kept per support area
    vicinity_points: int = 128  # points kept per vicinity
    global_partners: int | None = None  # None: all other nodes (paper); M: first M FPS nodes
    normal_k: int = 33  # k-NN for normal estimation
    normal_radius: float | None = None  # hybrid search radius, None = pure k-NN
    normal_orientation: str = "sensor"  # "sensor" (default origin) or "centroid"
    min_points: int = 16  # below this a cloud is refused
    max_points: int | None = None  # random subset above this (None: keep all)
    # k nearest other points of every point, which network.point_features "interpolated+ppf"
    # reads (0: not computed; the paper's fine level does not need them)
    point_neighbors: int = 0


@dataclass
class NetworkConfig:
    """Sizes of the network parts (paper Sec. 4.1, Fig. 5) and ablation switches."""

    descriptor_dim: int = 256  # c: g, s and d~
    pointnet_widths: tuple[int, ...] = (64, 128, 256, 512)  # 1x1 convs after the 4-d input
    pointnet_norm: str = "instance"  # "instance" (masked, over points) or "layer"
    # Pooling of Ψg/Ψs over the set: "max" (PointNet, the paper) or "max+mean" (max and
    # masked mean concatenated: the mean keeps how often a PPF occurs, as FPFH's histogram
    # does, which a max alone cannot tell; meaningful with pointnet_norm "layer").
    pointnet_pool: str = "max"
    num_blocks: int = 6  # K attention blocks
    num_heads: int = 4
    head_widths: tuple[int, ...] = (128, 64, 32)  # MLP_c / MLP_f after descriptor_dim
    local_distance_scale: float = 0.3  # PPF distances divided by this (use r)
    global_distance_scale: float = 3.0  # and by this in the global signature
    local_input: str = "ppf"  # ablation Table 6 (1)
    global_input: str = "ppf"  # ablation Table 6 (2)
    # which nodes enter the structural descriptor s: 0 = the frame's partners (all other nodes,
    # or the first sampling.global_partners FPS nodes; the paper's global signature); k > 0 =
    # each node's k nearest nodes, a context two low-overlap fragments share (not in the paper)
    structural_neighbors: int = 0
    # Ψn (not in the paper): k > 0 adds n = Ψn(PPFs of each node to its k nearest nodes) to
    # d0 = g + s, with Ψn's last layer zero-initialised, so a checkpoint without Ψn grows into
    # a model that computes it exactly at step 0 and s keeps the paper's global signature.
    # The context is one two low-overlap fragments share. 0 = off (the paper's d0).
    neighborhood_nodes: int = 0
    sequential_cross: bool = False  # lineage: Y's cross step uses the updated X
    # Initialisation only (not architecture): the last layer of every residual attention MLP
    # starts at zero, so the K blocks begin as the identity and d~ = d0 at step 0. Measured:
    # overfitting one synthetic pair, K=4 reaches a 90 % node hit rate in 45 steps with it,
    # 63 % after 80 steps without (the random residuals first wash out d0's structure).
    zero_init_residual: bool = True
    # Each attention update u = MLP([d, m]) loses its mean over the frame's nodes: d' = d + u -
    # mean(u). Without it the cross-attention learns a frame-wide offset (a message says which
    # frame a node is in), which evens out all cross-frame distances and lowers the circle loss
    # without matching (held-out node hit rate falls below the untrained model's). Not in the
    # paper; off reproduces Eq. 10-11 exactly.
    attention_centering: bool = False
    # Dense point descriptors (paper Eq. 12): "interpolated" (the paper: 3-NN inverse-distance
    # interpolation of the node descriptors, then MLP_f) or "interpolated+ppf": plus Ψf, a small
    # PointNet over the PPFs of each point's sampling.point_neighbors nearest points, added before
    # MLP_f. Interpolated descriptors of one vicinity are nearly equal, so the paper's path
    # gives about one correspondence per node pair; Ψf lets the points of a vicinity differ.
    # Its last layer starts at zero, so a model grown from "interpolated" weights starts equal.
    point_features: str = "interpolated"
    # How the PointNets read a PPF: "signed" (the paper: distance + three angles in [0, π]) or
    # "sign-free" (riga.geometry.ppf.sign_free_features: each angle folded to [0, π/2] plus the
    # product of the three cosines), which no normal's sign changes. The paper needs
    # consistently oriented normals; sign-free descriptors do not, so they stay invariant under
    # any rigid motion of a cloud given without its sensor position.
    ppf_encoding: str = "signed"
    point_widths: tuple[int, ...] = (32, 64)  # Ψf's per-point layers
    # MLP_o (not in the paper; Predator's overlap score on nodes): logits, from d~, that a node has
    # a partner in the other frame, trained with training.overlap_loss_weight and read by the
    # node-pair ranking through matching.overlap_weight. Its last layer starts at zero.
    overlap_head: bool = False
    point_distance_scale: float = 0.1  # Ψf's PPF distances divided by this (metres at indoor scale)


@dataclass
class MatchingConfig:
    """Coarse-to-fine matching (paper Sec. 3.6)."""

    num_node_pairs: int = 256  # top-K node correspondences at test time
    # how the test-time node pairs are ranked: "distance" (the paper, 1/‖d̂x − d̂y‖) or "hub"
    # (CSLS: 2‖d̂x − d̂y‖ minus each node's mean distance to its hub_neighbors nearest nodes of
    # the other frame; riga.model.matching.hub_corrected_node_pairs; not in the paper)
    node_selection: str = "distance"
    hub_neighbors: int = 50
    # 0: the num_node_pairs best by that ranking (the paper). M > 0: the M best are ranked; the
    # first (1 - consensus_share) * num_node_pairs stay and the rest are the candidates that agree
    # most on node-to-node lengths (second-order compatibility at consensus_radius, in the cloud's
    # units; riga.model.matching.node_consensus; not in the paper; docs/presets.md, "Node consensus")
    consensus_candidates: int = 0
    consensus_radius: float = 0.15
    consensus_share: float = 1.0  # of the num_node_pairs, the share chosen by consensus; the rest by the ranking
    interpolation_k: int = 3
    sinkhorn_iterations: int = 100
    sinkhorn_mode: str = "scaling"  # exp-domain scaling (fast) | log (log-domain reference)
    slack_init: float = 1.0
    min_confidence: float = 0.0  # drop correspondences below this confidence
    slack_rejects: bool = False  # also drop matches that lose to the slack entry
    # 0: mutual maxima (the paper, ~1 correspondence per node pair); k >= 1: the k largest
    # entries of each vicinity row above row_match_min_confidence (more, for sc2)
    matches_per_row: int = 0
    row_match_min_confidence: float = 0.0
    # w >= 0: the node-pair ranking (distance or hub) adds w * (log σ(o_x) + log σ(o_y)), the overlap
    # head's log-probabilities that both nodes lie in the overlap (network.overlap_head); 0: the
    # ranking ignores the head (riga.model.matching.overlap_prior; not in the paper)
    overlap_weight: float = 0.0


@dataclass
class TrainingConfig:
    """Optimisation (paper Sec. 4.1) — used by ``riga train``."""

    learning_rate: float = 1e-4
    lr_decay: float = 0.95  # per epoch, or per lr_decay_every optimizer steps
    # 0: the learning rate decays once per epoch (the paper); N > 0: once every N optimizer
    # steps instead, for runs on a stream of fresh pairs that never finish an epoch
    lr_decay_every: int = 0
    epochs: int = 20
    batch_size: int = 1
    train_node_pairs: int = 256
    overlap_threshold: float = 0.0375  # τ_p, metres
    positive_overlap: float = 0.1
    circle_margin_pos: float = 0.1
    circle_margin_neg: float = 1.4
    circle_gamma: float = 24.0
    fine_weight: float = 1.0  # λ
    # the loss definition (stored with the weights, so a checkpoint says how it was trained)
    node_pair_weighting: str = "uniform"  # how training node pairs are drawn: uniform | overlap
    circle_overlap_weighting: str = "linear"  # positives weighted by r (paper) | sqrt | none
    circle_normalize: bool = False  # divide the circle loss by γ
    fine_reduction: str = "sum"  # paper Eq. 20: sum over a pair's targets | mean over all target entries
    # coarse term: "circle" (paper Eq. 16) | "softmax" (cross-entropy over the other frame's
    # nodes at temperature coarse_temperature on squared distances; docs/training.md)
    coarse_loss: str = "circle"
    coarse_temperature: float = 0.1
    # w > 0: add w × a softmax over all node pairs of the pair at once (the ranking the test-time
    # top-K uses; riga.training.losses.node_global_softmax_loss; docs/training.md, "A global
    # softmax"); 0: the coarse term alone
    coarse_global_weight: float = 0.0
    # which parameters learn: "all" (end to end, the paper) or "fine": only the fine level (Ψf,
    # MLP_f and the slack), the node descriptors stay as loaded (--init-weights); "overlap": only
    # the overlap head (network.overlap_head), so descriptors and matches stay exactly as loaded
    trainable: str = "all"
    # weight of the overlap head's loss (network.overlap_head): binary cross-entropy of each node's
    # logit against "its vicinity overlaps the other frame's at all" (r_ij > 0 for some j), mean
    # over both frames' nodes, added to L; 0: the head does not learn (not in the paper)
    overlap_loss_weight: float = 0.0
    # the overlap head's own learning rate (0: training.learning_rate): a head that starts at zero
    # learns its first logits faster than the fine-tuning rate of the rest lets it
    overlap_head_lr: float = 0.0
    seed: int = 0
