"""Global planning (algorithm layer): the `GlobalPlanner` seam and its implementations, chosen by
name (straight line, A*, Jump Point Search, D* Lite), the search kernels, shortcuts and
trajectories, and the Moving AI formats' parsers.

Belongs here: searches on grids and maps given as values.  Not here: when to plan and why
(`fleetd.station.route`), reading benchmark files (`fleetd.datasets`).
"""
from fleetd.planning.planner import PLANNERS, GlobalPlanner, NoPath, PlanningError, make_planner

LAYER = "algorithm"

__all__ = ["PLANNERS", "GlobalPlanner", "NoPath", "PlanningError", "make_planner"]
