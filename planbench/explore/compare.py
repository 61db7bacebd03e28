"""The explorer's compare view (`planbench explore BASE NEW`): per matched entry and metric, a scatter of each problem's
base value against its new value with the diagonal, coloured by which side did better; a click on a point opens
that problem with the base and the new run's paths drawn on one map. The numbers are `planbench compare`'s.

The URL holds the view (``?entry=I&metric=M&problem=P``), as in the one-store explorer, so a link opens what you saw.
"""
from __future__ import annotations

import json
import sqlite3
from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import Any
from urllib.parse import parse_qs, urlencode

import numpy as np
import pandas as pd

from planbench.compare.matching import METRICS, Matching, Side, available_metrics, load_side, match
from planbench.compare.output import HEAD, rows, verdict_line
from planbench.compare.verdicts import MetricResult, compare_matching

COLOURS = {"better": "#2ca02c", "worse": "#d62728", "same": "#7f7f7f"}
SIDE_COLOURS = {"base": "#1f77b4", "new": "#ff7f0e"}


@dataclass
class CompareData:
    """Both stores, their matching and the comparison's results (computed once: stores opened read-only)."""

    base: Side
    new: Side
    matching: Matching
    metrics: list[str]
    results: list[MetricResult]

    def result(self, entry: int, metric: str) -> MetricResult | None:
        pair = self.matching.pairs[entry]
        label = pair.base_label if pair.base_label == pair.new_label else f"{pair.base_label} -> {pair.new_label}"
        return next((r for r in self.results if r.experiment == pair.experiment and r.label == label
                     and r.metric == metric), None)


def open_compare(base_path: str | FsPath, new_path: str | FsPath, alpha: float = 0.05) -> CompareData:
    base, new = load_side(base_path), load_side(new_path)
    metrics = available_metrics(base, new)
    matching = match(base, new, metrics)
    from planbench.errors import StoreError

    if not matching.pairs:
        raise StoreError(f"{base_path} and {new_path} have no entry in common (entries match by label, else planner name)")
    return CompareData(base, new, matching, metrics, compare_matching(matching, metrics, alpha))


@dataclass(frozen=True)
class CompareState:
    entry: int = 0
    metric: str = "final_length"
    problem: str | None = None

    def query(self) -> str:
        q: dict[str, object] = {"entry": self.entry, "metric": self.metric}
        if self.problem:
            q["problem"] = self.problem
        return "?" + urlencode(q)


def parse_state(search: str | None, data: CompareData) -> CompareState:
    """The state a URL asks for; an unknown entry or metric falls back to the first."""
    q = parse_qs((search or "").lstrip("?"))
    first = lambda k: (q.get(k) or [None])[0]  # noqa: E731
    try:
        entry = int(first("entry") or 0)
    except ValueError:
        entry = 0
    entry = entry if 0 <= entry < len(data.matching.pairs) else 0
    metric = first("metric") if first("metric") in data.metrics else data.metrics[0]
    return CompareState(entry, metric, first("problem") or None)


def entry_names(data: CompareData) -> list[str]:
    return [f"{p.experiment} / {p.base_label}" + (f" -> {p.new_label}" if p.new_label != p.base_label else "")
            for p in data.matching.pairs]


