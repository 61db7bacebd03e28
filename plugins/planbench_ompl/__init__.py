"""OMPL baselines: RRT*, Informed RRT*, SORRT*, BIT*, PRM*, FMT*, RRTConnect and KPIECE1 on grid maps.

Reeds-Shepp space by default (Dubins and plain SE2 as a parameter), a disc robot checked against the
grid's unit obstacle squares, and each plan in its own child process so that a crash or hang of
OMPL's C++ costs one run. See ``params.py`` for the car model and measured defaults. Declared lazily;
OMPL itself is imported only in the child process that plans.
"""
from importlib import import_module

from planbench import hookimpl

_M = "planbench_ompl.planners"
DECLARED = {
    "ompl-rrtstar": f"{_M}:RRTStar", "ompl-informed-rrtstar": f"{_M}:InformedRRTStar",
    "ompl-sorrtstar": f"{_M}:SORRTStar", "ompl-bitstar": f"{_M}:BITStar", "ompl-prmstar": f"{_M}:PRMStar",
    "ompl-fmt": f"{_M}:FMTStar", "ompl-rrtconnect": f"{_M}:RRTConnect", "ompl-kpiece1": f"{_M}:KPIECE1",
}
_EXPORTS = {"OmplParams": "planbench_ompl.params", "ackermann_radius": "planbench_ompl.params",
            "PLANNERS": _M, "OmplPlanner": _M, "run_worker": _M}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@hookimpl
def register_planners(register):
    for name, target in DECLARED.items():
        register.lazy(name, target)
