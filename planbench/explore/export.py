"""The offline explorer: static pages (overview, one per experiment, one per problem, failures) linking to each other.

Plotly's own script is written once beside the pages (plotly.min.js, loaded by a relative ``<script src>``), and the
only style is inline, so the folder works from ``file://`` with the network off. Legends toggle planners as in the
app; a heat-map cell opens its problem through Plotly's ``post_script`` hook (the framework's way to attach a click).
"""
from __future__ import annotations

import html
import json
from pathlib import Path as FsPath
from typing import Callable

import pandas as pd
import plotly.io as pio

from planbench.errors import ReportError
from planbench.explore import tables
from planbench.explore.data import ExploreData, ProblemRef
from planbench.explore.views import ViewContent, experiment_view, problem_view

MANIFEST = ".planbench-explore.json"
CSS = """body{font-family:system-ui,sans-serif;max-width:1400px;margin:0 auto;padding:0 16px}
nav{padding:10px 0;border-bottom:1px solid #ccc}table{border-collapse:collapse;font-size:13px;margin:6px 0 18px}
th,td{border:1px solid #ddd;padding:3px 8px;text-align:left}th{background:#f3f3f3}.note{color:#555}"""
CLICK = ("document.getElementById('{plot_id}').on('plotly_click',function(d){var u=d.points[0].customdata;"
         "if(u){window.location.href=u;}});")


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in text)[:60]


class _Names:
    """File names of the pages: stable per experiment and problem index, safe on every file system."""

    def __init__(self, data: ExploreData) -> None:
        self.ex = {ex: f"experiment-{i}-{_slug(ex)}.html" for i, ex in enumerate(data.experiments)}
        self.pr = {(ex, p.slug): f"problem-{i}-{j}-{_slug(p.slug)}.html"
                   for i, ex in enumerate(data.experiments) for j, p in enumerate(data.problems[ex])}

    def problem(self, ref: ProblemRef) -> str:
        return self.pr[(ref.experiment, ref.slug)]


def _table_html(df: pd.DataFrame, links: dict[str, list[str]] | None = None, table_id: str = "") -> str:
    """An HTML table; ``links`` gives an href per row for some columns (their text is escaped, their links too)."""
    df = df.copy()
    for col, hrefs in (links or {}).items():
        df[col] = [f'<a href="{html.escape(h)}">{html.escape(str(t))}</a>' for t, h in zip(df[col], hrefs)]
    for col in df.columns:
        if col not in (links or {}) and df[col].dtype == object:
            df[col] = df[col].map(lambda v: html.escape(str(v)) if isinstance(v, str) else v)
    return df.to_html(index=False, escape=False, na_rep="-", table_id=table_id or None, border=0)


def _page(title: str, nav: str, body: list[str]) -> str:
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{CSS}</style><script src='plotly.min.js'></script></head><body>{nav}"
            f"<h2 id='view-title'>{html.escape(title)}</h2>{''.join(body)}</body></html>")


def _figures(v: ViewContent) -> list[str]:
    out = []
    for gid, fig in v.figures:
        out.append(pio.to_html(fig, full_html=False, include_plotlyjs=False, div_id=gid, config={"displaylogo": False},
                               post_script=CLICK if gid == "heatmap-graph" else None, validate=False))
    return out


def export_site(data: ExploreData, out: str | FsPath, progress: Callable[[str], None] | None = None) -> FsPath:
    """Write every view as static pages into ``out``; returns the overview page. A non-empty folder that an earlier
    export did not write is refused (nothing of the user's is overwritten)."""
    import plotly.offline

    out = FsPath(out)
    if out.exists() and not out.is_dir():
        raise ReportError(f"{out}: is a file; give a folder for the exported explorer")
    if out.is_dir() and any(out.iterdir()) and not (out / MANIFEST).is_file():
        raise ReportError(f"{out}: folder is not empty and holds no earlier export; give an empty or new folder")
    out.mkdir(parents=True, exist_ok=True)
    names = _Names(data)
    written: list[str] = ["plotly.min.js"]
    (out / "plotly.min.js").write_text(plotly.offline.get_plotlyjs(), encoding="utf-8")
    n_failed = int((~data.runs["valid"]).sum())
    nav = ("<nav><b>" + html.escape(f"planbench explore: {data.path.name} ({len(data.runs)} runs)") + "</b><br>"
           "<a href='index.html'>Overview</a> · "
           + " · ".join(f"<a href='{names.ex[ex]}'>experiment {html.escape(ex)}</a>" for ex in data.experiments)
           + f" · <a href='failures.html'>Failures ({n_failed})</a></nav>")

    def write(name: str, text: str) -> None:
        (out / name).write_text(text, encoding="utf-8")
        written.append(name)

    ex_t = tables.experiments_table(data)
    write("index.html", _page("Campaign overview", nav, [
        "<h3>Experiments</h3>", _table_html(ex_t, {"experiment": [names.ex[e] for e in ex_t["experiment"]]}, "experiments-table"),
        "<h3>Planners (gaps per problem first, then across problems; rank by mean length per problem)</h3>",
        _table_html(tables.planners_table(data), table_id="planners-table"),
        "<h3>Maps</h3>", _table_html(tables.maps_table(data), table_id="maps-table")]))
    for ex in data.experiments:
        if progress:
            progress(ex)
        v = experiment_view(data, ex, names.problem)
        refs = data.problems[ex]
        problems = pd.DataFrame({"problem": [r.slug for r in refs], "map": [r.grid for r in refs],
                                 "optimum": [round(r.optimum, 4) for r in refs]})
        write(names.ex[ex], _page(v.title, nav, [
            *[f"<p class='note'>{html.escape(n)}</p>" for n in v.notes], "<h3>Planners across problems</h3>",
            _table_html(v.tables["planners"]), *_figures(v), "<h3>Problems</h3>",
            _table_html(problems, {"problem": [names.problem(r) for r in refs]}, "problems-table")]))
        for ref in refs:
            pv = problem_view(data, ref, None)
            others = " · ".join(f"<a href='{names.problem(r)}'>{html.escape(r.slug)}</a>" if r != ref else
                                f"<b>{html.escape(r.slug)}</b>" for r in refs)
            write(names.problem(ref), _page(pv.title, nav, [
                f"<p>problems of <a href='{names.ex[ex]}'>{html.escape(ex)}</a>: {others}</p>",
                *[f"<p class='note'>{html.escape(n)}</p>" for n in pv.notes], *_figures(pv),
                "<h3>Runs</h3>", _table_html(pv.tables["runs"], table_id="runs-table")]))
    t, refs = tables.failures_table(data)
    write("failures.html", _page(f"Failures: {len(t)} runs failed or were rejected by the referee", nav,
                                 [_table_html(t, {"problem": [names.problem(r) for r in refs]}, "failures-table")]))
    old = json.loads((out / MANIFEST).read_text()) if (out / MANIFEST).is_file() else []
    for stale in set(old) - set(written):  # pages of problems a store no longer holds
        (out / stale).unlink(missing_ok=True)
    (out / MANIFEST).write_text(json.dumps(sorted(written), indent=0))
    return out / "index.html"
