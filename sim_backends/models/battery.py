"""A battery that drains with the current drawn (pure): voltage from the state of charge."""
from __future__ import annotations

from dataclasses import dataclass

CELL_FULL_V = 4.2
CELL_EMPTY_V = 3.3


@dataclass(frozen=True, slots=True)
class BatteryState:
    capacity_mah: float
    consumed_mah: float
    cells: int
    current_a: float = 0.0

    @property
    def remaining(self) -> float:
        """State of charge, 0..1."""
        return max(0.0, 1.0 - self.consumed_mah / self.capacity_mah)

    @property
    def voltage_v(self) -> float:
        # Linear in charge between empty and full, with a small sag under load.
        return self.cells * (CELL_EMPTY_V + (CELL_FULL_V - CELL_EMPTY_V) * self.remaining) - 0.01 * self.current_a


def drain(b: BatteryState, current_a: float, dt: float) -> BatteryState:
    return BatteryState(b.capacity_mah, b.consumed_mah + current_a * dt / 3.6, b.cells, current_a)
