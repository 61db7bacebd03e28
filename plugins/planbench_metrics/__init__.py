"""Built-in per-path metrics (their definitions live in planbench.metrics)."""
import math

from planbench import metrics as m
from planbench.formats import Metric
from planbench import hookimpl


def _radius(path, problem) -> float:
    r = m.min_turn_radius(path)
    return math.nan if r is None else r  # NaN (stored as null): a straight path has no turning radius


@hookimpl
def register_metrics(register):
    register(Metric("length", lambda path, problem: m.length(path), "Euclidean length in cells"))
    register(Metric("turns", lambda path, problem: m.turns(path), f"turning stretches (heading changes > {m.TURN_TOL} rad)"))
    register(Metric("max_curvature", lambda path, problem: m.max_curvature(path), "1 / min turn radius: inf at a polyline kink, 1/cell"))
    register(Metric("min_turn_radius", _radius, "0 at a polyline kink, arc radius of a verified curve, null when straight"))
    register(Metric("heading_change", lambda path, problem: m.heading_change(path), "total absolute heading change, rad"))
    register(Metric("aol", lambda path, problem: m.angle_over_length(path), "angle over length (Bench-MR), rad per cell"))
    register(Metric("min_clearance", m.min_clearance, "closest approach to an obstacle square, cells"))
