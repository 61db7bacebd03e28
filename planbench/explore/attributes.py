"""Planner Arena's most used control: one attribute of the runs (length, final length, time, CPU time, memory, turns,
gap) as a box or violin per planner, on one problem (each run a point) or across an experiment's problems (each
problem a point: the planner's median there). One figure holds every attribute; its own menus switch them, so the
live app and the offline pages behave alike with no server round trip."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import pandas as pd

from planbench.harness.results import _final_time_s, problem_matrix


def _final_length(r: pd.DataFrame) -> pd.Series:
    """The final path's length: the smoothed path's where a smoother ran and the referee accepted it, else the planner's."""
    sm = r["smoothed_length"].astype(float)
    ok = r["smoothed_valid"].fillna(0).astype(bool) & np.isfinite(sm)
    return sm.where(ok, r["length"].astype(float)).where(r["valid"])


def _cpu(r: pd.DataFrame) -> pd.Series:
    return r["cpu_s"].astype(float) + r["smooth_cpu_s"].astype(float).fillna(0.0)


@dataclass(frozen=True)
class Attribute:
    """One plottable attribute: its menu name, axis title, how it is read from runs, and the columns it needs."""

    name: str
    axis: str
    value: Callable[[pd.DataFrame], pd.Series]
    needs: tuple[str, ...] = ()
    per_optimum: bool = False  # across problems, divided by each problem's optimum (lengths of problems differ)


ATTRIBUTES = (
    Attribute("length", "path length (cells)", lambda r: r["length"].astype(float).where(r["valid"]), per_optimum=True),
    Attribute("final length", "final path length (smoothed where a smoother ran)", _final_length, per_optimum=True),
    Attribute("time", "seconds (planner + smoother)", lambda r: _final_time_s(r)),
    Attribute("CPU time", "CPU seconds (planner + smoother)", _cpu, needs=("cpu_s",)),
    Attribute("memory", "peak memory (MB, resident)", lambda r: r["peak_rss_mb"].astype(float), needs=("peak_rss_mb",)),
    Attribute("turns", "turns", lambda r: r["turns"].astype(float).where(r["valid"])),
    Attribute("gap", "gap to the optimum, %", lambda r: r["gap_pct"].astype(float)),
)


def available(runs: pd.DataFrame) -> list[Attribute]:
    """The attributes this store can show: CPU time and memory only where its runs recorded them."""
    return [a for a in ATTRIBUTES if all(c in runs and runs[c].notna().any() for c in a.needs)]


def _values(a: Attribute, runs: pd.DataFrame, across: bool) -> pd.Series:
    v = a.value(runs)
    if not across:
        return v
    if a.per_optimum:
        opt = runs["optimum"].astype(float)
        v = v / opt.where(np.isfinite(opt) & (opt > 0))
    return v


def attribute_figure(runs: pd.DataFrame, labels: list[str], colour: dict[str, str], across: bool) -> dict:
    """Box plots per planner of every available attribute (the first shown), with menus for the attribute and for
    box or violin. ``across``: one point per problem (the planner's median there), lengths over the optimum."""
    attrs = available(runs)
    rows = {} if across else runs.groupby("label", sort=False).indices  # each planner's run positions, found once
    data: list[dict] = []
    spans: list[tuple[int, int]] = []
    for k, a in enumerate(attrs):
        v = _values(a, runs, across)
        m = problem_matrix(runs, v, "median") if across else None  # problems x planners: the median on each
        first = len(data)
        for label in labels:
            ys = (v.to_numpy(dtype=float)[rows[label]] if label in rows else []) if m is None else \
                (m[label].to_numpy(dtype=float) if label in m else [])
            ys = [float(y) for y in ys if np.isfinite(y)]
            data.append({"type": "box", "y": ys, "name": label, "marker": {"color": colour.get(label)},
                         "boxpoints": "all", "jitter": 0.4, "pointpos": 0, "visible": k == 0, "showlegend": False,
                         "meta": [label, a.name], "hovertemplate": f"{label}: %{{y:.4g}}<extra>{a.name}</extra>"})
        spans.append((first, len(data)))
    unit = "one point per problem: the planner's median there" if across else "one point per run"
    title = lambda a: f"{a.name} per planner ({unit}{'; length / optimum' if across and a.per_optimum else ''})"  # noqa: E731
    axis = lambda a: a.axis + (" / optimum" if across and a.per_optimum else "")  # noqa: E731
    buttons = [{"label": a.name, "method": "update",
                "args": [{"visible": [lo <= i < hi for i in range(len(data))]},
                         {"title.text": title(a), "yaxis.title.text": axis(a)}]} for a, (lo, hi) in zip(attrs, spans)]
    kinds = [{"label": "box", "method": "restyle", "args": [{"type": "box"}]},
             {"label": "violin", "method": "restyle", "args": [{"type": "violin", "box": {"visible": True}, "points": "all"}]}]
    layout = {"title": {"text": title(attrs[0]) if attrs else "no attribute recorded"}, "height": 420,
              "yaxis": {"title": {"text": axis(attrs[0]) if attrs else ""}, "zeroline": False},
              "margin": {"l": 60, "r": 10, "t": 90, "b": 60},
              "updatemenus": [{"buttons": buttons, "direction": "down", "x": 0, "y": 1.12, "xanchor": "left", "yanchor": "bottom",
                               "showactive": True, "name": "attribute"},
                              {"buttons": kinds, "type": "buttons", "direction": "left", "x": 0.3, "y": 1.12,
                               "xanchor": "left", "yanchor": "bottom", "showactive": True, "name": "kind"}]}
    return {"data": data, "layout": layout}
