"""The station's config file (config layer), documented in docs/config.md.

Belongs here: the pydantic models of the station's TOML and their mapping onto the
algorithms' parameters (e.g. `MapConfig.world_map`).  Not here: the algorithms.
"""
from fleetd.config.station import (
    ApiConfig,
    CameraConfig,
    DroneConfig,
    EscortConfig,
    MapConfig,
    MappingConfig,
    MissionConfig,
    ObstacleConfig,
    OccupancyConfig,
    OriginConfig,
    PlanningConfig,
    SafetyConfig,
    StationConfig,
)

LAYER = "config"

__all__ = ["ApiConfig", "CameraConfig", "DroneConfig", "EscortConfig", "MapConfig", "MappingConfig", "MissionConfig",
           "ObstacleConfig", "OccupancyConfig", "OriginConfig", "PlanningConfig", "SafetyConfig", "StationConfig"]
