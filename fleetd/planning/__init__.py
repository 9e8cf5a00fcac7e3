"""Global planning: the `GlobalPlanner` seam and its implementations, chosen by name."""
from fleetd.planning.planner import PLANNERS, GlobalPlanner, NoPath, PlanningError, make_planner

LAYER = "algorithm"

__all__ = ["PLANNERS", "GlobalPlanner", "NoPath", "PlanningError", "make_planner"]
