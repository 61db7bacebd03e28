"""Search spaces from parameter dataclass metadata (``metadata["tune"]``), with a spec's ``tune = {...}`` overrides."""
from __future__ import annotations

import dataclasses
import typing
from typing import Any

from planbench.errors import SpecError


@dataclasses.dataclass(frozen=True)
class Dimension:
    """One searched parameter: a numeric range (int or float, optionally log) or a list of choices."""

    name: str
    kind: str  # "int", "float" or "choice"
    low: float | None = None
    high: float | None = None
    log: bool = False
    choices: tuple = ()

    def distribution(self):
        """The Optuna distribution of this dimension."""
        from optuna.distributions import CategoricalDistribution, FloatDistribution, IntDistribution

        if self.kind == "choice":
            return CategoricalDistribution(list(self.choices))
        if self.kind == "int":
            return IntDistribution(int(self.low), int(self.high), log=self.log)
        return FloatDistribution(float(self.low), float(self.high), log=self.log)


def _dimension(owner: str, name: str, tp: Any, spec: dict) -> Dimension:
    if "choices" in spec:
        choices = tuple(spec["choices"])
        if not choices:
            raise SpecError(f"{owner}: tune {name!r}: choices must not be empty")
        return Dimension(name, "choice", choices=choices)
    low, high, log = spec.get("low"), spec.get("high"), bool(spec.get("log", False))
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (low, high)) or not low < high:
        raise SpecError(f"{owner}: tune {name!r}: needs numbers low < high, got [{low!r}, {high!r}]")
    if log and low <= 0:
        raise SpecError(f"{owner}: tune {name!r}: a log range needs low > 0, got {low!r}")
    kind = "int" if tp is int else "float"
    if tp not in (int, float):
        raise SpecError(f"{owner}: tune {name!r}: a range needs a numeric parameter, this one is {tp!r}; give a list of choices")
    return Dimension(name, kind, low=low, high=high, log=log)


def _override(owner: str, name: str, value: Any, base: dict | None) -> dict | None:
    """A spec's ``tune`` value as a metadata-like dict: [low, high], [a, b, c] (choices), {low, high, log}, or false."""
    if value is False:
        return None
    if isinstance(value, dict):
        allowed = {"low", "high", "log", "choices"}
        if set(value) - allowed:
            raise SpecError(f"{owner}: tune {name!r}: unknown keys {sorted(set(value) - allowed)}; allowed: {sorted(allowed)}")
        return dict(value)
    if isinstance(value, list):
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        if numeric and len(value) == 2:
            return {"low": value[0], "high": value[1], "log": bool(base and base.get("log") and value[0] > 0)}
        return {"choices": value}
    raise SpecError(f"{owner}: tune {name!r} must be [low, high], a list of choices, a table {{low, high, log}} or false")


def search_space(params_cls: type, resolved: Any, overrides: dict[str, Any] | None = None, owner: str = "") -> list[Dimension]:
    """The dimensions searched for one planner entry, in field order.

    A field is searched when its metadata declares a range or choices and the strategy it belongs to (``when``)
    is on in ``resolved`` (the entry's configured parameters); a spec override replaces a field's space, adds one
    to a field without metadata, or (``false``) removes it. Fields named in the entry's ``params`` are searched
    anyway if they have a space: the entry's value is then only the starting point, not a fixed value.
    """
    overrides = dict(overrides or {})
    hints = typing.get_type_hints(params_cls)
    fields = {f.name: f for f in dataclasses.fields(params_cls)}
    unknown = sorted(set(overrides) - set(fields))
    if unknown:
        raise SpecError(f"{owner}: tune names unknown parameter {unknown[0]!r}; allowed: {', '.join(sorted(fields))}")
    dims = []
    for name, f in fields.items():
        base = f.metadata.get("tune")
        space = _override(owner, name, overrides[name], base) if name in overrides else base
        if space is None:
            continue
        when = (base or {}).get("when") if name not in overrides else None
        if when and not getattr(resolved, when, False):
            continue
        dims.append(_dimension(owner, name, hints[name], space))
    return dims