def scatter_figure(data: CompareData, st: CompareState) -> dict:
    """Base (x) against new (y) per problem, the diagonal, points coloured by which side did better."""
    pair = data.matching.pairs[st.entry]
    m = METRICS[st.metric]
    p = pair.problems
    b, a = p[f"base_{st.metric}"].to_numpy(dtype=float), p[f"new_{st.metric}"].to_numpy(dtype=float)
    keep = np.isfinite(a) & np.isfinite(b)
    d = np.round(a - b, 9)
    better = (d < 0) if m.lower_is_better else (d > 0)
    worse = (d > 0) if m.lower_is_better else (d < 0)
    traces: list[dict] = []
    lo = float(min(b[keep].min(), a[keep].min())) if keep.any() else 0.0
    hi = float(max(b[keep].max(), a[keep].max())) if keep.any() else 1.0
    traces.append({"type": "scatter", "x": [lo, hi], "y": [lo, hi], "mode": "lines", "name": "no change",
                   "line": {"color": "#999", "dash": "dash"}, "meta": ["", "diagonal"], "hoverinfo": "skip"})
    for kind, mask in (("better", better), ("worse", worse), ("same", ~better & ~worse)):
        sel = keep & mask
        traces.append({
            "type": "scatter", "mode": "markers", "name": f"new {kind} ({int(sel.sum())})" if kind != "same" else
            f"unchanged ({int(sel.sum())})", "x": b[sel].tolist(), "y": a[sel].tolist(),
            "marker": {"color": COLOURS[kind], "size": 9}, "meta": ["", kind],
            "text": p.loc[sel, "problem"].tolist(),
            "customdata": [CompareState(st.entry, st.metric, name).query() for name in p.loc[sel, "problem"]],
            "hovertemplate": "%{text}<br>base %{x:.4g}<br>new %{y:.4g}<extra></extra>"})
    title = f"{entry_names(data)[st.entry]}: {m.title} per problem ({m.unit})"
    return {"data": traces, "layout": {"title": {"text": title}, "xaxis": {"title": {"text": f"base ({m.unit})"}},
                                       "yaxis": {"title": {"text": f"new ({m.unit})"}, "scaleanchor": "x"},
                                       "height": 560, "clickmode": "event", "hovermode": "closest"}}


def _best_run(side: Side, pair_experiment: str, label: str, identity: str) -> pd.Series | None:
    r = side.runs[(side.runs["experiment"] == pair_experiment) & (side.runs["label"] == label)
                  & (side.runs["identity"] == identity) & side.runs["valid"]]
    if r.empty:
        return None
    return r.sort_values(["value_final_length", "seed"], kind="stable").iloc[0]


def _path_of(side: Side, run: pd.Series) -> np.ndarray | None:
    """The final path of one run (smoothed where accepted), read now from the store (read-only)."""
    with sqlite3.connect(f"{side.path.resolve().as_uri()}?mode=ro", uri=True) as db:
        row = db.execute("SELECT path, smoothed_path, smoothed_valid FROM runs WHERE campaign = ? AND key = ? LIMIT 1",
                         (run["campaign"], run["key"])).fetchone()
    if row is None:
        return None
    text = row[1] if row[1] and row[2] == 1 else row[0]
    if not text:
        return None
    pts = np.asarray(json.loads(text), dtype=float)
    return pts[:, :2] + 0.5 if pts.ndim == 2 and len(pts) else None


def pair_figure(data: CompareData, st: CompareState) -> tuple[dict | None, str]:
    """The problem's map with the base and the new run's paths (each side's best valid run), or a note why not."""
    from planbench.harness.store import Store

    pair = data.matching.pairs[st.entry]
    hit = pair.problems[pair.problems["problem"] == st.problem]
    if hit.empty:
        return None, f"{entry_names(data)[st.entry]} has no matched problem {st.problem!r}; click a point to open one"
    row = hit.iloc[0]
    with Store(data.base.path, create=False) as store:
        grid = store.load_map(row["campaign"], row["grid"])
    occ = np.asarray(grid.occupied, dtype=np.uint8)
    h, w = occ.shape
    traces: list[dict] = [{"type": "heatmap", "z": occ.tolist(), "x0": 0.5, "y0": 0.5, "dx": 1, "dy": 1,
                           "colorscale": [[0, "#ffffff"], [1, "#3b3b3b"]], "showscale": False, "hoverinfo": "skip",
                           "meta": ["", "map"]}]
    notes = []
    for tag, side, label in (("base", data.base, pair.base_label), ("new", data.new, pair.new_label)):
        run = _best_run(side, pair.experiment, label, row["identity"])
        pts = _path_of(side, run) if run is not None else None
        if pts is None:
            notes.append(f"{tag}: no valid path")
            continue
        length = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
        traces.append({"type": "scatter", "mode": "lines+markers", "x": pts[:, 0].tolist(), "y": pts[:, 1].tolist(),
                       "name": f"{tag}: {label} seed {int(run['seed'])} ({length:.3f})", "meta": [tag, "path"],
                       "line": {"color": SIDE_COLOURS[tag], "width": 3 if tag == "base" else 2},
                       "marker": {"size": 4}})
    for name, x, y, sym in (("start", row["start_x"], row["start_y"], "circle"), ("goal", row["goal_x"], row["goal_y"], "star")):
        traces.append({"type": "scatter", "mode": "markers", "x": [int(x) + 0.5], "y": [int(y) + 0.5], "name": name,
                       "marker": {"size": 13, "symbol": sym, "color": "#000"}, "meta": ["", name]})
    layout = {"title": {"text": f"{row['problem']}: base and new paths"}, "height": 620,
              "xaxis": {"range": [0, w], "constrain": "domain"}, "yaxis": {"range": [h, 0], "scaleanchor": "x"}}
    return {"data": traces, "layout": layout}, "; ".join(notes)


