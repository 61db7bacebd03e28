"""Kinematic planning for a car with a minimum turning radius: hybrid A* and the rs-shortcut smoother.

Reeds-Shepp and Dubins curves are computed here (``curves.py``, compiled with numba); collision is
checked for the same disc robot as the OMPL plugin, every ``sample_step`` along each motion, so the
referee's exact check of the returned samples always agrees. Both claim headings and a turning radius,
which the referee verifies.
"""
from planbench.hookspecs import hookimpl

from planbench_kinematic.planners import HybridAStar, HybridParams
from planbench_kinematic.smoother import RsShortcut, RsShortcutParams

__all__ = ["HybridAStar", "HybridParams", "RsShortcut", "RsShortcutParams"]


@hookimpl
def register_planners(register):
    register(HybridAStar)


@hookimpl
def register_smoothers(register):
    register(RsShortcut)
