"""The Planner and Smoother interfaces and their frozen, validated parameter dataclasses."""
from __future__ import annotations

import dataclasses
import math
import typing
from abc import ABC, abstractmethod
from typing import Any, ClassVar, Literal, get_args, get_origin

from planbench.core.gridmap import GridMap
from planbench.core.model import Path, PlanResult, Problem
from planbench.errors import ParameterError
from planbench.seeds import INT64_MAX


@dataclasses.dataclass(frozen=True)
class NoParams:
    """For plugins without parameters."""


def _type_name(tp: Any) -> str:
    if get_origin(tp) is Literal:
        return "one of " + "|".join(str(a) for a in get_args(tp))
    return getattr(tp, "__name__", str(tp))


def _coerce(owner: str, name: str, tp: Any, value: Any) -> Any:
    """Turn a CLI/TOML value into the field's declared type, or say what was expected."""
    origin = get_origin(tp)
    bad = ParameterError(f"{owner}: parameter {name!r} expects {_type_name(tp)}, got {value!r}")
    if origin is Literal:
        allowed = get_args(tp)
        for a in allowed:
            if value == a or (isinstance(value, str) and value == str(a)):
                return a
        raise bad
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        args = [a for a in get_args(tp) if a is not type(None)]
        if value is None or (isinstance(value, str) and value.lower() in ("none", "null")):
            if type(None) in get_args(tp):
                return None
        for a in args:
            try:
                return _coerce(owner, name, a, value)
            except ParameterError:
                continue
        raise bad
    if tp is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in ("true", "1", "yes", "on"):
            return True
        if isinstance(value, str) and value.lower() in ("false", "0", "no", "off"):
            return False
        raise bad
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, (int, str)):
            raise bad
        try:
            v = int(value)
        except ValueError:
            raise bad from None
        if not -INT64_MAX - 1 <= v <= INT64_MAX:
            raise ParameterError(f"{owner}: parameter {name!r} = {v} does not fit a 64-bit integer")
        return v
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            raise bad
        try:
            v = float(value)
        except (ValueError, OverflowError):
            raise bad from None
        if not math.isfinite(v):
            raise ParameterError(f"{owner}: parameter {name!r} must be a finite number, got {value!r}")
        return v
    if tp is str:
        if isinstance(value, str):
            return value
        raise bad
    return value


def _check_bounds(owner: str, name: str, meta: Any, value: Any) -> None:
    """Optional field metadata ``min``/``max`` (inclusive) and ``gt`` (strict): sizes and times stay positive."""
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return
    if "gt" in meta and not value > meta["gt"]:
        raise ParameterError(f"{owner}: parameter {name!r} must be > {meta['gt']}, got {value}")
    if "min" in meta and not value >= meta["min"]:
        raise ParameterError(f"{owner}: parameter {name!r} must be >= {meta['min']}, got {value}")
    if "max" in meta and not value <= meta["max"]:
        raise ParameterError(f"{owner}: parameter {name!r} must be <= {meta['max']}, got {value}")


def make_params(owner: str, cls: type, overrides: dict[str, Any] | None) -> Any:
    """Build a frozen parameter dataclass from overrides, naming the owner and the allowed keys on error."""
    overrides = dict(overrides or {})
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(overrides) - set(fields))
    if unknown:
        allowed = ", ".join(sorted(fields)) or "(none)"
        raise ParameterError(f"{owner}: unknown parameter {unknown[0]!r}; allowed: {allowed}")
    values = {k: _coerce(owner, k, hints[k], v) for k, v in overrides.items()}
    for k, v in values.items():
        _check_bounds(owner, k, fields[k].metadata, v)
    try:
        return cls(**values)
    except (ValueError, TypeError) as exc:
        raise ParameterError(f"{owner}: {exc}") from None


def describe_params(cls: type) -> list[tuple[str, str, Any, str]]:
    """(name, type, default, doc) for each parameter; docs come from ``metadata={'doc': ...}``."""
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        default = f.default if f.default is not dataclasses.MISSING else (
            f.default_factory() if f.default_factory is not dataclasses.MISSING else None
        )
        out.append((f.name, _type_name(hints[f.name]), default, f.metadata.get("doc", "")))
    return out


def first_doc_line(obj: Any) -> str:
    doc = (obj.__doc__ or "").strip()
    return doc.splitlines()[0] if doc else ""


class Planner(ABC):
    """A path planner. ``Params`` is a frozen dataclass whose defaults are its source's."""

    name: ClassVar[str]
    Params: ClassVar[type] = NoParams
    version: ClassVar[str] = "1"
    # Whether returned paths are grid paths (cells set) or continuous polylines.
    grid: ClassVar[bool] = True

    def __init__(self, params: Any = None) -> None:
        self.params = params if params is not None else self.Params()

    @classmethod
    def configure(cls, overrides: dict[str, Any] | None = None) -> "Planner":
        return cls(make_params(f"planner {cls.name!r}", cls.Params, overrides))

    @abstractmethod
    def plan(self, problem: Problem, *, seed: int = 0, budget: float | None = None) -> PlanResult:
        """Plan on ``problem``; ``budget`` is a limit in seconds of the run's clock (``planbench.Deadline(budget)``: CPU
        seconds of this process unless the experiment says wall) where the planner honours one."""

    def prepare(self, grid: GridMap) -> None:
        """Per-map set-up kept off the clock (a distance field, a library's own grid, caches keyed by the map).

        The harness calls it once per map content per worker process, before any of this planner's runs on
        that map start their clock; ``plan`` must still work without it (the CLI's one-off ``plan`` may skip
        it). Keep what it builds keyed by the map (e.g. ``id(grid)`` or a dict on the planner): one planner
        object may be prepared for several maps before it plans on them. The default does nothing."""

    def warm_up(self, problem: Problem | None = None) -> None:
        """Load compiled code before the first timed run: by default, plan ``problem`` once.

        The harness calls it in each worker before the first run of this configuration, with a tiny problem of the
        run's kind (``planbench.warmup.tiny_problem``: its corner rule, robot radius and headings); None is a 4x4
        open map. Override it when a tiny problem does not reach every kernel the runs will (a larger map, say)."""
        from planbench.warmup import WARM_BUDGET, tiny_problem

        self.plan(problem if problem is not None else tiny_problem(), seed=0, budget=WARM_BUDGET)

    def default_smoother(self) -> str | None:
        """A smoother the harness applies when none is asked for (NMS-EACO's Bezier step); None by default."""
        return None


class Smoother(ABC):
    """Post-processes a path; must return a collision-free path or raise PluginError saying why not."""

    name: ClassVar[str]
    Params: ClassVar[type] = NoParams
    version: ClassVar[str] = "1"

    def __init__(self, params: Any = None) -> None:
        self.params = params if params is not None else self.Params()

    @classmethod
    def configure(cls, overrides: dict[str, Any] | None = None) -> "Smoother":
        return cls(make_params(f"smoother {cls.name!r}", cls.Params, overrides))

    def warm_up(self, problem: Problem | None = None) -> None:
        """Load compiled code before the first timed run: by default, smooth a one-turn grid path on ``problem``
        (the harness passes a tiny problem of the run's kind, as for planners; None is a 4x4 open map)."""
        from planbench.warmup import tiny_path, tiny_problem

        problem = problem if problem is not None else tiny_problem()
        self.smooth(tiny_path(problem), problem)

    @abstractmethod
    def smooth(self, path: Path, problem: Problem) -> Path:
        """A smoothed version of ``path`` that is still collision-free on ``problem.map``."""
