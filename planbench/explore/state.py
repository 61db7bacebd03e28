"""The explorer's state in a URL query (``?view=problem&experiment=E&problem=P&planner=A&planner=B``), so a link is a view.

Planners shown are one ``planner`` key each (a label may hold a comma); a lone empty ``planner=`` means none shown,
and no ``planner`` key means all of them."""
from __future__ import annotations

from dataclasses import dataclass, replace
from urllib.parse import parse_qs, urlencode

VIEWS = ("overview", "experiment", "problem", "failures")


@dataclass(frozen=True)
class ViewState:
    """Which view, of which experiment and problem, with which planners shown (None: all of them)."""

    view: str = "overview"
    experiment: str | None = None
    problem: str | None = None
    planners: tuple[str, ...] | None = None
    runs: tuple[str, ...] = ()  # planners whose every-run trace is shown on the map (hidden by default)

    def query(self) -> str:
        """The URL query of this state ('' for the overview), with only the keys that are set."""
        q: dict[str, object] = {}
        if self.view != "overview":
            q["view"] = self.view
        if self.experiment:
            q["experiment"] = self.experiment
        if self.problem:
            q["problem"] = self.problem
        if self.planners is not None:
            q["planner"] = list(self.planners) or [""]
        if self.runs:
            q["runs"] = list(self.runs)
        return "?" + urlencode(q, doseq=True) if q else ""

    def with_(self, **changes) -> "ViewState":
        return replace(self, **changes)

    def same_page(self, other: "ViewState") -> bool:
        """True when only the planners shown differ: the page need not be rebuilt (the legend already shows it)."""
        return (self.view, self.experiment, self.problem) == (other.view, other.experiment, other.problem)


def parse(search: str | None) -> ViewState:
    """The state a URL query asks for; unknown views fall back to the overview, a problem alone implies its view.
    Anything but a string (a hand-made request) is a ValueError."""
    if search is not None and not isinstance(search, str):
        raise ValueError(f"a URL query is text, got {type(search).__name__}")
    q = parse_qs((search or "").lstrip("?"), keep_blank_values=True)
    first = lambda k: (q.get(k) or [None])[0] or None  # noqa: E731
    view = first("view") or ("problem" if first("problem") else "experiment" if first("experiment") else "overview")
    planners = q.get("planner")
    shown = tuple(p for p in planners if p) if planners is not None else None
    runs = tuple(dict.fromkeys(r for r in q.get("runs", []) if r))
    return ViewState(view if view in VIEWS else "overview", first("experiment"), first("problem"), shown, runs)
