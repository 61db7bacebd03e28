"""The data model and interfaces every plugin speaks."""
from planbench.core.gridmap import CORNER_RULES, GridMap
from planbench.core.interfaces import NoParams, Planner, Smoother, make_params
from planbench.core.model import Path, PlanResult, Problem

__all__ = ["CORNER_RULES", "GridMap", "NoParams", "Path", "PlanResult", "Planner", "Problem", "Smoother", "make_params"]
