"""Built-in path smoothers: the paper's safe Bezier (Eq. 15), a C2 B-spline and line-of-sight shortcutting."""
from planbench.hookspecs import hookimpl

from planbench_smooth.bezier import BezierSmoother, bezier_curve
from planbench_smooth.bspline import BsplineSmoother
from planbench_smooth.shortcut import ShortcutSmoother, line_of_sight

__all__ = ["BezierSmoother", "BsplineSmoother", "ShortcutSmoother", "bezier_curve", "line_of_sight"]


@hookimpl
def register_smoothers(register):
    register(BezierSmoother)
    register(BsplineSmoother)
    register(ShortcutSmoother)
