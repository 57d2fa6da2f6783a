"""Typed configuration: :class:`RigaConfig` and its sections, presets and YAML files.

    cfg = RigaConfig.preset("indoor")                 # a shipped preset
    cfg = RigaConfig.from_yaml("my.yaml")             # base: indoor (or another YAML), then overrides
    cfg = cfg.replace(policies={"restarts": 3})       # a changed copy
"""

from riga.config.estimation import (
    FPFH_CHOICES,
    MAX_RESTARTS,
    EstimatorConfig,
    FpfhMatchesOptions,
    IcpOptions,
    LgrOptions,
    PoliciesConfig,
    RansacOptions,
    Sc2Options,
    SecondPoseOptions,
    VerifyOptions,
)
from riga.config.loading import (
    PRESET_DIR,
    available_presets,
    build_dataclass,
    deep_merge,
    is_yaml_path,
    preset_dict,
    read_config_yaml,
    upgrade_legacy_keys,
    yaml_base_presets,
)
from riga.config.riga_config import ESTIMATOR_NAMES, RigaConfig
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

__all__ = [
    "RigaConfig", "SamplingConfig", "NetworkConfig", "MatchingConfig", "EstimatorConfig", "PoliciesConfig",
    "TrainingConfig", "RansacOptions", "LgrOptions", "Sc2Options", "IcpOptions", "SecondPoseOptions",
    "FpfhMatchesOptions", "VerifyOptions", "FPFH_CHOICES", "MAX_RESTARTS", "ESTIMATOR_NAMES", "PRESET_DIR", "available_presets", "build_dataclass",
    "deep_merge", "is_yaml_path", "preset_dict", "read_config_yaml", "upgrade_legacy_keys", "yaml_base_presets",
    "LOCAL_INPUTS", "GLOBAL_INPUTS", "POINT_FEATURES", "PPF_ENCODINGS",
]
