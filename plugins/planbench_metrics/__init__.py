"""Built-in per-path metrics (their definitions live in planbench.metrics)."""
from planbench import metrics as m
from planbench.formats import Metric
from planbench.hookspecs import hookimpl


@hookimpl
def register_metrics(register):
    register(Metric("length", lambda path, problem: m.length(path), "Euclidean length in cells"))
    register(Metric("turns", lambda path, problem: m.turns(path), f"heading changes > {m.TURN_TOL} rad"))
    register(Metric("max_curvature", lambda path, problem: m.max_curvature(path), "largest Menger curvature, 1/cell"))
    register(Metric("min_clearance", m.min_clearance, "closest approach to an obstacle square, cells"))
