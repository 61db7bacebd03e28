"""Finds plugins through the ``planbench`` entry-point group and collects what they register.

Discovery imports each entry point's module and runs its ``register_*`` hooks, as any pluggy host does.
What a hook registers may be the object itself (``register(AStar)``: imported with the plugin, the
way every third-party plugin works unchanged) or a declaration that names it without importing it::

    @hookimpl
    def register_planners(register):
        register.lazy("astar", "planbench_search.planners:AStar")

A declared entry costs nothing until it is asked for (``registry().planner("astar")``, a lookup
``registry().planners["astar"]``, or a listing of values): then its module is imported once and the
object must carry the declared ``name``. Keep a plugin's top module light (declarations only) and
its planners, smoothers and formats cost their imports only in the commands that use them, so
``planbench plan --planner astar`` never loads numba kernels of ACO, scipy of a smoother or OMPL.
Names, origins and the fingerprint a worker is checked with are known without any import.
"""
from __future__ import annotations

import importlib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

from planbench.errors import PluginError, UnknownPluginError

ENTRY_POINT_GROUP = "planbench"


@dataclass(frozen=True)
class Declared:
    """A plugin object named by ``module:attribute``, imported the first time it is asked for."""

    kind: str
    name: str
    target: str
    origin: str

    def load(self) -> Any:
        module, _, attr = self.target.partition(":")
        try:
            obj = importlib.import_module(module)
            for part in attr.split(".") if attr else ():
                obj = getattr(obj, part)
        except Exception as exc:
            raise PluginError(f"{self.kind} {self.name!r} ({self.origin}) cannot be loaded from {self.target!r}: "
                              f"{type(exc).__name__}: {exc}") from None
        if self.kind == "format" and isinstance(obj, type):
            obj = obj()  # a format is registered as an instance; a declaration may name its class
        if getattr(obj, "name", None) != self.name:
            raise PluginError(f"{self.kind} declared as {self.name!r} by {self.origin} is named "
                              f"{getattr(obj, 'name', None)!r} in {self.target!r}")
        return obj


class PluginTable(Mapping):
    """Name -> plugin object; declared entries are imported on first lookup, names and ``in`` never import."""

    def __init__(self, items: Mapping[str, Any] | None = None) -> None:
        self._items: dict[str, Any] = dict(items or {})

    def __getitem__(self, name: str) -> Any:
        obj = self._items[name]
        if isinstance(obj, Declared):
            obj = self._items[name] = obj.load()
        return obj

    def __setitem__(self, name: str, obj: Any) -> None:
        self._items[name] = obj

    def __iter__(self) -> Iterator[str]:
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def __contains__(self, name: object) -> bool:
        return name in self._items

    def is_loaded(self, name: str) -> bool:
        """Whether ``name``'s object is imported already (a declared one not yet asked for is not)."""
        return not isinstance(self._items[name], Declared)

    def declared(self, name: str) -> Declared | None:
        """The declaration behind ``name`` when it was registered lazily and is not loaded yet."""
        obj = self._items[name]
        return obj if isinstance(obj, Declared) else None

    def __repr__(self) -> str:
        return f"PluginTable({sorted(self._items)})"


@dataclass
class Registry:
    """Everything the installed plugins registered, by name."""

    planners: PluginTable = field(default_factory=PluginTable)
    smoothers: PluginTable = field(default_factory=PluginTable)
    formats: PluginTable = field(default_factory=PluginTable)
    metrics: PluginTable = field(default_factory=PluginTable)
    origins: dict[str, str] = field(default_factory=dict)  # "planner:aco" -> distribution name
    broken: dict[str, str] = field(default_factory=dict)  # entry point -> load error
    stamps: dict[str, str] = field(default_factory=dict)  # "planner:aco" -> "dist version target" of a declared entry

    def __post_init__(self) -> None:
        for kind in ("planners", "smoothers", "formats", "metrics"):
            table = getattr(self, kind)
            if not isinstance(table, PluginTable):
                setattr(self, kind, PluginTable(table))

    def planner(self, name: str) -> Any:
        return self._get("planner", self.planners, name)

    def smoother(self, name: str) -> Any:
        return self._get("smoother", self.smoothers, name)

    @staticmethod
    def _get(kind: str, table: Mapping[str, Any], name: str) -> Any:
        if name not in table:
            raise UnknownPluginError(
                f"unknown {kind} {name!r}; installed: {', '.join(sorted(table)) or '(none)'} (see `planbench plugins`)"
            ) from None
        return table[name]

    def version(self, kind: str, name: str) -> str:
        """A planner's or smoother's identity for comparing processes, without importing a declared one."""
        table = self.planners if kind == "planner" else self.smoothers
        stamp = self.stamps.get(f"{kind}:{name}")
        return stamp if stamp is not None else str(table[name].version)

    def fingerprint(self) -> dict[str, Any]:
        """What this process registered: planner and smoother names with versions, and the plugins that failed."""
        return {
            "planners": {n: self.version("planner", n) for n in sorted(self.planners)},
            "smoothers": {n: self.version("smoother", n) for n in sorted(self.smoothers)},
            "broken": dict(sorted(self.broken.items())),
        }


