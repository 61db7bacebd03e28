"""The live explorer: a Dash app whose only state is the URL query (see planbench.explore.state).

Every navigation (a link, the experiment or problem chooser, a click on a heat-map cell, a legend click hiding a
planner) writes the query; one callback turns the query into a page. A legend click only changes ``planners`` (or
``runs``), so the page is not rebuilt for it: the figures' visibility is patched to what the URL says, in both the
map and the convergence figure. Maps are PNGs served once per map (the browser caches them). Input that the
explorer's own pages never send is a 400 with one log line (planbench.explore.guard).
"""
from __future__ import annotations

import html as html_text
import threading
from typing import Any

import pandas as pd
from dash import Dash, Input, Output, Patch, State, dash_table, dcc, html, no_update
from dash.exceptions import PreventUpdate

from planbench.explore import tables
from planbench.explore.data import ExploreData, ProblemRef, open_store
from planbench.explore.figures import PATH_KINDS, visibility
from planbench.explore.guard import BadInput, install
from planbench.explore.mapimage import map_id
from planbench.explore.state import ViewState, parse
from planbench.explore.views import ViewContent, experiment_view, problem_view

MAP_ROUTE = "/_planbench/maps/"
POLL_MS = 5000  # how often an open page asks whether a campaign added runs to the store

STYLE = {"fontFamily": "system-ui, sans-serif", "margin": "0 auto", "maxWidth": "1400px", "padding": "0 16px"}


def problem_link(ref: ProblemRef, planners: tuple[str, ...] | None = None) -> str:
    return ViewState("problem", ref.experiment, ref.slug, planners).query()


def _table(df: pd.DataFrame, table_id: str, markdown: tuple[str, ...] = (), page_size: int = 25) -> dash_table.DataTable:
    """A sortable, filterable table (Dash's native sorting and filtering); ``markdown`` columns hold links."""
    cols = [{"name": c, "id": c, **({"presentation": "markdown"} if c in markdown else {}),
             "type": "numeric" if pd.api.types.is_numeric_dtype(df[c]) else "text"} for c in df.columns]
    wrap = [{"if": {"column_id": c}, "whiteSpace": "normal", "height": "auto", "minWidth": "240px", "maxWidth": "560px",
             "wordBreak": "break-all"} for c in df.columns if c == "reason"]  # a long reason wraps, never scrolls
    return dash_table.DataTable(id=table_id, columns=cols, data=df.to_dict("records"), sort_action="native",
                                filter_action="native", page_size=page_size, sort_mode="multi",
                                style_table={"overflowX": "auto"}, markdown_options={"link_target": "_self"},
                                style_cell={"fontSize": "13px", "padding": "3px 8px", "textAlign": "left"},
                                style_cell_conditional=wrap, style_header={"fontWeight": "bold"})


def _md_link(text: str, href: str) -> str:
    return f"[{text.replace('[', '(').replace(']', ')')}]({href})"


def _nav(data: ExploreData) -> html.Div:
    links: list[Any] = [dcc.Link("Overview", href="?", id="nav-overview"), " · "]
    for ex in data.experiments:
        links += [dcc.Link(f"experiment {ex}", href=ViewState("experiment", ex).query()), " · "]
    n_failed = int((~data.runs["valid"]).sum())
    links.append(dcc.Link(f"Failures ({n_failed})", href="?view=failures", id="nav-failures"))
    return html.Div([html.B(f"planbench explore: {data.path.name} ({len(data.runs)} runs)"), html.Br(), *links,
                     html.Div(id="stale-notice", style={"color": "#a33"})],
                    style={"padding": "10px 0", "borderBottom": "1px solid #ccc"})


def stale_notice(data: ExploreData, now: int) -> str:
    """What an open page says when the store has more runs than were read (a campaign still writing it)."""
    if now <= data.stored:
        return ""
    return (f"The store now holds {now} runs, {now - data.stored} more than when the explorer read it ({data.stored}): "
            "a campaign is still writing it. Reload the page to show them.")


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


def map_url(ref: ProblemRef) -> str:
    return f"{MAP_ROUTE}{map_id(ref.campaign, ref.grid)}.png"


def _problem(data: ExploreData, st: ViewState) -> list[Any]:
    ex = st.experiment if st.experiment in data.problems else data.experiments[0]
    ref = data.problem(ex, st.problem) if st.problem else None
    if ref is None:
        missing = [html.P(f"experiment {ex} has no problem {st.problem!r}; choose one:", className="note")] if st.problem else []
        return [html.H2(f"experiment {ex}", id="view-title"), *missing, _chooser(data, ex, None)]
    v = problem_view(data, ref, set(st.planners) if st.planners is not None else None, set(st.runs), map_url(ref))
    data._cache.setdefault("metas", {})[(ex, ref.slug)] = {gid: [tuple(t["meta"]) for t in fig["data"]]
                                                           for gid, fig in v.figures if gid in LEGEND_GRAPHS}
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


