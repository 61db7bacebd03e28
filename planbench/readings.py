"""Readings of a paper: where its text leaves room, the decision a planner took, declared on the planner class so the
report's table of readings is generated from the code and cannot drift from it.

A planner declares ``readings = (Reading(...), ...)`` as a class attribute; a reading tied to a parameter shows each
entry's effective value of it, and one with ``when`` applies only where that switch is on.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Reading:
    """One decision: what the paper says (text or equation), what the planner does, and why."""

    topic: str
    paper: str
    ours: str
    why: str
    param: str | None = None  # the parameter that carries the decision (its value is shown per entry)
    when: str | None = None  # a boolean parameter that must be on for the reading to apply

    def applies(self, params: dict[str, Any]) -> bool:
        """Whether this reading concerns an entry with these effective parameters."""
        if self.param is not None and self.param not in params:
            return False
        return self.when is None or bool(params.get(self.when, False))


def readings_of(planner_cls: type) -> tuple[Reading, ...]:
    """The readings a planner class declares (none for a planner that reads no paper)."""
    return tuple(r for r in getattr(planner_cls, "readings", ()) if isinstance(r, Reading))


__all__ = ["Reading", "readings_of"]
