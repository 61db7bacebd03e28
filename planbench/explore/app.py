"""The live explorer: a Dash app whose only state is the URL query (see planbench.explore.state).

Every navigation (a link, the experiment or problem chooser, a click on a heat-map cell, a legend click hiding a
planner) writes the query; one callback turns the query into a page. A legend click only changes ``planners``,
so the page is not rebuilt for it (the figure already shows it).
"""
from __future__ import annotations

from typing import Any

import pandas as pd
from dash import Dash, Input, Output, State, dash_table, dcc, html, no_update
from dash.exceptions import PreventUpdate

from planbench.explore import tables
from planbench.explore.data import ExploreData, ProblemRef
from planbench.explore.state import ViewState, parse
from planbench.explore.views import ViewContent, experiment_view, problem_view

STYLE = {"fontFamily": "system-ui, sans-serif", "margin": "0 auto", "maxWidth": "1400px", "padding": "0 16px"}


def problem_link(ref: ProblemRef, planners: tuple[str, ...] | None = None) -> str:
    return ViewState("problem", ref.experiment, ref.slug, planners).query()


def _table(df: pd.DataFrame, table_id: str, markdown: tuple[str, ...] = (), page_size: int = 25) -> dash_table.DataTable:
    """A sortable, filterable table (Dash's native sorting and filtering); ``markdown`` columns hold links."""
    cols = [{"name": c, "id": c, **({"presentation": "markdown"} if c in markdown else {}),
             "type": "numeric" if pd.api.types.is_numeric_dtype(df[c]) else "text"} for c in df.columns]
    return dash_table.DataTable(id=table_id, columns=cols, data=df.to_dict("records"), sort_action="native",
                                filter_action="native", page_size=page_size, sort_mode="multi",
                                style_table={"overflowX": "auto"}, markdown_options={"link_target": "_self"},
                                style_cell={"fontSize": "13px", "padding": "3px 8px", "textAlign": "left"},
                                style_header={"fontWeight": "bold"})


def _md_link(text: str, href: str) -> str:
    return f"[{text.replace('[', '(').replace(']', ')')}]({href})"


def _nav(data: ExploreData) -> html.Div:
    links: list[Any] = [dcc.Link("Overview", href="?", id="nav-overview"), " · "]
    for ex in data.experiments:
        links += [dcc.Link(f"experiment {ex}", href=ViewState("experiment", ex).query()), " · "]
    n_failed = int((~data.runs["valid"]).sum())
    links.append(dcc.Link(f"Failures ({n_failed})", href="?view=failures", id="nav-failures"))
    return html.Div([html.B(f"planbench explore: {data.path.name} ({len(data.runs)} runs)"), html.Br(), *links],
                    style={"padding": "10px 0", "borderBottom": "1px solid #ccc"})


def _figures(v: ViewContent) -> list[Any]:
    return [dcc.Graph(id=gid, figure=fig, config={"displaylogo": False}) for gid, fig in v.figures]


def _overview(data: ExploreData) -> list[Any]:
    ex = tables.experiments_table(data)
    ex["experiment"] = [_md_link(e, ViewState("experiment", e).query()) for e in ex["experiment"]]
    return [html.H2("Campaign overview"),
            html.H3("Experiments"), _table(ex, "experiments-table", markdown=("experiment",)),
            html.H3("Planners (gaps per problem first, then across problems; rank by mean length per problem)"),
            _table(tables.planners_table(data), "planners-table"),
            html.H3("Maps"), _table(tables.maps_table(data), "maps-table")]


def _chooser(data: ExploreData, ex: str, current: str | None) -> Any:
    return html.Div([html.Label("experiment "), dcc.Dropdown(id="experiment-select", options=data.experiments, value=ex,
                                                             clearable=False, style={"width": "320px"}),
                     html.Label(" problem "), dcc.Dropdown(id="problem-select", value=current, clearable=False,
                                                           options=[p.slug for p in data.problems[ex]],
                                                           placeholder="open a problem...", style={"width": "420px"})],
                    style={"display": "flex", "gap": "8px", "alignItems": "center", "flexWrap": "wrap"})


def _experiment(data: ExploreData, st: ViewState) -> list[Any]:
    ex = st.experiment if st.experiment in data.problems else data.experiments[0]
    cache = data._cache.setdefault("experiment views", {})  # a store is read once: its statistics do not change
    if ex not in cache:
        cache[ex] = experiment_view(data, ex, problem_link)
    v = cache[ex]
    return [html.H2(v.title, id="view-title"), _chooser(data, ex, None),
            *[html.P(n, className="note") for n in v.notes],
            html.H3("Planners across problems"), _table(v.tables["planners"], "experiment-planners-table"), *_figures(v)]


