"""The offline explorer: static pages (overview, one per experiment, one per problem, failures) linking to each other.

Plotly's own script is written once beside the pages (plotly.min.js, loaded by a relative ``<script src>``), each
map once as ``maps/ID.png`` (shared by its problems' pages, cached by the browser), and the only style is inline, so
the folder works from ``file://`` with the network off. Legends toggle planners as in the app; a heat-map cell opens
its problem through Plotly's ``post_script`` hook (the framework's way to attach a click).

The folder is handled by the report's own rule (planbench.report.output.ReportFolder with the explorer's manifest):
a foreign folder, a manifest that is not one, a symbolic link among the pages are refused before any page is
written, and a manifest entry is believed only for a file of the shape the export writes. Every page is written to a
staging folder first and moved into place only when all of them were written, so a full disk leaves the old site.
"""
from __future__ import annotations

import html
import os
import re
import shutil
import tempfile
from pathlib import Path as FsPath
from typing import Callable

import pandas as pd
import plotly.io as pio

from planbench.errors import ReportError
from planbench.explore import tables
from planbench.explore.data import ExploreData, ProblemRef
from planbench.explore.mapimage import map_id
from planbench.explore.views import ViewContent, experiment_view, problem_view
from planbench.report.output import FolderRule, ReportFolder

MANIFEST = ".planbench-explore.json"
RULE = FolderRule(MANIFEST, "planbench-explore",
                  re.compile(r"(index\.html|failures\.html|plotly\.min\.js|(experiment|problem)-[0-9][A-Za-z0-9_-]*\.html|"
                             r"maps/[0-9a-f]{16}\.png)"), ("maps",), "planbench explore --export")
CSS = """body{font-family:system-ui,sans-serif;max-width:1400px;margin:0 auto;padding:0 16px}
nav{padding:10px 0;border-bottom:1px solid #ccc}table{border-collapse:collapse;font-size:13px;margin:6px 0 18px}
th,td{border:1px solid #ddd;padding:3px 8px;text-align:left;overflow-wrap:anywhere}th{background:#f3f3f3}.note{color:#555}
.imagelayer image{image-rendering:pixelated}"""
CLICK = ("document.getElementById('{plot_id}').on('plotly_click',function(d){var u=d.points[0].customdata;"
         "if(u){window.location.href=u;}});")


def _slug(text: str) -> str:
    return "".join(c if (c.isascii() and c.isalnum()) or c in "-_" else "_" for c in text)[:60]


class _Names:
    """File names of the pages: stable per experiment and problem index, safe on every file system."""

    def __init__(self, data: ExploreData) -> None:
        self.ex = {ex: f"experiment-{i}-{_slug(ex)}.html" for i, ex in enumerate(data.experiments)}
        self.pr = {(ex, p.slug): f"problem-{i}-{j}-{_slug(p.slug)}.html"
                   for i, ex in enumerate(data.experiments) for j, p in enumerate(data.problems[ex])}

    def problem(self, ref: ProblemRef) -> str:
        return self.pr[(ref.experiment, ref.slug)]

    @staticmethod
    def image(ref: ProblemRef) -> str:
        return f"maps/{map_id(ref.campaign, ref.grid)}.png"


def _table_html(df: pd.DataFrame, links: dict[str, list[str]] | None = None, table_id: str = "") -> str:
    """An HTML table; ``links`` gives an href per row for some columns (their text is escaped, their links too)."""
    df = df.copy()
    for col in df.columns:  # every text value, whatever the column's dtype (pandas 3 gives text columns dtype str)
        if col not in (links or {}):
            df[col] = df[col].map(lambda v: html.escape(v) if isinstance(v, str) else v).astype(object)
    for col, hrefs in (links or {}).items():
        df[col] = [f'<a href="{html.escape(h)}">{html.escape(str(t))}</a>' for t, h in zip(df[col], hrefs)]
    df.columns = [html.escape(str(c)) for c in df.columns]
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


def _write_bytes(path: FsPath, data: bytes) -> None:
    """Write one staged file (every byte of the export goes through here)."""
    with open(path, "wb") as fh:
        fh.write(data)


def export_site(data: ExploreData, out: str | FsPath, progress: Callable[[str], None] | None = None) -> FsPath:
    """Write every view as static pages into ``out``; returns the overview page. A non-empty folder that an earlier
    export did not write is refused (nothing of the user's is overwritten), and nothing is written unless all is."""
    out = FsPath(out)
    try:
        return _export(data, out, progress)
    except OSError as exc:
        raise ReportError(f"{out}: cannot write the export ({exc.strerror or exc}); nothing was replaced; "
                          "free some space or choose another folder") from None


def _export(data: ExploreData, out: FsPath, progress: Callable[[str], None] | None) -> FsPath:
    import plotly.offline

    folder = ReportFolder.open(out, rule=RULE)  # a foreign folder, a bad manifest, a linked part: refused here
    names = _Names(data)
    images = {names.image(r): r for ex in data.experiments for r in data.problems[ex]}
    rels = ["plotly.min.js", "index.html", *names.ex.values(), *names.pr.values(), *images, "failures.html"]
    targets = {rel: folder.claim(rel) for rel in rels}  # every page checked (no link, not the user's) before any write
    stage = FsPath(tempfile.mkdtemp(prefix=".planbench-explore-", dir=out))
    try:
        (stage / "maps").mkdir()
        _stage(data, names, images, stage, progress, plotly.offline.get_plotlyjs())
        for rel in rels:  # renames within one file system: all pages appear, none half-written
            os.replace(stage / rel, targets[rel])
    except BaseException:
        try:
            folder.abort()
        except OSError:
            pass
        raise
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    folder.finish()
    return out / "index.html"


def _stage(data: ExploreData, names: _Names, images: dict, stage: FsPath, progress, plotly_js: str) -> None:
    def write(name: str, text: str) -> None:
        _write_bytes(stage / name, text.encode("utf-8"))

    write("plotly.min.js", plotly_js)
    n_failed = int((~data.runs["valid"]).sum())
    nav = ("<nav><b>" + html.escape(f"planbench explore: {data.path.name} ({len(data.runs)} runs)") + "</b><br>"
           "<a href='index.html'>Overview</a> · "
           + " · ".join(f"<a href='{names.ex[ex]}'>experiment {html.escape(ex)}</a>" for ex in data.experiments)
           + f" · <a href='failures.html'>Failures ({n_failed})</a></nav>")
    for rel, ref in images.items():
        _write_bytes(stage / rel, data.map_image(ref.campaign, ref.grid))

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
            pv = problem_view(data, ref, None, image=names.image(ref))
            others = " · ".join(f"<a href='{names.problem(r)}'>{html.escape(r.slug)}</a>" if r != ref else
                                f"<b>{html.escape(r.slug)}</b>" for r in refs)
            write(names.problem(ref), _page(pv.title, nav, [
                f"<p>problems of <a href='{names.ex[ex]}'>{html.escape(ex)}</a>: {others}</p>",
                *[f"<p class='note'>{html.escape(n)}</p>" for n in pv.notes], *_figures(pv),
                "<h3>Runs</h3>", _table_html(pv.tables["runs"], table_id="runs-table")]))
    t, refs = tables.failures_table(data)
    write("failures.html", _page(f"Failures: {len(t)} runs failed or were rejected by the referee", nav,
                                 [_table_html(t, {"problem": [names.problem(r) for r in refs]}, "failures-table")]))