LEGEND_GRAPHS = ("map-graph", "convergence-graph")  # figures whose legend shows or hides planners
CURVE_KINDS = ("iteration", "second")


def _legend_click(restyle: Any, figure: Any) -> list[tuple[str, str, bool]]:
    """(label, kind, shown) per trace a legend click (Plotly's restyleData) changed; BadInput for anything the
    explorer's figures never send (an index out of range or not whole, fewer flags than indexes, a bad figure)."""
    if not isinstance(restyle, list) or len(restyle) < 2 or not isinstance(restyle[0], dict) or "visible" not in restyle[0]:
        raise PreventUpdate  # not a visibility change (a zoom, a hover)
    vis, idx = restyle[0]["visible"], restyle[1]
    traces = figure.get("data") if isinstance(figure, dict) else None
    if not isinstance(traces, list) or not isinstance(idx, list) or (isinstance(vis, list) and len(vis) != len(idx)):
        raise BadInput("a legend click must name traces of the figure, with one visibility flag per trace")
    out = []
    for k, i in enumerate(idx):
        if isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < len(traces) or not isinstance(traces[i], dict):
            raise BadInput(f"trace index {i!r} is not a trace of the figure")
        meta = traces[i].get("meta")
        if meta is None:
            continue
        if not isinstance(meta, list) or len(meta) != 2 or not all(isinstance(m, str) for m in meta):
            raise BadInput(f"trace {i} carries metadata {meta!r}, not [label, kind]")
        out.append((meta[0], meta[1], (vis[k] if isinstance(vis, list) else vis) is True))
    return out


def planners_after_legend(restyle: Any, figure: Any, st: ViewState, labels: list[str]) -> ViewState:
    """The view state after a legend click: a planner's paths or curves shown or hidden (one legend group each),
    or its every-run trace; the URL then says exactly what the legends show."""
    shown = list(labels if st.planners is None else st.planners)
    runs = list(st.runs)
    for label, kind, on in _legend_click(restyle, figure):
        if label not in labels:
            continue
        group = runs if kind == "all" else shown if kind in PATH_KINDS + CURVE_KINDS else None
        if group is None:
            continue
        if on and label not in group:
            group.append(label)
        elif not on and label in group:
            group.remove(label)
    ordered = tuple(l for l in labels if l in shown)
    return st.with_(planners=None if ordered == tuple(labels) else ordered, runs=tuple(l for l in labels if l in runs))


def _text(value: Any, what: str) -> str | None:
    if value is not None and not isinstance(value, str):
        raise BadInput(f"{what} must be text, got {type(value).__name__}")
    return value


def reraise(err: Exception) -> None:
    """Dash's callback error hook: hand the error to the server's one-line handler (Dash alone would also print it)."""
    raise err


class Live:
    """The opened store, read again when a page is (re)loaded after a campaign added runs to it."""

    def __init__(self, data: ExploreData) -> None:
        self.data = data
        self._lock = threading.Lock()

    def refresh(self) -> ExploreData:
        with self._lock:
            if self.data.stored_now() > self.data.stored:
                self.data = open_store(self.data.path)
            return self.data


