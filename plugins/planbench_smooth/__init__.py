"""Built-in path smoothers: the paper's safe Bezier (Eq. 15) and line-of-sight shortcutting."""
from planbench.hookspecs import hookimpl

from planbench_smooth.bezier import BezierSmoother, bezier_curve
from planbench_smooth.shortcut import ShortcutSmoother

__all__ = ["BezierSmoother", "ShortcutSmoother", "bezier_curve"]


@hookimpl
def register_smoothers(register):
    register(BezierSmoother)
    register(ShortcutSmoother)
