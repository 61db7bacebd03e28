"""Plotly figures of the explorer's views; the same figure objects serve the live app and the offline pages.

Statistics come from planbench.report and planbench.harness.results (the report's own functions); this module only
draws them. Every trace carries ``meta = [label, kind]`` so the app can tell which planner a legend click hid.
"""
from __future__ import annotations

import json
from functools import lru_cache

import numpy as np
import pandas as pd
import plotly.graph_objects as go
from plotly.colors import qualitative
from plotly.subplots import make_subplots

from planbench.explore.data import ProblemRef, path_points
from planbench.harness.results import problem_matrix, run_history

PALETTE = qualitative.D3 + qualitative.Dark24
FREE, WALL = "#ffffff", "#3b3b3b"
ALPHA = 0.05  # Nemenyi: planners with p >= ALPHA are joined by a bar (as the report's critical-difference diagram)


def colours(labels: list[str]) -> dict[str, str]:
    """One colour per planner label, in the experiment's label order, the same in every view."""
    return {label: PALETTE[i % len(PALETTE)] for i, label in enumerate(labels)}


def _median_run(ok: pd.DataFrame) -> pd.Series:
    """The valid run of median length (the lower median, so it is a real run)."""
    s = ok.sort_values(["length", "seed"], kind="stable")
    return s.iloc[(len(s) - 1) // 2]


@lru_cache(maxsize=1)
def _template_json() -> str:
    import plotly.io as pio

    return json.dumps(pio.templates["plotly"].to_plotly_json())


def _template() -> dict:
    """Plotly's default look as plain data (the same as the validated figures of the experiment view)."""
    return json.loads(_template_json())


def _scatter(x, y, **kw) -> dict:
    """A Plotly scatter trace as plain data: a problem view builds tens of them, and plotly's validating objects cost
    most of the view's time on a large store (the browser validates anyway)."""
    return {"type": "scatter", "x": [None if v is None else float(v) for v in x],
            "y": [None if v is None else float(v) for v in y], **kw}


def lean(pts: np.ndarray) -> np.ndarray:
    """A polyline without its interior points that lie on the segment between their neighbours: the same drawing with
    a fraction of the points (a grid path across a 512x512 map is mostly straight runs of cells)."""
    if len(pts) < 3:
        return pts
    d1, d2 = pts[1:-1] - pts[:-2], pts[2:] - pts[1:-1]
    straight = (np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) <= 1e-9) & ((d1 * d2).sum(axis=1) > 0)
    return pts[np.concatenate([[True], ~straight, [True]])]


def _xy(pts: np.ndarray) -> tuple[list, list]:
    pts = lean(pts)
    return pts[:, 0].round(4).tolist(), pts[:, 1].round(4).tolist()


PATH_KINDS = ("best", "median", "smoothed")  # one legend group per planner: a click shows or hides all three


def focus_box(ref: ProblemRef, paths: list[np.ndarray], shape: tuple[int, int]) -> tuple[list[float], list[float]]:
    """Axis ranges around the start, goal and every drawn path, with a margin, square enough to read; the whole map
    when the problem spans most of it."""
    h, w = shape
    pts = np.vstack([np.array([[ref.start[0] + 0.5, ref.start[1] + 0.5], [ref.goal[0] + 0.5, ref.goal[1] + 0.5]]),
                     *[p for p in paths if p is not None and len(p)]])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    side = max(float((hi - lo).max()) * 1.15, 12.0)
    mid = (lo + hi) / 2
    x0, y0 = max(0.0, mid[0] - side / 2), max(0.0, mid[1] - side / 2)
    x1, y1 = min(float(w), mid[0] + side / 2), min(float(h), mid[1] + side / 2)
    return [round(x0, 3), round(x1, 3)], [round(y1, 3), round(y0, 3)]


def visibility(label: str, kind: str, shown: set[str] | None, runs_shown: set[str]) -> bool | str:
    """A trace's visibility under a view state: a planner's paths and curves follow ``shown``, its every-run trace
    ``runs_shown`` (so the legend and the URL say the same)."""
    if kind == "all":
        return True if label in runs_shown else "legendonly"
    return True if shown is None or label in shown else "legendonly"


