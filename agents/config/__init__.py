"""Config (config layer): the agent's config file (`agent`), the bus's (`bus`) and the TOML
loader every process uses (`loading`: frozen pydantic models, errors naming file, key and
what is allowed).

Belongs here: pydantic models of config files and their mapping onto the algorithms'
parameter dataclasses.  Not here: algorithms (they take plain parameters), transports.
"""
from agents.config.agent import (
    AgentConfig,
    ControlConfig,
    DwaConfig,
    FusionConfig,
    InitialPose,
    LimitsConfig,
    WatchdogConfig,
)

LAYER = "config"

__all__ = ["AgentConfig", "ControlConfig", "DwaConfig", "FusionConfig", "InitialPose", "LimitsConfig",
           "WatchdogConfig"]
