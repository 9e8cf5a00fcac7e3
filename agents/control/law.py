"""The controller interface, its value types and the registry of implementations."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Protocol

from agents.geometry import Pose


@dataclass(frozen=True, slots=True)
class SlotReference:
    """Where the robot must be (world frame) and how that place itself moves."""

    pose: Pose
    v_ref_mps: float = 0.0
    omega_ref_radps: float = 0.0
    # For the formation-keeping law (S14): the group's velocity (world frame, m/s) and where the
    # neighbours are (world frame, m); the other laws ignore them.
    group_velocity: tuple[float, float] = (0.0, 0.0)
    neighbours: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True, slots=True)
class MotionLimits:
    v_max_mps: float
    omega_max_radps: float
    v_min_mps: float = 0.0   # < 0 allows driving backwards


class Controller(Protocol):
    """A law may set the class attribute ``uses_neighbours = True``: the agent then listens to the
    other robots' states and passes the near ones in `SlotReference.neighbours`."""

    def compute(self, pose: Pose, ref: SlotReference, limits: MotionLimits) -> tuple[float, float]:
        """Body-frame command (v in m/s, omega in rad/s) within ``limits``."""
        ...


REGISTRY: dict[str, Callable[..., Controller]] = {}


def register(name: str) -> Callable[[type], type]:
    def deco(cls: type) -> type:
        REGISTRY[name] = cls
        return cls
    return deco


def make_controller(name: str, **gains: float) -> Controller:
    try:
        factory = REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown controller {name!r}; known: {', '.join(sorted(REGISTRY))}") from None
    return factory(**gains)


def uses_neighbours(controller: Controller) -> bool:
    """Whether ``controller`` reads `SlotReference.neighbours` (so the agent must hear its peers)."""
    return bool(getattr(controller, "uses_neighbours", False))


def clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x
