"""Typed, frozen configuration loaded from YAML: defaults in `defaults.yaml`, user files override."""

from config.loader import ConfigError, load_config, load_section
from config.schema import (
    AppConfig,
    AppearanceConfig,
    CableConfig,
    CameraConfig,
    ComputeCostsConfig,
    PerceptionConfig,
    RobotConfig,
    SessionConfig,
    SimConfig,
    WorkspaceConfig,
)

__all__ = [
    "AppConfig",
    "AppearanceConfig",
    "CableConfig",
    "CameraConfig",
    "ComputeCostsConfig",
    "ConfigError",
    "PerceptionConfig",
    "RobotConfig",
    "SessionConfig",
    "SimConfig",
    "WorkspaceConfig",
    "load_config",
    "load_section",
]
