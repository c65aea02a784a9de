"""Configuration: every settings model and its validators, one namespace.

``files``: the TOML files (``field.toml``, ``retrieval.toml``) and their loading; ``network``: the network model
and the messaging modes; ``args``: the command-line values every console script checks. The models hold no
behaviour beyond their validators: the code that uses them lives in the layers above (docs/architecture.md).
"""

from casecoord.config.files import (
    BallConfig,
    ConfigError,
    CoordinationConfig,
    FieldConfig,
    FieldGeometry,
    GrabConfig,
    KickConfig,
    LibraryLimits,
    LocalisationConfig,
    OpponentsConfig,
    PerceptionConfig,
    PlayLimits,
    RefereeConfig,
    RetrievalConfig,
    RobotConfig,
    SimConfig,
    Strict,
    config_dir,
    load_field_config,
    load_model,
    load_retrieval_config,
    read_toml,
)
from casecoord.config.network import BusConfig, BusConfigError, ChannelConfig, MessagingConfig

__all__ = [
    "BallConfig", "BusConfig", "BusConfigError", "ChannelConfig", "ConfigError", "CoordinationConfig",
    "FieldConfig", "FieldGeometry", "GrabConfig", "KickConfig", "LibraryLimits", "LocalisationConfig",
    "MessagingConfig", "OpponentsConfig", "PerceptionConfig", "PlayLimits", "RefereeConfig", "RetrievalConfig",
    "RobotConfig", "SimConfig", "Strict", "config_dir", "load_field_config", "load_model", "load_retrieval_config",
    "read_toml",
]
