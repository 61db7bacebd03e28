"""Kinematic planning for a car with a minimum turning radius: hybrid A* and the rs-shortcut smoother.

Reeds-Shepp and Dubins curves are computed here (``curves.py``, compiled with numba); collision is
checked for the same disc robot as the OMPL plugin, every ``sample_step`` along each motion, so the
referee's exact check of the returned samples always agrees. Both claim headings and a turning radius,
which the referee verifies. Declared lazily: nothing compiled is imported until one of them is asked for.
"""
from importlib import import_module

from planbench import hookimpl

_EXPORTS = {"HybridAStar": "planbench_kinematic.planners", "HybridParams": "planbench_kinematic.planners",
            "RsShortcut": "planbench_kinematic.smoother", "RsShortcutParams": "planbench_kinematic.smoother"}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@hookimpl
def register_planners(register):
    register.lazy("hybrid-astar", "planbench_kinematic.planners:HybridAStar")


@hookimpl
def register_smoothers(register):
    register.lazy("rs-shortcut", "planbench_kinematic.smoother:RsShortcut")