def results_table(data: CompareData) -> pd.DataFrame:
    return pd.DataFrame(rows(data.results), columns=HEAD)


def build_compare_app(data: CompareData):
    """The Dash app of the compare view (scripts served from the installed package, never a CDN)."""
    from dash import Dash, Input, Output, State, dash_table, dcc, html
    from dash.exceptions import PreventUpdate

    import html as html_text

    from planbench.explore.app import reraise
    from planbench.explore.guard import install

    app = Dash(__name__, title=html_text.escape(f"planbench explore: {data.base.path.name} vs {data.new.path.name}"),
               suppress_callback_exceptions=True, serve_locally=True, update_title=None, on_error=reraise)
    install(app.server)  # the same 4xx-and-one-line rule as the single-store explorer
    table = results_table(data)
    app.layout = html.Div([
        dcc.Location(id="url", refresh=False),
        html.Div([html.B(f"planbench explore: {data.base.path.name} (base) vs {data.new.path.name} (new)"),
                  html.P(verdict_line(data.results), id="verdict-line")],
                 style={"padding": "10px 0", "borderBottom": "1px solid #ccc"}),
        dash_table.DataTable(id="compare-table", columns=[{"name": c, "id": c} for c in table.columns],
                             data=table.to_dict("records"), sort_action="native", filter_action="native", page_size=25,
                             style_cell={"fontSize": "13px", "padding": "3px 8px", "textAlign": "left"},
                             style_header={"fontWeight": "bold"}),
        html.Div([html.Label("entry "), dcc.Dropdown(id="entry-select", clearable=False, style={"width": "360px"},
                                                     options=[{"label": n, "value": i} for i, n in enumerate(entry_names(data))]),
                  html.Label(" metric "), dcc.Dropdown(id="metric-select", clearable=False, style={"width": "240px"},
                                                       options=data.metrics)],
                 style={"display": "flex", "gap": "8px", "alignItems": "center", "margin": "10px 0"}),
        html.Div(id="compare-page"),
    ], style={"fontFamily": "system-ui, sans-serif", "margin": "0 auto", "maxWidth": "1400px", "padding": "0 16px"})

    @app.callback(Output("compare-page", "children"), Output("entry-select", "value"), Output("metric-select", "value"),
                  Input("url", "search"))
    def render(search):
        st = parse_state(search, data)
        parts: list[Any] = [dcc.Graph(id="scatter-graph", figure=scatter_figure(data, st), config={"displaylogo": False})]
        if st.problem:
            fig, note = pair_figure(data, st)
            if note:
                parts.append(html.P(note, className="note", id="pair-note"))
            if fig is not None:
                parts.append(dcc.Graph(id="pair-graph", figure=fig, config={"displaylogo": False}))
        return parts, st.entry, st.metric

    @app.callback(Output("url", "search", allow_duplicate=True), Input("entry-select", "value"),
                  Input("metric-select", "value"), State("url", "search"), prevent_initial_call=True)
    def choose(entry, metric, search):
        st = parse_state(search, data)
        if entry is None or metric is None or (entry, metric) == (st.entry, st.metric):
            raise PreventUpdate
        return CompareState(int(entry), metric, st.problem if entry == st.entry else None).query()

    @app.callback(Output("url", "search", allow_duplicate=True), Input("scatter-graph", "clickData"),
                  prevent_initial_call=True)
    def open_point(click):
        try:
            return click["points"][0]["customdata"]
        except (TypeError, KeyError, IndexError):
            raise PreventUpdate from None

    return app
