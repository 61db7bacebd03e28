"""The hooks a planbench plugin implements, each handed a ``register`` callable (pluggy).

``register(obj)`` registers an object at once; ``register.lazy(name, "module:Attribute")`` declares it
so that its module is imported only when the name is asked for (see ``planbench.registry``)."""
from __future__ import annotations

from typing import Callable

import pluggy

hookspec = pluggy.HookspecMarker("planbench")
hookimpl = pluggy.HookimplMarker("planbench")


@hookspec
def register_planners(register: Callable) -> None:
    """Call ``register(PlannerClass)`` (or ``register.lazy(name, "module:Class")``) for each planner provided."""


@hookspec
def register_smoothers(register: Callable) -> None:
    """Call ``register(SmootherClass)`` (or ``register.lazy(name, "module:Class")``) for each path smoother."""


@hookspec
def register_map_formats(register: Callable) -> None:
    """Call ``register(MapFormat())`` for each map file format."""


@hookspec
def register_metrics(register: Callable) -> None:
    """Call ``register(Metric(...))`` for each per-path metric the harness should compute."""