def _problem(data: ExploreData, st: ViewState) -> list[Any]:
    ex = st.experiment if st.experiment in data.problems else data.experiments[0]
    ref = data.problem(ex, st.problem) if st.problem else None
    if ref is None:
        missing = [html.P(f"experiment {ex} has no problem {st.problem!r}; choose one:", className="note")] if st.problem else []
        return [html.H2(f"experiment {ex}", id="view-title"), *missing, _chooser(data, ex, None)]
    v = problem_view(data, ref, set(st.planners) if st.planners is not None else None)
    return [html.H2(v.title, id="view-title"), _chooser(data, ex, ref.slug),
            *[html.P(n, className="note") for n in v.notes], *_figures(v),
            html.H3("Runs"), _table(v.tables["runs"], "runs-table")]


def _failures(data: ExploreData) -> list[Any]:
    t, refs = tables.failures_table(data)
    t["problem"] = [_md_link(r.slug, problem_link(r)) for r in refs]
    return [html.H2(f"Failures: {len(t)} runs failed or were rejected by the referee", id="view-title"),
            _table(t, "failures-table", markdown=("problem",), page_size=50)]


def page(data: ExploreData, st: ViewState) -> list[Any]:
    """The page a state shows."""
    if st.view == "problem":
        return _problem(data, st)
    if st.view == "experiment":
        return _experiment(data, st)
    if st.view == "failures":
        return _failures(data)
    return _overview(data)


def planners_after_legend(restyle: Any, figure: dict, st: ViewState, labels: list[str]) -> tuple[str, ...] | None:
    """The planners shown after a legend click (Plotly's restyleData), from each best-path trace's ``meta`` label."""
    if not restyle or not isinstance(restyle, list) or len(restyle) < 2 or "visible" not in (restyle[0] or {}):
        raise PreventUpdate
    shown = list(labels if st.planners is None else st.planners)
    vis, idx = restyle[0]["visible"], restyle[1]
    traces = figure.get("data", [])
    for k, i in enumerate(idx):
        meta = traces[i].get("meta") if 0 <= i < len(traces) else None
        if not meta or meta[1] != "best":
            continue
        on = (vis[k] if isinstance(vis, list) else vis) is True
        if on and meta[0] not in shown:
            shown.append(meta[0])
        elif not on and meta[0] in shown:
            shown.remove(meta[0])
    ordered = tuple(l for l in labels if l in shown)
    return None if ordered == tuple(labels) else ordered


def build_app(data: ExploreData) -> Dash:
    """The Dash app over one opened store (its scripts served from the installed package, never from a CDN)."""
    app = Dash(__name__, title=f"planbench explore: {data.path.name}", suppress_callback_exceptions=True,
               serve_locally=True, update_title=None)
    app.layout = html.Div([dcc.Location(id="url", refresh=False), dcc.Store(id="page-state"), _nav(data),
                           dcc.Loading(html.Div(id="page"), delay_show=300)], style=STYLE)

    @app.callback(Output("page", "children"), Output("page-state", "data"), Input("url", "search"),
                  State("page-state", "data"))
    def render(search, previous):
        st = parse(search)
        if previous is not None and st.view == "problem" and st.same_page(parse(previous)):
            raise PreventUpdate  # a legend click changed only the planners shown
        return page(data, st), st.query()

    @app.callback(Output("url", "search", allow_duplicate=True), Input("problem-select", "value"),
                  State("experiment-select", "value"), State("url", "search"), prevent_initial_call=True)
    def choose_problem(slug, ex, search):
        st = parse(search)
        if not slug or (st.view == "problem" and st.problem == slug and st.experiment == ex):
            raise PreventUpdate
        return ViewState("problem", ex, slug, st.planners if st.experiment == ex else None).query()

    @app.callback(Output("url", "search", allow_duplicate=True), Input("experiment-select", "value"),
                  State("url", "search"), prevent_initial_call=True)
    def choose_experiment(ex, search):
        st = parse(search)
        if not ex or ex == st.experiment:
            raise PreventUpdate
        return ViewState("experiment", ex).query()

    @app.callback(Output("url", "search", allow_duplicate=True), Input("heatmap-graph", "clickData"),
                  prevent_initial_call=True)
    def open_cell(click):
        try:
            return click["points"][0]["customdata"]
        except (TypeError, KeyError, IndexError):
            raise PreventUpdate from None

    @app.callback(Output("url", "search", allow_duplicate=True), Input("map-graph", "restyleData"),
                  State("map-graph", "figure"), State("url", "search"), prevent_initial_call=True)
    def legend(restyle, figure, search):
        st = parse(search)
        if st.view != "problem" or st.experiment not in data.problems:
            raise PreventUpdate
        new = st.with_(planners=planners_after_legend(restyle, figure or {}, st, data.labels(st.experiment)))
        return no_update if new == st else new.query()

    return app
