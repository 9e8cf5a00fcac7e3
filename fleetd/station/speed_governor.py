"""How much of its speed the group may use while someone lags: the share falls from 1 to 0 as a
lag grows from where slowing starts to where it stops.

Used twice: the leader's speed while followers lag their slots (`Group.leader_speed_factor`), and
the trajectory's clock while the leader lags its moving reference (`LeaderRoute.reference`)."""
from __future__ import annotations


def lag_factor(lag_m: float, slowdown_m: float, stop_m: float) -> float:
    """1 up to ``slowdown_m`` of lag (metres), falling linearly to 0 at ``stop_m`` and beyond
    (a step at ``stop_m`` when ``stop_m <= slowdown_m``)."""
    if stop_m > slowdown_m:
        return min(1.0, max(0.0, (stop_m - lag_m) / (stop_m - slowdown_m)))
    return float(lag_m < stop_m)