class Register:
    """The ``register`` callable a hook receives: ``register(obj)`` now, or ``register.lazy(name, "mod:attr")``."""

    def __init__(self, reg: Registry, kind: str, table: PluginTable, origin: str, version: str) -> None:
        self._reg, self._kind, self._table, self._origin, self._version = reg, kind, table, origin, version

    def _add(self, name: str, obj: Any) -> None:
        if not isinstance(name, str) or not name:
            raise PluginError(f"{self._origin} registers a {self._kind} without a name: {obj!r}")
        if name in self._table:
            raise PluginError(f"{self._kind} {name!r} is registered twice "
                              f"({self._reg.origins[f'{self._kind}:{name}']} and {self._origin})")
        self._table[name] = obj
        self._reg.origins[f"{self._kind}:{name}"] = self._origin

    def __call__(self, obj: Any) -> None:
        self._add(getattr(obj, "name", None), obj)

    def lazy(self, name: str, target: str) -> None:
        """Declare ``name`` as the object at ``target`` ("package.module:Attribute"), imported when first asked for."""
        if ":" not in target:
            raise PluginError(f"{self._origin}: {self._kind} {name!r} must name 'module:attribute', got {target!r}")
        self._add(name, Declared(self._kind, name, target, self._origin))
        self._reg.stamps[f"{self._kind}:{name}"] = f"{self._origin} {self._version} {target}"


def build_registry(extra_plugins: tuple[Any, ...] = ()) -> Registry:
    """Load every entry point of the group (a broken one is recorded, not fatal) and run the hooks.

    Plugins are imported with stdout sent to stderr: a plugin that prints cannot corrupt our output."""
    from planbench.processes import stdout_to_stderr

    with stdout_to_stderr():
        return _build(extra_plugins)


def _build(extra_plugins: tuple[Any, ...]) -> Registry:
    import pluggy

    from planbench import hookspecs

    pm = pluggy.PluginManager(ENTRY_POINT_GROUP)
    pm.add_hookspecs(hookspecs)
    reg = Registry()
    origin_of: dict[int, tuple[str, str]] = {}
    import importlib.metadata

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
        origin_of[id(module)] = (ep.dist.name, ep.dist.version) if ep.dist else (ep.name, "")
    for plugin in extra_plugins:
        pm.register(plugin)
        origin_of[id(plugin)] = (getattr(plugin, "__name__", "extra"), "")
    hooks = (
        ("planner", reg.planners, "register_planners"),
        ("smoother", reg.smoothers, "register_smoothers"),
        ("format", reg.formats, "register_map_formats"),
        ("metric", reg.metrics, "register_metrics"),
    )
    for kind, table, hook in hooks:
        for impl in getattr(pm.hook, hook).get_hookimpls():
            origin, version = origin_of.get(id(impl.plugin), (impl.plugin_name, ""))
            try:
                impl.function(register=Register(reg, kind, table, origin, version))
            except PluginError:
                raise
            except Exception as exc:
                reg.broken[f"{impl.plugin_name}.{hook}"] = f"{type(exc).__name__}: {exc}"
    return reg


@lru_cache(maxsize=1)
def registry() -> Registry:
    """The process-wide registry, built once."""
    return build_registry()
