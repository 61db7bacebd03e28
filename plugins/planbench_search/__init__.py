"""Built-in graph search: A*, Dijkstra and Theta*, compiled with numba.

Declared lazily: the numba kernels are imported only when one of these planners is asked for."""
from importlib import import_module

from planbench import hookimpl

DECLARED = {"astar": "planbench_search.planners:AStar", "dijkstra": "planbench_search.planners:Dijkstra",
            "thetastar": "planbench_search.planners:ThetaStar"}
_EXPORTS = {"AStar": "planbench_search.planners", "Dijkstra": "planbench_search.planners",
            "ThetaStar": "planbench_search.planners", "distances_to": "planbench_search.planners"}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@hookimpl
def register_planners(register):
    for name, target in DECLARED.items():
        register.lazy(name, target)