def build_app(data: ExploreData) -> Dash:
    """The Dash app over one opened store (its scripts served from the installed package, never from a CDN)."""
    live = Live(data)
    app = Dash(__name__, title=html_text.escape(f"planbench explore: {data.path.name}"), suppress_callback_exceptions=True,
               serve_locally=True, update_title=None, on_error=reraise)
    install(app.server)
    app.index_string = app.index_string.replace("{%css%}", "{%css%}<style>.imagelayer image{image-rendering:pixelated}</style>")

    def layout() -> html.Div:
        d = live.refresh()
        return html.Div([dcc.Location(id="url", refresh=False), dcc.Store(id="page-state"), _nav(d),
                         dcc.Interval(id="stale-poll", interval=POLL_MS),
                         dcc.Loading(html.Div(id="page"), delay_show=300)], style=STYLE)

    app.layout = layout

    @app.server.route(MAP_ROUTE + "<name>")
    def map_png(name: str):
        from flask import Response, abort

        d = live.data
        ids = d._cache.setdefault("map ids", {f"{map_id(r.campaign, r.grid)}.png": (r.campaign, r.grid)
                                              for ps in d.problems.values() for r in ps})
        if name not in ids:
            abort(404)
        png = d.map_image(*ids[name])
        return Response(png, mimetype="image/png", headers={"Cache-Control": "max-age=86400"})

    @app.callback(Output("stale-notice", "children"), Input("stale-poll", "n_intervals"), prevent_initial_call=True)
    def poll(_n):
        d = live.data
        return stale_notice(d, d.stored_now())

    @app.callback(Output("page", "children"), Output("page-state", "data"), Input("url", "search"),
                  State("page-state", "data"))
    def render(search, previous):
        st = parse(_text(search, "url.search"))
        prev = _text(previous, "page-state")
        if prev is not None and st.view == "problem" and st.same_page(parse(prev)):
            raise PreventUpdate  # a legend click changed only the planners shown
        return page(live.data, st), st.query()

    @app.callback(*[Output(g, "figure", allow_duplicate=True) for g in LEGEND_GRAPHS], Input("url", "search"),
                  State("page-state", "data"), prevent_initial_call=True)
    def sync(search, previous):
        """After a legend click in one figure, both figures show what the URL says."""
        st = parse(_text(search, "url.search"))
        prev = _text(previous, "page-state")
        metas = live.data._cache.get("metas", {}).get((st.experiment, st.problem))
        if st.view != "problem" or prev is None or not st.same_page(parse(prev)) or metas is None:
            raise PreventUpdate
        shown = set(st.planners) if st.planners is not None else None
        patches = []
        for g in LEGEND_GRAPHS:
            p = Patch()
            for i, (label, kind) in enumerate(metas.get(g, [])):
                if label:
                    p["data"][i]["visible"] = visibility(label, kind, shown, set(st.runs))
            patches.append(p)
        return tuple(patches)

    @app.callback(Output("url", "search", allow_duplicate=True), Input("problem-select", "value"),
                  State("experiment-select", "value"), State("url", "search"), prevent_initial_call=True)
    def choose_problem(slug, ex, search):
        st = parse(_text(search, "url.search"))
        if not slug or not isinstance(slug, str) or not isinstance(ex, str) or \
                (st.view == "problem" and st.problem == slug and st.experiment == ex):
            raise PreventUpdate
        return ViewState("problem", ex, slug, st.planners if st.experiment == ex else None).query()

    @app.callback(Output("url", "search", allow_duplicate=True), Input("experiment-select", "value"),
                  State("url", "search"), prevent_initial_call=True)
    def choose_experiment(ex, search):
        st = parse(_text(search, "url.search"))
        if not ex or not isinstance(ex, str) or ex == st.experiment:
            raise PreventUpdate
        return ViewState("experiment", ex).query()

    @app.callback(Output("url", "search", allow_duplicate=True), Input("heatmap-graph", "clickData"),
                  prevent_initial_call=True)
    def open_cell(click):
        try:
            url = click["points"][0]["customdata"]
        except (TypeError, KeyError, IndexError):
            raise PreventUpdate from None
        if not isinstance(url, str) or not url.startswith("?"):
            raise BadInput("a heat-map cell opens a view by its URL query")
        return url

    for graph in LEGEND_GRAPHS:
        @app.callback(Output("url", "search", allow_duplicate=True), Input(graph, "restyleData"),
                      State(graph, "figure"), State("url", "search"), prevent_initial_call=True)
        def legend(restyle, figure, search):
            st = parse(_text(search, "url.search"))
            _legend_click(restyle, figure)  # a malformed click is refused whatever the view
            d = live.data
            if st.view != "problem" or st.experiment not in d.problems:
                raise PreventUpdate
            new = planners_after_legend(restyle, figure, st, d.labels(st.experiment))
            return no_update if new == st else new.query()

    return app


def view_payload(app: Dash, search: str) -> bytes:
    """The bytes a browser receives for the view a URL query asks for (the page callback's response), through the
    app's own request handling: what the scale benchmark and tests weigh and time."""
    body = {"output": "..page.children...page-state.data..",
            "outputs": [{"id": "page", "property": "children"}, {"id": "page-state", "property": "data"}],
            "inputs": [{"id": "url", "property": "search", "value": search}],
            "state": [{"id": "page-state", "property": "data", "value": None}], "changedPropIds": ["url.search"]}
    r = app.server.test_client().post("/_dash-update-component", json=body)
    if r.status_code != 200:
        raise RuntimeError(f"view {search!r}: HTTP {r.status_code}")
    return r.data
