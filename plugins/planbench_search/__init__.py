"""Built-in graph search: A*, Dijkstra and Theta*, compiled with numba."""
from planbench.hookspecs import hookimpl

from planbench_search.planners import AStar, Dijkstra, ThetaStar, distances_to

__all__ = ["AStar", "Dijkstra", "ThetaStar", "distances_to"]


@hookimpl
def register_planners(register):
    for cls in (AStar, Dijkstra, ThetaStar):
        register(cls)