def map_figure(grid, ref: ProblemRef, runs: pd.DataFrame, labels: list[str], shown: set[str] | None,
               optimum: np.ndarray | None, image: str | None = None, runs_shown: set[str] = frozenset()) -> dict:
    """The map (one PNG, ``image`` a URL or data URI) with every planner's best, median and all paths, the best run's
    smoothed path, start, goal and optimum, zoomed to the paths (a button shows the whole map).

    One legend group per planner (best, median, smoothed toggle together), its every-run trace on its own;
    planners not in ``shown`` start hidden (``legendonly``)."""
    from planbench.explore.mapimage import data_uri, map_png

    h, w = grid.occupied.shape
    data: list[dict] = []
    drawn: list[np.ndarray] = []
    col = colours(labels)
    for label in labels:
        g = runs[runs["label"] == label]
        ok = g[g["valid"]]
        if ok.empty:
            continue
        visible = visibility(label, "best", shown, runs_shown)
        common = dict(legendgroup=label, legendgrouptitle={"text": label}, mode="lines")
        best = ok.sort_values(["length", "seed"], kind="stable").iloc[0]
        pts = path_points(best["path"])
        if pts is not None:
            drawn.append(pts)
            x, y = _xy(pts)
            data.append(dict(type="scatter", x=x, y=y, name="best", line=dict(color=col[label], width=3), visible=visible,
                             meta=[label, "best"],
                             hovertemplate=f"{label} best: length {best['length']:.3f} (seed {best['seed']})<extra></extra>",
                             **common))
        if len(ok) > 1:
            med = _median_run(ok)
            pts = path_points(med["path"])
            if pts is not None:
                x, y = _xy(pts)
                data.append(dict(type="scatter", x=x, y=y, name="median", line=dict(color=col[label], width=2, dash="dash"),
                                 visible=visible, meta=[label, "median"],
                                 hovertemplate=f"{label} median: length {med['length']:.3f} (seed {med['seed']})<extra></extra>",
                                 **common))
        sm = path_points(best.get("smoothed_path"))
        if sm is not None:
            x, y = _xy(sm)
            data.append(dict(type="scatter", x=x, y=y, name="smoothed", visible=visible,
                             line=dict(color=col[label], width=2, dash="dot"), meta=[label, "smoothed"],
                             hovertemplate=f"{label} smoothed: length {best['smoothed_length']:.3f}<extra></extra>",
                             **common))
        if len(ok) > 1:
            xs: list = []
            ys: list = []
            for p in ok["path"]:
                pts = path_points(p)
                if pts is not None:
                    drawn.append(pts)
                    x, y = _xy(pts)
                    xs += [*x, None]
                    ys += [*y, None]
            data.append(dict(type="scatter", x=xs, y=ys, name=f"{label}: all {len(ok)} runs", opacity=0.35, mode="lines",
                             line=dict(color=col[label], width=1), visible=visibility(label, "all", shown, runs_shown),
                             meta=[label, "all"], hoverinfo="skip", legendgroup=f"{label}\x00all"))
    problem = dict(legendgroup="problem", legendgrouptitle={"text": "problem"})
    if optimum is not None:
        x, y = _xy(optimum)
        data.append(dict(type="scatter", x=x, y=y, mode="lines", name=f"optimum ({ref.optimum:.3f})",
                         line=dict(color="black", width=1.5, dash="longdash"), meta=["", "optimum"], **problem))
    data.append(_scatter([ref.start[0] + 0.5], [ref.start[1] + 0.5], mode="markers", name="start", meta=["", "start"],
                         marker=dict(color="#2ca02c", size=13, symbol="circle", line=dict(color="black", width=1)), **problem))
    data.append(_scatter([ref.goal[0] + 0.5], [ref.goal[1] + 0.5], mode="markers", name="goal", meta=["", "goal"],
                         marker=dict(color="#d62728", size=16, symbol="star", line=dict(color="black", width=1)), **problem))
    xr, yr = focus_box(ref, drawn + ([optimum] if optimum is not None else []), (h, w))
    whole = {"xaxis.range": [0, w], "yaxis.range": [h, 0]}
    paths = {"xaxis.range": xr, "yaxis.range": yr}
    image = image or data_uri(map_png(grid.occupied))
    layout = {"title": {"text": f"{ref.slug}: {ref.grid} ({w}x{h}, {ref.corner}), {ref.start} -> {ref.goal}"},
              "xaxis": {"range": xr, "constrain": "domain", "showgrid": False, "zeroline": False,
                        "title": {"text": "x (column)"}},
              "yaxis": {"range": yr, "scaleanchor": "x", "scaleratio": 1, "showgrid": False, "zeroline": False,
                        "title": {"text": "y (row)"}},
              "images": [{"source": image, "xref": "x", "yref": "y", "x": 0, "y": 0, "sizex": w, "sizey": h,
                          "xanchor": "left", "yanchor": "top", "sizing": "stretch", "layer": "below", "name": "map"}],
              "updatemenus": [{"type": "buttons", "direction": "left", "x": 0, "y": 1.0, "xanchor": "left", "yanchor": "bottom",
                               "showactive": False, "pad": {"b": 4}, "name": "zoom",
                               "buttons": [{"label": "paths", "method": "relayout", "args": [paths]},
                                           {"label": "whole map", "method": "relayout", "args": [whole]}]}],
              "legend": {"groupclick": "togglegroup", "itemsizing": "constant"}, "uirevision": f"{ref.experiment}|{ref.slug}",
              "height": 720, "margin": {"l": 50, "r": 10, "t": 80, "b": 40},
              "plot_bgcolor": FREE, "template": _template()}
    return {"data": data, "layout": layout}


