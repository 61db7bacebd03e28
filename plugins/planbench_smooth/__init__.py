"""Built-in path smoothers: the paper's safe Bezier (Eq. 15), a C2 B-spline and line-of-sight shortcutting.

Declared lazily: scipy (the B-spline) is imported only when a smoother that needs it is asked for."""
from importlib import import_module

from planbench import hookimpl

DECLARED = {"bezier": "planbench_smooth.bezier:BezierSmoother", "bspline": "planbench_smooth.bspline:BsplineSmoother",
            "shortcut": "planbench_smooth.shortcut:ShortcutSmoother"}
_EXPORTS = {"BezierSmoother": "planbench_smooth.bezier", "bezier_curve": "planbench_smooth.bezier",
            "BsplineSmoother": "planbench_smooth.bspline", "ShortcutSmoother": "planbench_smooth.shortcut",
            "line_of_sight": "planbench_smooth.shortcut"}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@hookimpl
def register_smoothers(register):
    for name, target in DECLARED.items():
        register.lazy(name, target)
