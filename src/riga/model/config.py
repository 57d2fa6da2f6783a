"""Typed configuration of every size and switch, loadable from YAML.

Presets live in ``riga/configs/<name>.yaml``: the paper's exact sizes
(``paper-3dmatch``, ``paper-modelnet``) for GPU users, and CPU presets
(``indoor``, ``object``, ``outdoor``) sized for about a second per pair on a laptop CPU.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, get_args, get_origin, get_type_hints

import yaml

from riga.errors import InputError
from riga.validate import is_int

PRESET_DIR = Path(__file__).resolve().parents[1] / "configs"

LOCAL_INPUTS = ("ppf", "xyz", "relative-xyz", "xyz+ppf", "relative-xyz+ppf")
GLOBAL_INPUTS = ("ppf", "none", "xyz", "relative-xyz", "sinusoidal")
POINT_FEATURES = ("interpolated", "interpolated+ppf")
PPF_ENCODINGS = ("signed", "sign-free")


@dataclass
class SamplingConfig:
    """Preprocessing and grouping (paper Sec. 3.2, 3.6, 4.1)."""

    voxel_size: float = 0.025  # metres; 0 disables downsampling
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
    # with consensus_candidates > 0, the Registrator also matches the ranking's node pairs alone,
    # estimates a pose from each set, and keeps the consensus pose only when more of the ranking's
    # correspondences lie within estimator.inlier_threshold of it than of the consensus set's lie
    # near the ranking's pose (cross support; riga.registration.arbiter; not in the paper;
    # docs/presets.md, "Node consensus")
    consensus_arbiter: bool = False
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
    # 0: RIGA's correspondences only (the paper). n > 0: also the n most distinctive mutual
    # FPFH matches of the prepared clouds (Lowe's ratio; riga.geometry.fpfh), each its own
    # group, for the consensus estimators; not in the paper (docs/presets.md, "FPFH matches")
    fpfh_matches: int = 0
    # λ >= 0: the FPFH matches are mutual nearest neighbours of [FPFH/‖FPFH‖, λ·d̂/‖d̂‖], d̂ RIGA's node
    # descriptor interpolated at each point (riga.registration.fusion); 0: FPFH alone. Not in the paper
    # (docs/presets.md, "FPFH fused with RIGA")
    fpfh_fusion: float = 0.0
    # points of each prepared cloud that take part in the FPFH matching (a draw of the Registrator's
    # seed; the features use all points); 0: all
    fpfh_points: int = 0
    # false: skip the coarse-to-fine matching; the estimator gets the FPFH matches alone
    # (needs fpfh_matches > 0); true: RIGA's correspondences (the paper), plus any FPFH matches
    coarse_to_fine: bool = True
    # true: a second pose from FPFH's own mutual matches of the prepared clouds (each its own group,
    # the preset's estimator and ICP), kept over RIGA's pose by riga.registration.arbiter.fpfh_choice;
    # not in the paper (docs/presets.md, "A second pose from FPFH"). FPFH's radius is 5 voxels of
    # sampling.voxel_size, or of estimator.inlier_threshold / 4 when the clouds are not downsampled
    fpfh_pose: bool = False
    # n > 0: the FPFH pose is estimated only when RIGA's pose has fewer than n inlier
    # correspondences (within estimator.inlier_threshold); 0: always
    fpfh_pose_below: int = 0
    # ICP of the FPFH pose: the scales of estimator.icp_threshold it runs at, coarse to fine
    # ([] = no ICP: the SC² pose as it is); null: the preset's estimator.icp_scales (the same ICP
    # as RIGA's pose). Only with estimator.icp
    fpfh_pose_icp_scales: list[float] | None = None
    # n > 0: the FPFH pose matches among n random points of each prepared cloud (the features use
    # all points; matching costs the product of the counts); 0: all points
    fpfh_pose_points: int = 0
    # w >= 0: the node-pair ranking (distance or hub) adds w * (log σ(o_x) + log σ(o_y)), the overlap
    # head's log-probabilities that both nodes lie in the overlap (network.overlap_head); 0: the
    # ranking ignores the head (riga.model.matching.overlap_prior; not in the paper)
    overlap_weight: float = 0.0


@dataclass
class EstimatorConfig:
    """Pose estimation from correspondences."""

    method: str = "ransac"  # a name in riga.registration.estimators.ESTIMATORS: ransac | lgr | svd | sc2
    inlier_threshold: float = 0.05  # metres (RANSAC distance, inlier counting)
    ransac_iterations: int = 50000
    ransac_confidence: float = 0.999
    ransac_n: int = 3
    ransac_edge_length: float = 0.9
    lgr_min_correspondences: int = 3
    lgr_refine_iterations: int = 5
    lgr_inlier_threshold: float = 0.1
    # sc2 (second-order spatial compatibility, riga.registration.sc2): compatibility/inlier
    # radius (None: inlier_threshold), seeds after NMS, the two consensus-set sizes, and the
    # most correspondences it takes (memory 8 C^2 bytes; above it a draw by confidence)
    sc2_threshold: float | None = None
    sc2_seeds: int = 100
    sc2_k1: int = 30
    sc2_k2: int = 20
    sc2_max_correspondences: int = 2500
    # node pairs as groups (riga.registration.sc2): correspondences of one node pair do not
    # vouch for each other, and hypotheses rank by node pairs with an inlier first
    sc2_distinct_groups: bool = False
    icp: bool = False
    icp_threshold: float | None = None  # default: 2 x voxel size (or inlier threshold)
    icp_iterations: int = 30  # per scale
    # source points of every ICP pass but the last (0: all). Measured on the redkitchen runtime
    # pair (19k points): 4000 takes ICP from 0.31 s to 0.12 s, and the pose moves by 0.005° and
    # 0.2 mm; the last pass always uses every point
    icp_coarse_points: int = 4000
    # true: ICP's pose is kept only if it has at least as many correspondence inliers (within
    # inlier_threshold) as the pose ICP started from; otherwise the starting pose stands. At low
    # overlap point-to-plane ICP can slide a right SC² pose off (docs/results.md, 2026-12-21);
    # false: ICP's pose always (the paper's pipeline has no such check). Measured on indoor's
    # validation sets it loses (16 vs 19 of 40 synthetic, 13 vs 18 of 40 real crops): off everywhere
    icp_keep_support: bool = False
    # coarse to fine: ICP runs once per entry, at icp_threshold x entry, in order ([4, 2, 1]:
    # 4x, then 2x, then 1x the threshold), which widens ICP's basin beyond one fixed radius
    icp_scales: tuple[float, ...] = (1.0,)
    # with ICP: also refine the best this many node-pair poses (local hypotheses, as LGR makes
    # them) and keep whichever refined pose, RANSAC's or one of these, has most inliers
    icp_hypotheses: int = 0
    icp_hypothesis_points: int = 2000  # source points the candidates are refined on, before the winner gets all
    min_inliers: int = 20  # success indicator: at least this many inlier correspondences
    # Multi-start (not in the paper): prepare, describe, match and estimate this many times, each
    # with its own node sampling (FPS start, support subsets; seed, seed + 1 000 003, ...), and
    # keep the result with most inlier correspondences. On borderline pairs whether a pair
    # registers depends on the sampling (docs/presets.md, "Restarts"). Costs about R times one.
    restarts: int = 1

    def icp_thresholds(self, voxel_size: float) -> list[float]:
        """ICP distance thresholds, coarse to fine: ``icp_threshold`` (default 2 x ``voxel_size``,
        or the inlier threshold without voxels) times each of ``icp_scales``."""
        base = self.icp_threshold or (2 * voxel_size if voxel_size > 0 else self.inlier_threshold)
        return [float(base) * float(s) for s in self.icp_scales]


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


@dataclass
class RigaConfig:
    name: str = "custom"
    sampling: SamplingConfig = field(default_factory=SamplingConfig)
    network: NetworkConfig = field(default_factory=NetworkConfig)
    matching: MatchingConfig = field(default_factory=MatchingConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    training: TrainingConfig = field(default_factory=TrainingConfig)

    # ---- construction -------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "RigaConfig":
        return build_dataclass(cls, data or {}, "config")

    @classmethod
    def from_yaml(cls, path: str | Path) -> "RigaConfig":
        data = read_config_yaml(path)
        data.pop("weights", None)  # which file the config reads: yaml_weights, not a config field
        base = data.pop("base", None)
        if base is not None:
            merged = deep_merge(preset_dict(base), data)
            return cls.from_dict(merged)
        return cls.from_dict(data)

    @classmethod
    def preset(cls, name: str) -> "RigaConfig":
        return cls.from_dict(preset_dict(name))

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def to_yaml(self) -> str:
        d = self.to_dict()
        return yaml.safe_dump(_lists(d), sort_keys=False)

    def replace(self, **sections: dict[str, Any]) -> "RigaConfig":
        """A copy with some fields changed: ``cfg.replace(sampling={"voxel_size": 0})``."""
        return RigaConfig.from_dict(deep_merge(self.to_dict(), sections))

    def validate(self) -> "RigaConfig":
        try:
            self._validate()
        except (TypeError, ValueError, ZeroDivisionError, OverflowError) as exc:  # a value of the wrong kind
            if isinstance(exc, InputError):
                raise
            raise InputError(f"invalid configuration: a value has the wrong type ({exc})") from None
        return self

    def _validate(self) -> None:
        s, n, m, e, t = self.sampling, self.network, self.matching, self.estimator, self.training
        fin = math.isfinite
        checks = [
            (t.node_pair_weighting in ("uniform", "overlap"), "training.node_pair_weighting: uniform|overlap"),
            (t.circle_overlap_weighting in ("linear", "sqrt", "none"),
             "training.circle_overlap_weighting: linear|sqrt|none"),
            (t.fine_reduction in ("sum", "mean"), "training.fine_reduction: sum|mean"),
            (t.coarse_loss in ("circle", "softmax"), "training.coarse_loss: circle|softmax"),
            (isinstance(t.coarse_temperature, (int, float)) and fin(t.coarse_temperature)
             and t.coarse_temperature > 0, "training.coarse_temperature must be a number > 0"),
            (isinstance(t.coarse_global_weight, (int, float)) and fin(t.coarse_global_weight)
             and t.coarse_global_weight >= 0, "training.coarse_global_weight must be a number >= 0"),
            (t.trainable in ("all", "fine", "overlap"), "training.trainable: all|fine|overlap"),
            (t.trainable != "overlap" or (n.overlap_head and t.overlap_loss_weight > 0),
             "training.trainable 'overlap' needs network.overlap_head: true and training.overlap_loss_weight > 0"),
            (n.ppf_encoding in PPF_ENCODINGS, f"network.ppf_encoding must be one of {PPF_ENCODINGS}"),
            (n.point_features in POINT_FEATURES, f"network.point_features must be one of {POINT_FEATURES}"),
            (n.point_features == "interpolated" or s.point_neighbors >= 3,
             "network.point_features 'interpolated+ppf' needs sampling.point_neighbors >= 3"),
            (s.point_neighbors >= 0, "sampling.point_neighbors must be >= 0"),
            (all(w >= 1 for w in n.point_widths) and len(n.point_widths) >= 1,
             "network.point_widths must be a non-empty list of positive integers"),
            (fin(n.point_distance_scale) and n.point_distance_scale > 0, "network.point_distance_scale must be > 0"),
            (n.num_heads >= 1, "network.num_heads must be >= 1"),
            (n.descriptor_dim >= 1, "network.descriptor_dim must be >= 1"),
            (len(n.pointnet_widths) >= 1 and all(w >= 1 for w in n.pointnet_widths),
             "network.pointnet_widths must be a non-empty list of positive integers"),
            (all(w >= 1 for w in n.head_widths), "network.head_widths must be positive integers"),
            (n.num_blocks >= 0, "network.num_blocks must be >= 0"),
            (fin(n.local_distance_scale) and n.local_distance_scale > 0
             and fin(n.global_distance_scale) and n.global_distance_scale > 0,
             "network distance scales must be finite and > 0"),
            (s.normal_k >= 3, "sampling.normal_k must be >= 3"),
            (s.min_points >= 1, "sampling.min_points must be >= 1"),
            (s.max_points is None or s.max_points >= 1, "sampling.max_points must be >= 1 or null"),
            (s.global_partners is None or s.global_partners >= 1, "sampling.global_partners must be >= 1 or null"),
            (s.normal_radius is None or (fin(s.normal_radius) and s.normal_radius > 0),
             "sampling.normal_radius must be > 0 or null"),
            (fin(s.support_radius) and fin(s.voxel_size), "sampling lengths must be finite"),
            (fin(e.inlier_threshold) and e.inlier_threshold > 0, "estimator.inlier_threshold must be > 0"),
            (e.ransac_iterations >= 1 and e.ransac_n >= 3, "estimator: ransac_iterations >= 1, ransac_n >= 3"),
            (m.sinkhorn_iterations >= 0 and m.interpolation_k >= 1, "matching: sinkhorn_iterations >= 0, interpolation_k >= 1"),
        ]
        checks += [
            (s.num_nodes >= 4, "sampling.num_nodes must be >= 4"),
            (s.support_radius > 0, "sampling.support_radius must be > 0"),
            (s.support_points >= 1 and s.vicinity_points >= 1, "group sizes must be >= 1"),
            (s.voxel_size >= 0, "sampling.voxel_size must be >= 0"),
            (s.normal_orientation in ("sensor", "centroid"), "sampling.normal_orientation: sensor|centroid"),
            (n.descriptor_dim % n.num_heads == 0, "network.descriptor_dim must be divisible by num_heads"),
            (n.pointnet_norm in ("instance", "layer"), "network.pointnet_norm: instance|layer"),
            (n.pointnet_pool in ("max", "max+mean"), "network.pointnet_pool: max|max+mean"),
            (n.local_input in LOCAL_INPUTS, f"network.local_input must be one of {LOCAL_INPUTS}"),
            (n.global_input in GLOBAL_INPUTS, f"network.global_input must be one of {GLOBAL_INPUTS}"),
            (isinstance(n.structural_neighbors, int) and n.structural_neighbors >= 0,
             "network.structural_neighbors must be an integer >= 0"),
            (isinstance(n.neighborhood_nodes, int) and not isinstance(n.neighborhood_nodes, bool)
             and n.neighborhood_nodes >= 0, "network.neighborhood_nodes must be an integer >= 0"),
            (e.sc2_k1 >= e.sc2_k2 >= 3 and e.sc2_seeds >= 1 and e.sc2_max_correspondences >= 3,
             "estimator.sc2_*: need sc2_k1 >= sc2_k2 >= 3, sc2_seeds >= 1, sc2_max_correspondences >= 3"),
            (m.num_node_pairs >= 1, "matching.num_node_pairs must be >= 1"),
            (m.node_selection in ("distance", "hub"),
             f"matching.node_selection must be 'distance' or 'hub', got {m.node_selection!r}"),
            (is_int(m.hub_neighbors) and m.hub_neighbors >= 1,
             f"matching.hub_neighbors must be an integer >= 1, got {m.hub_neighbors!r}"),
            (is_int(m.consensus_candidates) and 0 <= m.consensus_candidates <= 8192,
             f"matching.consensus_candidates must be an integer in [0, 8192], got {m.consensus_candidates!r}"),
            (fin(m.consensus_radius) and m.consensus_radius > 0,
             f"matching.consensus_radius must be > 0, got {m.consensus_radius!r}"),
            (fin(m.consensus_share) and 0 < m.consensus_share <= 1,
             f"matching.consensus_share must be in (0, 1], got {m.consensus_share!r}"),
            (isinstance(m.consensus_arbiter, bool),
             f"matching.consensus_arbiter must be true or false, got {m.consensus_arbiter!r}"),
            (m.matches_per_row >= 0, "matching.matches_per_row must be >= 0"),
            (isinstance(n.overlap_head, bool), f"network.overlap_head must be true or false, got {n.overlap_head!r}"),
            (isinstance(m.overlap_weight, (int, float)) and fin(m.overlap_weight) and m.overlap_weight >= 0,
             f"matching.overlap_weight must be a number >= 0, got {m.overlap_weight!r}"),
            (m.overlap_weight == 0 or n.overlap_head,
             "matching.overlap_weight > 0 needs network.overlap_head: true (and weights with the head)"),
            (isinstance(t.overlap_loss_weight, (int, float)) and fin(t.overlap_loss_weight) and t.overlap_loss_weight >= 0,
             f"training.overlap_loss_weight must be a number >= 0, got {t.overlap_loss_weight!r}"),
            (isinstance(t.overlap_head_lr, (int, float)) and fin(t.overlap_head_lr) and t.overlap_head_lr >= 0,
             f"training.overlap_head_lr must be a number >= 0, got {t.overlap_head_lr!r}"),
            (t.overlap_loss_weight == 0 or n.overlap_head,
             "training.overlap_loss_weight > 0 needs network.overlap_head: true"),
            (isinstance(m.fpfh_matches, int) and m.fpfh_matches >= 0, "matching.fpfh_matches must be an integer >= 0"),
            (m.fpfh_matches == 0 or s.voxel_size > 0,
             "matching.fpfh_matches needs sampling.voxel_size > 0 (the FPFH radius is 5 voxels)"),
            (isinstance(m.fpfh_fusion, (int, float)) and not isinstance(m.fpfh_fusion, bool)
             and fin(m.fpfh_fusion) and m.fpfh_fusion >= 0,
             f"matching.fpfh_fusion must be a number >= 0, got {m.fpfh_fusion!r}"),
            (m.fpfh_fusion == 0 or m.fpfh_matches > 0,
             "matching.fpfh_fusion > 0 needs matching.fpfh_matches > 0 (the fused features are the FPFH matches')"),
            (isinstance(m.fpfh_points, int) and not isinstance(m.fpfh_points, bool) and m.fpfh_points >= 0,
             f"matching.fpfh_points must be an integer >= 0, got {m.fpfh_points!r}"),
            (isinstance(m.coarse_to_fine, bool),
             f"matching.coarse_to_fine must be true or false, got {m.coarse_to_fine!r}"),
            (m.coarse_to_fine or m.fpfh_matches > 0,
             "matching.coarse_to_fine: false needs matching.fpfh_matches > 0 (else nothing is matched)"),
            (isinstance(m.fpfh_pose, bool), f"matching.fpfh_pose must be true or false, got {m.fpfh_pose!r}"),
            (is_int(m.fpfh_pose_below) and m.fpfh_pose_below >= 0,
             f"matching.fpfh_pose_below must be an integer >= 0, got {m.fpfh_pose_below!r}"),
            (is_int(m.fpfh_pose_points) and m.fpfh_pose_points >= 0,
             f"matching.fpfh_pose_points must be an integer >= 0, got {m.fpfh_pose_points!r}"),
            (m.fpfh_pose_icp_scales is None or (isinstance(m.fpfh_pose_icp_scales, (list, tuple))
             and all(isinstance(x, (int, float)) and not isinstance(x, bool) and x > 0
                     for x in m.fpfh_pose_icp_scales)),
             "matching.fpfh_pose_icp_scales must be null or a list of positive numbers, "
             f"got {m.fpfh_pose_icp_scales!r}"),
            (isinstance(e.icp_scales, (list, tuple)) and len(e.icp_scales) >= 1
             and all(isinstance(x, (int, float)) and x > 0 for x in e.icp_scales),
             "estimator.icp_scales must be a non-empty list of positive numbers"),
            (isinstance(e.icp_coarse_points, int) and e.icp_coarse_points >= 0,
             "estimator.icp_coarse_points must be an integer >= 0"),
            (isinstance(e.icp_keep_support, bool),
             f"estimator.icp_keep_support must be true or false, got {e.icp_keep_support!r}"),
            (isinstance(e.icp_hypotheses, int) and e.icp_hypotheses >= 0,
             "estimator.icp_hypotheses must be an integer >= 0"),
            (isinstance(e.icp_hypothesis_points, int) and e.icp_hypothesis_points >= 3,
             "estimator.icp_hypothesis_points must be an integer >= 3"),
            (isinstance(e.restarts, int) and not isinstance(e.restarts, bool) and e.restarts >= 1,
             "estimator.restarts must be an integer >= 1"),
        ]
        for ok, msg in checks:
            if not ok:
                raise InputError(f"invalid configuration: {msg}")


def available_presets() -> list[str]:
    return sorted(p.stem for p in PRESET_DIR.glob("*.yaml"))


def read_config_yaml(path: str | Path, what: str = "config file") -> dict[str, Any]:
    """The mapping of a YAML config with ``extends:`` resolved.

    ``extends: other.yaml`` (a path relative to the file) starts from that file's own resolved
    mapping, and this file's keys override it section by section (nested mappings merge;
    everything else, lists included, replaces). ``base:`` stays the preset the sections build
    on, and comes from the extended file unless this one names its own. So a comparison or a
    further training stage says only what it changes."""
    return _read_config_yaml(Path(path), what, ())


def _read_config_yaml(p: Path, what: str, chain: tuple[Path, ...]) -> dict[str, Any]:
    if not p.is_file():
        if chain:
            raise InputError(f"{what} {chain[-1]} extends {p}, which does not exist")
        raise InputError(f"{what} not found: {p}")
    if p.resolve() in chain:
        loop = " -> ".join(str(c) for c in (*chain, p.resolve()))
        raise InputError(f"{what}s extend each other in a loop: {loop}")
    try:
        data = yaml.safe_load(p.read_text()) or {}
    except yaml.YAMLError as e:
        raise InputError(f"{what} {p} is not valid YAML: {e}") from e
    if not isinstance(data, dict):
        raise InputError(f"{what} {p} must hold a mapping")
    parent = data.pop("extends", None)
    if parent is None:
        return data
    if not isinstance(parent, str) or not parent:
        raise InputError(f"{what} {p}: extends must be the path of another YAML file, got {parent!r}")
    return deep_merge(_read_config_yaml(p.parent / parent, what, (*chain, p.resolve())), data)


def yaml_base_presets(path: str | Path) -> list[str]:
    """The presets a YAML config builds on, nearest first (its ``base``, that preset's
    ``base``, ...); empty when it names none. The file is assumed readable (``from_yaml``)."""
    data = read_config_yaml(path)
    chain: list[str] = []
    base = data.get("base")
    while base and base not in chain:
        chain.append(str(base))
        p = PRESET_DIR / f"{base}.yaml"
        base = (yaml.safe_load(p.read_text()) or {}).get("base") if p.is_file() else None
    return chain


def preset_dict(name: str) -> dict[str, Any]:
    p = PRESET_DIR / f"{name}.yaml"
    if not p.is_file():
        raise InputError(f"unknown preset {name!r}; available: {', '.join(available_presets())}")
    data = yaml.safe_load(p.read_text()) or {}
    base = data.pop("base", None)
    return deep_merge(preset_dict(base), data) if base else data


def deep_merge(a: dict, b: dict) -> dict:
    out = dict(a)
    for k, v in (b or {}).items():
        out[k] = deep_merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _lists(x):
    if isinstance(x, dict):
        return {k: _lists(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_lists(v) for v in x]
    return x


def build_dataclass(cls, data: dict, where: str):
    if not isinstance(data, dict):
        raise InputError(f"{where} must be a mapping, got {type(data).__name__}")
    hints = get_type_hints(cls)
    known = {f.name for f in fields(cls)}
    unknown = set(data) - known
    if unknown:
        raise InputError(f"unknown {where} keys: {', '.join(sorted(unknown))}")
    kwargs = {}
    for f in fields(cls):
        if f.name not in data:
            continue
        v, tp = data[f.name], hints[f.name]
        if dataclasses.is_dataclass(tp):
            kwargs[f.name] = build_dataclass(tp, v, f"{where}.{f.name}")
        else:
            kwargs[f.name] = _coerce(v, tp, f"{where}.{f.name}")
    return cls(**kwargs)


def _coerce(v, tp, where):
    origin = get_origin(tp)
    args = get_args(tp)
    if v is None:
        if type(None) in args:
            return None
        raise InputError(f"{where} must not be null")
    if origin is tuple:  # tuple[X, ...]: every element coerced to X
        if not isinstance(v, (list, tuple)):
            raise InputError(f"{where} must be a list")
        kind = float if args and args[0] is float else int
        if not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
                   and (kind is float or float(x).is_integer()) for x in v):
            raise InputError(f"{where} must be a list of {'numbers' if kind is float else 'integers'}, got {v!r}")
        return tuple(kind(x) for x in v)
    if type(None) in args:  # Optional[X]
        tp = next(a for a in args if a is not type(None))
    try:
        if tp is bool:
            if not isinstance(v, bool):
                raise TypeError
            return v
        if tp in (int, float):
            if isinstance(v, bool):
                raise TypeError
            if tp is float:
                return float(v)
            if not float(v).is_integer():
                raise ValueError
            return int(v)
        if tp is str:
            if not isinstance(v, str):
                raise TypeError
            return v
    except (TypeError, ValueError) as e:
        raise InputError(f"{where} has the wrong type: {v!r}") from e
    return v