def _step_median(curves: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Median over runs of their best-so-far step functions on the union of their clocks, and the share of runs solved
    there; a run without a path yet is +inf (planbench.report.curves, the report's rule), NaN where the median is not
    finite, so the curve never rises as late solvers join."""
    from planbench.report.curves import band, step_values

    ts = np.unique(np.concatenate([t for t, _ in curves]))
    b = band(ts, step_values(curves, ts))
    return ts, b.median, b.solved


def _nan_none(v: np.ndarray) -> list:
    return [None if not np.isfinite(x) else float(x) for x in v]


def convergence_figure(runs: pd.DataFrame, labels: list[str], shown: set[str] | None, optimum: float) -> dict:
    """Best length so far, median over each planner's runs: per iteration (left) and per second (right), a run without
    a path yet counting as +inf (drawn where finite), dotted the share of runs solved."""
    from planbench.report.curves import band, padded

    col = colours(labels)
    data: list[dict] = []
    for label in labels:
        g = runs[runs["label"] == label]
        curves = [run_history(h, ht, ts) for h, ht, ts in zip(g["history"], g["history_time"], g["time_s"])]
        curves = [(t, h) for h, t in curves if len(h)]
        if not curves:
            continue
        visible = True if shown is None or label in shown else "legendonly"
        n = max(len(h) for _, h in curves)
        per_iteration = band(np.arange(1, n + 1), padded([h for _, h in curves]))  # the report's rule (curves)
        med = per_iteration.median
        data.append({"type": "scatter", "x": list(range(1, n + 1)), "y": _nan_none(med), "name": label,
                     "mode": "lines+markers" if n < 3 else "lines", "line": {"color": col[label], "shape": "hv"},
                     "legendgroup": label, "visible": visible, "meta": [label, "iteration"], "xaxis": "x", "yaxis": "y"})
        ts, med_t, solved_t = _step_median(curves)
        data.append({"type": "scatter", "x": _nan_none(ts), "y": _nan_none(med_t), "name": label, "showlegend": False,
                     "mode": "lines+markers" if len(ts) < 3 else "lines", "line": {"color": col[label], "shape": "hv"},
                     "legendgroup": label, "visible": visible, "meta": [label, "second"], "xaxis": "x2", "yaxis": "y2"})
        for x, share, ax, ay in ((list(range(1, n + 1)), per_iteration.solved, "x", "y3"), (_nan_none(ts), solved_t, "x2", "y4")):
            data.append({"type": "scatter", "x": x, "y": _nan_none(share), "name": label, "showlegend": False,
                         "mode": "lines", "line": {"color": col[label], "shape": "hv", "dash": "dot", "width": 1},
                         "legendgroup": label, "visible": visible, "meta": [label, "share solved"], "xaxis": ax,
                         "yaxis": ay, "hovertemplate": f"{label}: %{{y:.0%}} of runs solved<extra></extra>"})
    shapes = [{"type": "line", "xref": f"{ax} domain", "yref": ay, "x0": 0, "x1": 1, "y0": optimum, "y1": optimum,
               "line": {"color": "black", "dash": "longdash", "width": 1}}
              for ax, ay in (("x", "y"), ("x2", "y2"))] if np.isfinite(optimum) else []
    layout = {"title": {"text": "Convergence (dashed: the optimum)"}, "height": 380, "template": _template(),
              "margin": {"l": 60, "r": 10, "t": 60, "b": 40}, "shapes": shapes,
              "xaxis": {"domain": [0, 0.46], "title": {"text": "iteration"}, "anchor": "y"},
              "xaxis2": {"domain": [0.54, 1], "title": {"text": "seconds"}, "type": "log", "anchor": "y2"},
              "yaxis": {"title": {"text": "best length so far (median over runs)"}, "anchor": "x"},
              "yaxis2": {"anchor": "x2"},
              # dotted: the share of runs with a path so far (a run without one counts as +inf in the median)
              "yaxis3": {"overlaying": "y", "side": "right", "range": [0, 1.02], "showgrid": False, "tickformat": ".0%",
                         "anchor": "x"},
              "yaxis4": {"overlaying": "y2", "side": "right", "range": [0, 1.02], "showgrid": False, "tickformat": ".0%",
                         "anchor": "x2", "title": {"text": "share of runs solved (dotted)"}},
              "annotations": [{"text": t, "x": x, "y": 1.0, "xref": "paper", "yref": "paper", "showarrow": False,
                               "xanchor": "center", "yanchor": "bottom", "font": {"size": 14}}
                              for t, x in (("per iteration", 0.23), ("per second", 0.77))]}
    return {"data": data, "layout": layout}


def cd_figure(result, title: str) -> go.Figure:
    """Demsar's critical-difference diagram from planbench.report.suite_stats.friedman: mean ranks on one axis, a bar
    under every maximal run of planners (by rank) the Nemenyi test cannot tell apart."""
    ranks = result.mean_ranks.sort_values()
    labels = list(ranks.index)
    col = colours(list(result.mean_ranks.index))
    fig = go.Figure()
    for i, label in enumerate(labels):
        fig.add_trace(go.Scatter(x=[ranks[label]], y=[-(i + 1)], mode="markers+text", text=[f"{label} ({ranks[label]:.2f})"],
                                 textposition="middle right", marker=dict(color=col[label], size=11), name=label,
                                 meta=[label, "rank"], hovertemplate=f"{label}: mean rank %{{x:.3f}}<extra></extra>"))
    cliques: list[tuple[int, int]] = []
    for i in range(len(labels)):
        j = i
        while j + 1 < len(labels) and all(float(result.nemenyi.loc[labels[a], labels[j + 1]]) >= ALPHA for a in range(i, j + 1)):
            j += 1
        if j > i and not any(a <= i and j <= b for a, b in cliques):
            cliques.append((i, j))
    for k, (i, j) in enumerate(cliques):
        fig.add_shape(type="line", x0=ranks.iloc[i], x1=ranks.iloc[j], y0=0.4 + 0.3 * k, y1=0.4 + 0.3 * k,
                      line=dict(color="black", width=5))
    fig.update_xaxes(title="mean rank (1 = shortest mean length per problem)", range=[0.8, len(labels) + 0.2 + 0.25 * len(labels)])
    fig.update_yaxes(visible=False, range=[-(len(labels) + 1), 0.6 + 0.3 * max(len(cliques), 1)])
    fig.update_layout(title=f"{title}<br><sup>Friedman chi2 = {result.statistic:.2f}, p = {result.p_value:.2g}, "
                            f"{result.problems} problems; bars join planners Nemenyi cannot tell apart (p >= {ALPHA})</sup>",
                      showlegend=False, height=160 + 34 * len(labels), margin=dict(l=20, r=20, t=70, b=40))
    return fig


def profile_figure(length: pd.DataFrame, time: pd.DataFrame, labels: list[str]) -> go.Figure:
    """Dolan-More performance profiles of length and time (planbench.report.profiles), one step curve per planner."""
    from planbench.report.profiles import TIME_FLOOR_S, performance_profile

    fig = make_subplots(rows=1, cols=2, subplot_titles=("length: mean valid length per problem",
                                                        "time: median time per problem"), shared_yaxes=True)
    col = colours(labels)
    for c, matrix in ((1, length), (2, time.clip(lower=TIME_FLOOR_S))):
        rho = performance_profile(matrix)
        for label in rho.columns:
            fig.add_trace(go.Scatter(x=rho.index, y=rho[label], mode="lines", line=dict(color=col.get(label), shape="hv"),
                                     name=label, legendgroup=label, showlegend=c == 1, meta=[label, "profile"]), row=1, col=c)
        fig.update_xaxes(type="log", title_text="tau (within tau x the best)", row=1, col=c)
    fig.update_yaxes(title_text="share of problems", range=[-0.02, 1.02], row=1, col=1)
    fig.update_layout(title=f"Performance profiles ({len(length)} problems)", height=400, margin=dict(l=60, r=10, t=70, b=40))
    return fig


def bucket_figure(table: pd.DataFrame, labels: list[str]) -> go.Figure:
    """Gap and time against the Moving AI bucket (planbench.report.buckets.bucket_table): median with an IQR band."""
    fig = make_subplots(rows=1, cols=2, subplot_titles=("gap to the optimum, % (per-problem mean)",
                                                        "seconds (per-problem median)"), shared_xaxes=True)
    col = colours(labels)
    for c, metric in ((1, "gap_pct"), (2, "time_s")):
        t = table[table["metric"] == metric]
        for label in dict.fromkeys(t["label"]):
            g = t[t["label"] == label].sort_values("bucket")
            colour = col.get(label, "#777")
            fig.add_trace(go.Scatter(x=list(g["bucket"]) + list(g["bucket"])[::-1], y=list(g["q75"]) + list(g["q25"])[::-1],
                                     fill="toself", fillcolor=colour, opacity=0.15, line=dict(width=0), hoverinfo="skip",
                                     legendgroup=label, showlegend=False, meta=[label, "iqr"]), row=1, col=c)
            fig.add_trace(go.Scatter(x=g["bucket"], y=g["median"], mode="lines+markers", line=dict(color=colour), name=label,
                                     legendgroup=label, showlegend=c == 1, meta=[label, "bucket"],
                                     customdata=g["problems"], hovertemplate=f"{label}: bucket %{{x}}, median %{{y:.4g}} "
                                                                             "(%{customdata} problems)<extra></extra>"),
                          row=1, col=c)
    fig.update_xaxes(title_text="Moving AI bucket, floor(optimal length / 4)")
    fig.update_yaxes(type="log", row=1, col=2)
    fig.update_layout(title="By difficulty: median over the problems of each bucket, IQR band", height=400,
                      margin=dict(l=60, r=10, t=70, b=40))
    return fig


def gap_heatmap(runs: pd.DataFrame, refs: list[ProblemRef], labels: list[str], link) -> go.Figure:
    """Problems x planners: mean gap % of the planner's valid runs on the problem (blank: never solved). Each cell's
    customdata is the URL of that problem's view (``link(ref)``), so a click can open it."""
    m = problem_matrix(runs, runs["gap_pct"], "mean").reindex(index=[r.pid for r in refs], columns=labels)
    names = [r.slug for r in refs]
    urls = np.array([[link(r)] * len(labels) for r in refs], dtype=object)
    z = m.to_numpy(dtype=float)
    text = np.where(np.isfinite(z), np.char.mod("%.2f", np.nan_to_num(z)), "unsolved")
    fig = go.Figure(go.Heatmap(z=z, x=labels, y=names, customdata=urls, text=text, colorscale="Viridis",
                               colorbar=dict(title="gap %"), xgap=1, ygap=1, meta=["", "gap"],
                               hovertemplate="%{y} / %{x}: %{text}<extra>click: open the problem</extra>"))
    fig.update_yaxes(autorange="reversed", type="category")
    fig.update_xaxes(type="category", side="top")
    fig.update_layout(title="Gap to the optimum, % (mean over valid runs); click a cell to open its problem",
                      height=min(4000, 160 + 18 * len(refs)), margin=dict(l=140, r=10, t=110, b=20))
    return fig
