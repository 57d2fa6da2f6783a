"""``RigaConfig``: the whole configuration of a registration (and of training), typed.

Sections: ``sampling`` (preprocessing, grouping), ``network``, ``matching`` (coarse to fine),
``estimator`` (the pose, with one options object per estimator), ``policies`` (choices beyond the
paper around the estimator) and ``training`` (optimisation and the loss, stored with the weights).
Presets live in ``riga/configs/<name>.yaml``: the paper's sizes (``paper-3dmatch``,
``paper-modelnet``) for GPUs, and CPU presets (``indoor``, ``object``, ``outdoor``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from riga.config.estimation import EstimatorConfig, PoliciesConfig
from riga.config.loading import build_dataclass, deep_merge, plain_lists, preset_dict, read_config_yaml, upgrade_legacy_keys
from riga.config.sections import (
    GLOBAL_INPUTS,
    LOCAL_INPUTS,
    POINT_FEATURES,
    PPF_ENCODINGS,
    MatchingConfig,
    NetworkConfig,
    SamplingConfig,
    TrainingConfig,
)
from riga.argtypes import ESTIMATOR_NAMES, RESAMPLE_RULES  # riga.registration.estimators.ESTIMATORS (a test keeps them equal)
from riga.errors import InputError
from riga.validate import is_int



@dataclass
class RigaConfig:
    name: str = "custom"
    sampling: SamplingConfig = field(default_factory=SamplingConfig)
    network: NetworkConfig = field(default_factory=NetworkConfig)
    matching: MatchingConfig = field(default_factory=MatchingConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    policies: PoliciesConfig = field(default_factory=PoliciesConfig)
    training: TrainingConfig = field(default_factory=TrainingConfig)

    # ---- construction -------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "RigaConfig":
        """From a mapping (older spellings moved first: :func:`~riga.config.loading.upgrade_legacy_keys`)."""
        return build_dataclass(cls, upgrade_legacy_keys(data or {}), "config")

    @classmethod
    def from_yaml(cls, path: str | Path) -> "RigaConfig":
        data = read_config_yaml(path)
        data.pop("weights", None)  # which file the config reads: riga.model.weights.yaml_weights
        return cls.from_dict(data)

    @classmethod
    def preset(cls, name: str) -> "RigaConfig":
        return cls.from_dict(preset_dict(name))

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def to_yaml(self) -> str:
        return yaml.safe_dump(plain_lists(self.to_dict()), sort_keys=False)

    def replace(self, **sections: dict[str, Any]) -> "RigaConfig":
        """A copy with some fields changed: ``cfg.replace(sampling={"voxel_size": 0})`` (older
        spellings are accepted here too, and override the copy's own)."""
        return RigaConfig.from_dict(deep_merge(self.to_dict(), upgrade_legacy_keys(sections)))

    def validate(self) -> "RigaConfig":
        """Self, after every check of every section; an :class:`InputError` names the first that fails."""
        try:
            problems = self.problems()
        except (TypeError, ValueError, ZeroDivisionError, OverflowError) as exc:  # a value of the wrong kind
            raise InputError(f"invalid configuration: a value has the wrong type ({exc})") from None
        if problems:
            raise InputError(f"invalid configuration: {problems[0]}")
        return self

    def problems(self) -> list[str]:
        """The messages of the checks that fail, in order (empty: valid)."""
        s, n, m, e, p, t = self.sampling, self.network, self.matching, self.estimator, self.policies, self.training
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
            (m.sinkhorn_iterations >= 0 and m.interpolation_k >= 1, "matching: sinkhorn_iterations >= 0, interpolation_k >= 1"),
        ]
        checks += [
            (s.num_nodes >= 4, "sampling.num_nodes must be >= 4"),
            (s.support_radius > 0, "sampling.support_radius must be > 0"),
            (s.support_points >= 1 and s.vicinity_points >= 1, "group sizes must be >= 1"),
            (s.voxel_size >= 0, "sampling.voxel_size must be >= 0"),
            (s.resample in RESAMPLE_RULES, f"sampling.resample must be one of {', '.join(RESAMPLE_RULES)}"),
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
            (p.fpfh_matches.count == 0 or s.voxel_size > 0,
             "policies.fpfh_matches needs sampling.voxel_size > 0 (the FPFH radius is 5 voxels)"),
            (e.method in ESTIMATOR_NAMES, f"unknown estimator {e.method!r}; choose {', '.join(ESTIMATOR_NAMES)}"),
        ]
        checks += e.checks() + p.checks()
        return [msg for ok, msg in checks if not ok]
