"""Finds plugins through the ``planbench`` entry-point group and collects what they register."""
from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import pluggy

from planbench import hookspecs
from planbench.core.interfaces import Planner, Smoother
from planbench.errors import PluginError, UnknownPluginError
from planbench.formats import MapFormat, Metric

ENTRY_POINT_GROUP = "planbench"


@dataclass
class Registry:
    """Everything the installed plugins registered, by name."""

    planners: dict[str, type[Planner]] = field(default_factory=dict)
    smoothers: dict[str, type[Smoother]] = field(default_factory=dict)
    formats: dict[str, MapFormat] = field(default_factory=dict)
    metrics: dict[str, Metric] = field(default_factory=dict)
    origins: dict[str, str] = field(default_factory=dict)  # "planner:aco" -> distribution name
    broken: dict[str, str] = field(default_factory=dict)  # entry point -> load error

    def planner(self, name: str) -> type[Planner]:
        return self._get("planner", self.planners, name)

    def smoother(self, name: str) -> type[Smoother]:
        return self._get("smoother", self.smoothers, name)

    @staticmethod
    def _get(kind: str, table: dict[str, Any], name: str) -> Any:
        try:
            return table[name]
        except KeyError:
            raise UnknownPluginError(
                f"unknown {kind} {name!r}; installed: {', '.join(sorted(table)) or '(none)'} (see `planbench plugins`)"
            ) from None


def _collector(reg: Registry, kind: str, table: dict[str, Any], origin: str):
    def register(obj: Any) -> None:
        name = obj.name
        if name in table:
            raise PluginError(f"{kind} {name!r} is registered twice ({reg.origins[f'{kind}:{name}']} and {origin})")
        table[name] = obj
        reg.origins[f"{kind}:{name}"] = origin

    return register


def build_registry(extra_plugins: tuple[Any, ...] = ()) -> Registry:
    """Load every entry point of the group (a broken one is recorded, not fatal) and run the hooks.

    Plugins are imported with stdout sent to stderr: a plugin that prints cannot corrupt our output."""
    from planbench.processes import stdout_to_stderr

    with stdout_to_stderr():
        return _build(extra_plugins)


def _build(extra_plugins: tuple[Any, ...]) -> Registry:
    pm = pluggy.PluginManager(ENTRY_POINT_GROUP)
    pm.add_hookspecs(hookspecs)
    reg = Registry()
    origin_of: dict[int, str] = {}
    for ep in sorted(importlib.metadata.entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
        if pm.get_plugin(ep.name) is not None:
            continue
        try:
            module = ep.load()
            pm.register(module, name=ep.name)
        except BaseException as exc:  # a plugin that cannot import must not take the others down
            if isinstance(exc, KeyboardInterrupt):
                raise
            reg.broken[ep.name] = f"{type(exc).__name__}: {exc}"
            continue
        origin_of[id(module)] = ep.dist.name if ep.dist else ep.name
    for plugin in extra_plugins:
        pm.register(plugin)
        origin_of[id(plugin)] = getattr(plugin, "__name__", "extra")
    hooks = (
        ("planner", reg.planners, "register_planners"),
        ("smoother", reg.smoothers, "register_smoothers"),
        ("format", reg.formats, "register_map_formats"),
        ("metric", reg.metrics, "register_metrics"),
    )
    for kind, table, hook in hooks:
        for impl in getattr(pm.hook, hook).get_hookimpls():
            origin = origin_of.get(id(impl.plugin), impl.plugin_name)
            try:
                impl.function(register=_collector(reg, kind, table, origin))
            except PluginError:
                raise
            except Exception as exc:
                reg.broken[f"{impl.plugin_name}.{hook}"] = f"{type(exc).__name__}: {exc}"
    return reg


@lru_cache(maxsize=1)
def registry() -> Registry:
    """The process-wide registry, built once."""
    return build_registry()
