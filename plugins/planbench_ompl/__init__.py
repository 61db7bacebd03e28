"""OMPL baselines: RRT*, Informed RRT*, SORRT*, BIT*, PRM*, FMT*, RRTConnect and KPIECE1 on grid maps.

Reeds-Shepp space by default (Dubins and plain SE2 as a parameter), a disc robot checked against the
grid's unit obstacle squares, and each plan in its own child process so that a crash or hang of
OMPL's C++ costs one run. See ``params.py`` for the car model and measured defaults.
"""
from planbench.hookspecs import hookimpl

from planbench_ompl.params import OmplParams, ackermann_radius
from planbench_ompl.planners import PLANNERS, OmplPlanner, run_worker

__all__ = ["OmplParams", "OmplPlanner", "PLANNERS", "ackermann_radius", "run_worker"]


@hookimpl
def register_planners(register):
    for cls in PLANNERS:
        register(cls)
