"""Build a report from a store: report.md, a self-contained index.html, figures (PNG/SVG/PDF), tables/*.csv and *.tex."""
from __future__ import annotations

import base64
import html
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path as FsPath

import numpy as np
import pandas as pd

from planbench.errors import StoreError
from planbench.harness.results import aggregate_table, load_histories, load_runs, run_gaps, suite_table
from planbench.harness.store import Store
from planbench.report import figures, tables
from planbench.report.latex import latex_table
from planbench.report import suite_stats
from planbench.report.numbers import fmt_value
from planbench.report.output import ReportFolder, ReportOptions, md_text
from planbench.report.stats import ALPHA
from planbench.report.verdict import lead_sentences


@dataclass
class Section:
    """One part of the report: a heading, paragraphs, tables and figures, in order."""

    title: str
    level: int = 2
    blocks: list = field(default_factory=list)

    def text(self, s: str) -> None:
        self.blocks.append(("text", s))

    def table(self, name: str, df: pd.DataFrame, caption: str = "") -> None:
        self.blocks.append(("table", name, df, caption))

    def figure(self, paths: list[FsPath], caption: str) -> None:
        """``paths``: the same figure in each requested format."""
        self.blocks.append(("figure", paths, caption))

    def items(self, lines: list[str]) -> None:
        self.blocks.append(("list", lines))


def _slug(s: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", s.lower()).strip("-")


def md_table(df: pd.DataFrame) -> str:
    head = "| " + " | ".join(html.escape(str(c), quote=False) for c in df.columns) + " |"
    rule = "|" + "|".join("---" for _ in df.columns) + "|"
    rows = ["| " + " | ".join(html.escape(fmt_value(v, str(c)), quote=False).replace("|", "/") for c, v in zip(df.columns, r)) + " |"
            for r in df.itertuples(index=False)]
    return "\n".join([head, rule, *rows])


def html_table(df: pd.DataFrame) -> str:
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in df.columns)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(fmt_value(v, str(c)))}</td>" for c, v in zip(df.columns, r)) + "</tr>"
                   for r in df.itertuples(index=False))
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _experiments_meta(spec_text: str | None) -> dict[str, dict]:
    if not spec_text:
        return {}
    doc = tomllib.loads(spec_text)
    if "experiments" in doc:
        return {e["name"]: e for e in doc["experiments"]}
    name = doc.get("campaign", {}).get("name", "")
    return {name: {"name": name}}


def build_report(store_path: str | FsPath, out_dir: str | FsPath, campaign: str | None = None,
                 intro: str = "", options: ReportOptions | None = None) -> FsPath:
    """Write the report of one campaign (the store's only one when ``campaign`` is None).

    Only files the report owns are written or replaced (see planbench.report.output): a non-empty
    folder without an earlier report's manifest is refused unless ``options.force``.
    """
    options = options or ReportOptions()
    with Store(store_path, create=False) as store:
        names = store.campaigns()
        if campaign is None:
            if not names:
                raise StoreError(f"{store_path}: holds no runs yet; run a campaign into it first (planbench run SPEC --store {store_path})")
            if len(names) != 1:
                raise StoreError(f"{store_path}: holds campaigns {', '.join(names)}; choose one with --campaign")
            campaign = names[0]
        elif campaign not in names:
            raise StoreError(f"{store_path}: no campaign {campaign!r}; it holds {', '.join(names) or 'none'}")
        spec_text = store.spec_of(campaign)
        runs = load_runs(store_path, campaign)
        grids = {m: store.load_map(campaign, m) for m in dict.fromkeys(runs["grid"])}
    folder = ReportFolder.open(out_dir, force=options.force)
    folder.reserve([(e, m) for e in dict.fromkeys(runs["experiment"]) for m in (None, *dict.fromkeys(runs.loc[runs["experiment"] == e, "map"]))])
    try:
        meta = _experiments_meta(spec_text)
        camp_doc = tomllib.loads(spec_text).get("campaign", {}) if spec_text else {}
        hist = load_histories(runs)
        agg = aggregate_table(runs)
        style = figures.FigureStyle(options.formats, options.dpi, figures.make_palette(runs["label"]))
        sections = [_overview(campaign, camp_doc, runs, intro)]
        for ex in dict.fromkeys(runs["experiment"]):
            sections += _experiment_sections(ex, meta.get(ex, {}), runs[runs["experiment"] == ex], hist[hist["experiment"] == ex],
                                             agg[agg["experiment"] == ex], grids, _FigureSink(folder, style))
        sections.append(_failures(runs))
        title = f"planbench report: {campaign}"
        _write_markdown(folder, title, sections)
        _write_html(folder, title, sections)
    except BaseException:
        folder.abort()
        raise
    folder.finish()
    return folder.root


@dataclass
class _FigureSink:
    """Names figure files in the report folder (claimed in every format) and hands the style to the figure."""

    folder: ReportFolder
    style: figures.FigureStyle

    def __call__(self, name: str) -> dict:
        for fmt in self.style.formats:
            self.folder.claim(f"figures/{name}.{fmt}")
        return {"out": self.folder.root / "figures" / name, "style": self.style}


def _overview(campaign: str, camp: dict, runs: pd.DataFrame, intro: str) -> Section:
    s = Section("Overview")
    if camp.get("description"):
        s.text(camp["description"] + ".")
    if intro:
        s.text(intro)
    counts = runs["status"].value_counts().to_dict()
    s.text(f"{len(runs)} runs in campaign `{campaign}`: " + ", ".join(f"{v} {k}" for k, v in sorted(counts.items())) + ". "
           "Every path was re-checked by the referee (exact cell traversal, endpoints, grid moves); a rejected path "
           "counts as a failure, never as a result. Metrics are computed by the harness the same way for every planner: "
           "length in cells, turns = turning stretches (a polyline vertex or a run of curve samples turning one way), min turn "
           "radius = 0 at a polyline kink and the arc radius of a referee-verified curve, convergence generation = first "
           "iteration reaching the run's final best, std = sample standard deviation (ddof 1) of the runs' lengths, "
           "gap % = 100 (length / the run's own problem's A* optimum - 1) averaged over runs (for one problem: 100 (mean - "
           "optimum) / optimum), time = the planner's own seconds (what the harness prepares once per map, such as its "
           "move mask and distance field, is not counted).")
    return s


def _reference(meta: dict, runs) -> str | None:
    """The label the pairwise tests compare against: the experiment's ``reference``, else its first planner listed."""
    labels = list(dict.fromkeys(runs["label"]))
    if meta.get("reference") in labels:
        return meta["reference"]
    listed = [p.get("label", p.get("name")) for p in meta.get("planners", []) if isinstance(p, dict)]
    return next((l for l in listed if l in labels), labels[0] if labels else None)


def _showcase(runs, hist, grids, s: Section):
    """An entry of several problems: describe them, and keep the runs and histories of its longest problem, whose
    figures stand for the entry (one problem's start and goal under its own paths only)."""
    maps = [grids[g] for g in dict.fromkeys(runs["grid"])]
    opt = runs.drop_duplicates("problem")["optimum"]
    sizes = sorted({f"{g.width}x{g.height}" for g in maps})
    rules = ", ".join(f"`{r}`" for r in dict.fromkeys(runs["corner"]))
    longest = runs.loc[runs["optimum"].idxmax(), "problem"]
    s.text(f"{runs['problem'].nunique()} problems on {len(maps)} map{'s' if len(maps) > 1 else ''} ({', '.join(sizes)}, "
           f"{np.mean([g.obstacle_ratio for g in maps]):.1%} obstacles on average), corner rule {rules}; exact A* optima "
           f"from {opt.min():.3f} to {opt.max():.3f}. Gaps are per problem; the figures show the longest problem, "
           f"{longest} (optimum {opt.max():.3f}).")
    shown = runs[runs["problem"] == longest]
    return shown, hist[hist["key"].isin(shown["key"])], grids[shown["grid"].iloc[0]], longest


def _experiment_sections(ex: str, meta: dict, runs, hist, agg, grids, fig: _FigureSink) -> list[Section]:
    paper_table = meta.get("paper_table", "")
    head = Section(f"Experiment: {ex}")
    if meta.get("description"):
        head.text(meta["description"] + ".")
    sections = [head]
    ref = _reference(meta, runs)
    matrix = suite_stats.length_matrix(runs)
    suite = len(matrix) >= suite_stats.MIN_PROBLEMS and matrix.shape[1] >= 2
    for m in dict.fromkeys(runs["map"]):
        r_m, h_m, a_m = runs[runs["map"] == m], hist[hist["map"] == m], agg[agg["map"] == m]
        s = Section(f"{ex}: {m}", level=3)
        slug = fig.folder.name(ex, m)
        main = tables.main_table(a_m)
        several = int(a_m["problems"].max()) > 1
        if several:  # figures of one problem (the longest); tables per-problem normalised
            if r_m["grid"].nunique() > 1:
                s.figure(figures.entry_maps(r_m, grids, f"{m}: the maps (obstacle share) and their problems (start o, "
                                            "goal *)", **fig(f"{slug}-maps")),
                         "The entry's maps as the campaign drew and stored them, each problem's start joined to its goal.")
            r_m, h_m, grid, shown = _showcase(r_m, h_m, grids, s)
        else:
            grid = grids[r_m["grid"].iloc[0]]
            s.text(f"{grid.width}x{grid.height}, {grid.obstacle_ratio:.1%} obstacles, corner rule `{r_m['corner'].iloc[0]}`, "
                   f"exact A* optimum {a_m['optimum'].iloc[0]:.3f}.")
        s.table(f"{slug}-metrics", main, ("Lengths of different problems are never pooled: gap % is the mean of the runs' "
                "own gaps (each to its problem's optimum; a problem with more valid runs weighs more), best gap % (each "
                "problem's best run) and gap std (spread of a problem's runs) are per problem, averaged over the problems "
                "solved; success rate, turns, convergence generation and median time are over all the entry's runs; and "
                if several else "Five metrics of the paper plus success rate, gap to the optimum, median time, ")
                + "where a smoother ran the smoothed path's mean length and largest curvature (inf: it has kinks), and for "
                "ACO planners the deadlock rate (share of launched ants that got stuck, over all runs). The convergence "
                "generation counts each planner's own iterations (an ACO generation, an OMPL iteration): compare it only "
                "within one family.")
        side = tables.beside_paper(a_m, m, paper_table) if not several else None
        if side is not None:
            which = "Table 3" if paper_table == "3" else tables.PN.TABLE_OF_MAP.get(m, "")
            s.table(f"{slug}-vs-paper", side, f"Ours beside the paper's {which} (the paper's maps are not ours: compare "
                    "orderings and gaps, not absolute lengths).")
        # Per-entry distributions and tests: of lengths for one problem, of each run's gap to its own optimum for several.
        entry = runs[runs["map"] == m]
        first = ("gap_pct", "gap %") if several else ("length", "length")
        entry = entry.assign(gap_pct=run_gaps(entry)) if several else entry
        s.table(f"{slug}-medians", tables.medians(entry, first), ("Medians over all runs of the entry, gap % per run to "
                "its own problem's optimum, with" if several else "Medians with") + " percentile-bootstrap 95% confidence "
                "intervals.")
        if ref is not None and len(set(entry["label"])) > 1:
            s.table(f"{slug}-tests", tables.comparisons(entry, ref, first[0], over_problems=suite),
                    f"Two-sided Mann-Whitney U of {ref} against each algorithm "
                    + ("over the runs' gaps (each to its own problem's optimum)" if several else "(successful runs)")
                    + f", Holm-corrected per metric; A12 < 0.5 means {ref}'s values are lower."
                    + (" Paired tests over problems are in the across-problems section." if several and suite else ""))
        title = f"{m}, problem {shown}" if several else m
        s.figure(figures.best_paths(r_m, grid, f"{title}: best path of each algorithm", **fig(f"{slug}-paths")),
                 "Best path of each algorithm (the paper's Figs. 5a-8a).")
        clocked = tables._clocked(r_m)
        h_iter = h_m  # OMPL iterations are not ACO generations: per-iteration curves of one family
        if len(set(clocked.values())) > 1:
            h_iter = h_m[h_m["label"].isin([l for l, c in clocked.items() if not c])]
        if not h_iter.empty:
            s.figure(figures.convergence(h_iter, f"{title}: convergence (median, IQR band)", **fig(f"{slug}-convergence")),
                     "Best length so far per iteration: median over runs with the interquartile band (Figs. 5b-8b).")
        if r_m["history_time"].notna().any():
            s.figure(figures.convergence_time(h_m, f"{title}: best length against time (median, IQR band)",
                                              **fig(f"{slug}-convergence-time")),
                     "Best length so far against wall-clock seconds, so planners with different iteration counts "
                     "compare on one axis (ACO generations spread evenly over each run's time).")
        s.figure(figures.distributions(r_m, f"{title}: distributions over runs", **fig(f"{slug}-distributions")),
                 "Length, turns and convergence generation per algorithm.")
        radius = meta.get("turning_radius")
        if not radius and meta.get("summary"):
            s.table(f"{slug}-final", tables.drivability(r_m, None),
                    "The final path of each algorithm (smoothed where a smoother ran, else the planner's own): length, "
                    "min turn radius (0 at a polyline kink), turning stretches, total heading change and angle over length "
                    "(Bench-MR's AOL), time to a first path and median time (the planner's; smoothing not included).")
        if radius:
            s.table(f"{slug}-drivability", tables.drivability(r_m, float(radius)),
                    f"The path a car would drive (smoothed where a smoother ran, else the planner's own): its length, its "
                    f"min turn radius (0 at a polyline kink; the arc radius of a curve whose headings and radius the referee "
                    f"verified), turning stretches, and the share of runs whose min turn radius is at least {radius:g} "
                    f"(2 % slack), i.e. drivable by the Ackermann car of turning radius {radius:g}. Times are the planner's; "
                    f"smoothing is not included.")
            s.figure(figures.best_paths(tables.final_paths(r_m), grid, f"{title}: shortest final path of each algorithm",
                                        path_col="final_path", length_col="final_length", valid_col="final_valid",
                                        **fig(f"{slug}-final-paths")),
                     "The shortest final (smoothed or kinematic) path of each algorithm.")
        sm = r_m[(r_m["planner"] == "nms-eaco") & (r_m["smoother"] == "bezier") & r_m["valid"] & (r_m["smoothed_valid"] == 1)]
        if not sm.empty:
            best = sm.loc[sm["length"].idxmin()]
            s.figure(figures.smoothed_path(best, grid, f"{title}: NMS-EACO best path, Bezier-smoothed (Eq. 15)",
                                           **fig(f"{slug}-bezier")),
                     "The paper's Fig. 9: the cubic Bezier smoothing of NMS-EACO's best path, coloured by curvature.")
        sections.append(s)
    if suite:
        sections.append(_across_problems(ex, runs, matrix, ref, meta.get("rivals"), fig))
    if meta.get("tuned") and ref is not None:
        s = Section(f"{ex}: does {ref} still lead?", level=3)
        s.items(tables.tuned_leads(agg, ref, meta.get("tuning_budget", "")))
        sections.append(s)
    if meta.get("summary"):
        s = Section(f"{ex}: who wins on what", level=3)
        radius = meta.get("turning_radius")
        s.items(tables.summary_sentences(runs, float(radius) if radius else None))
        sections.insert(1, s)
    if paper_table == "6-8" and ref is not None and agg["map"].nunique() > 1:
        s = Section(f"{ex}: Table 9 and the paper's orderings", level=3)
        s.table(f"{fig.folder.name(ex)}-table9", tables.table9(agg, ref), "Mean over the maps of (other - NMS-EACO); positive = "
                "NMS-EACO lower. The paper's row is its Alg.4 - Alg.5.")
        s.items(tables.orderings(agg, ref))
        sections.append(s)
    return sections


def _across_problems(ex: str, runs, matrix, ref: str | None, rivals: list[str] | None, fig: _FigureSink) -> Section:
    """Statistics over the problems of an experiment (>= 5 problems): Friedman and critical differences (>= 3
    planners), Wilcoxon tests of the reference paired by problem, performance profiles, gap and time by bucket."""
    from planbench.report import buckets, profiles

    s = Section(f"{ex}: across {len(matrix)} problems", level=3)
    slug = fig.folder.name(ex)
    lengths, times = matrix.replace(np.inf, np.nan), suite_stats.time_matrix(runs, solved_only=True)
    paired = suite_stats.wilcoxon_table(runs, ref) if ref is not None else None
    result = suite_stats.friedman(matrix) if matrix.shape[1] >= 3 else None  # Friedman needs >= 3 planners
    sentences = suite_stats.suite_sentences(ex, result, ref) if result is not None else []
    sentences += lead_sentences(result, runs, ref, rivals) if result is not None and ref is not None else []
    sentences += [suite_stats.wilcoxon_sentence(paired, ref)] if paired is not None else []
    s.items([x for x in sentences if x] + [profiles.profile_sentence(lengths, times, ref)])
    suite_rows = suite_table(runs).drop(columns=["experiment"])
    s.table(f"{slug}-suite", suite_rows.assign(median_time_ms=suite_rows["median_time_s"] * 1e3),
            "Per planner over all problems: gaps normalised per problem, mean rank per problem by mean length. Gaps and "
            "ranks use valid runs (a problem a planner never solved ranks it last); success_rate is the share of all its "
            "runs with an accepted path, so read the two together.")
    if paired is not None:
        s.table(f"{slug}-wilcoxon", paired, f"{ref} against each planner over problems, paired by problem: two-sided "
                "Wilcoxon signed-rank test (scipy; zero differences dropped), Holm-corrected per metric. Length: each "
                "planner's mean valid length per problem; a problem only one of the two solved counts as a difference "
                "larger than any between two paths, in the solver's favour; a problem neither solved is left out. Time: "
                "median seconds over the planner's runs of the problem (failed runs included), and the same rule for a "
                f"problem only one solved. Median difference: other - {ref} (cells; ms for time), over the problems both solved (positive: "
                f"{ref} lower). Deterministic planners (1 run per problem) are compared here.")
    if result is not None:
        s.figure(suite_stats.critical_difference(result, f"{ex}: critical differences (Nemenyi, alpha {ALPHA:g})",
                                                 **fig(f"{slug}-critical-difference")),
                 "Mean rank per problem (1 = shortest); a bar joins planners the Nemenyi test cannot tell apart.")
    s.figure(profiles.profile_figure(lengths, times, f"{ex}: performance profiles", **fig(f"{slug}-performance-profile")),
             "Dolan-More performance profiles: the share of all problems on which a planner's value is within tau x the "
             "best planner's on that problem (left: mean valid length per problem; right: median seconds over its runs of "
             "the problem). A problem the planner never solved never counts as within, so the curve's right end is its "
             "share of problems solved; tau = 1 is the share on which it is best (ties count for each).")
    by_bucket = buckets.bucket_table(runs)
    if not by_bucket.empty:
        s.figure(buckets.bucket_figure(by_bucket, f"{ex}: by Moving AI bucket", **fig(f"{slug}-by-bucket")),
                 "Gap to the optimum (per-problem mean over valid runs; unsolved problems are left out, the legend says "
                 "how many each planner solved) and median seconds per problem (all runs, failed ones included) against "
                 "the Moving AI bucket floor(optimal length / 4), computed from each problem's exact optimum: median over "
                 "the problems of a bucket with the interquartile band.")
    return s


def _failures(runs: pd.DataFrame) -> Section:
    s = Section("Failed and rejected runs")
    bad = runs[~runs["valid"]]
    if bad.empty:
        s.text("None: every run returned a path that passed the referee.")
        return s
    t = bad.groupby(["experiment", "map", "label", "status"]).agg(runs=("key", "size"), example=("reason", "first")).reset_index()
    s.table("failures", t, "Runs without an accepted path, grouped; the reason is the first one recorded.")
    return s


def _shown(paths: list[FsPath]) -> FsPath | None:
    """The format a page can show (PNG, else SVG); None when only PDF was asked for."""
    return next((p for p in paths if p.suffix in (".png", ".svg")), None)


def _write_markdown(folder: ReportFolder, title: str, sections: list[Section]) -> None:
    """report.md; each table also goes to tables/NAME.csv and tables/NAME.tex (booktabs)."""
    lines = [f"# {title}", ""]
    for s in sections:
        lines += ["#" * s.level + " " + md_text(s.title), ""]
        for b in s.blocks:
            if b[0] == "text":
                lines += [md_text(b[1]), ""]
            elif b[0] == "list":
                lines += [f"- {md_text(x)}" for x in b[1]] + [""]
            elif b[0] == "table":
                _, name, df, caption = b
                df.to_csv(folder.claim(f"tables/{name}.csv"), index=False, float_format="%.6g")
                folder.claim(f"tables/{name}.tex").write_text(latex_table(df, caption, name), encoding="utf-8")
                lines += [md_table(df), "", f"*{md_text(caption)}* (`tables/{name}.csv`, `tables/{name}.tex`)" if caption else "", ""]
            elif b[0] == "figure":
                _, paths, caption = b
                shown = _shown(paths)
                others = ", ".join(f"[{p.suffix[1:].upper()}](figures/{p.name})" for p in paths if p is not shown)
                if shown is not None:
                    lines += [f"![{caption}](figures/{shown.name})", ""]
                lines += [f"*{caption}*" + (f" ({others})" if others else ""), ""]
    lines[0] = f"# {md_text(title)}"
    folder.claim("report.md").write_text("\n".join(lines), encoding="utf-8")


CSS = """body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:.6em 0;font-size:13px}th,td{border:1px solid #ccc;padding:3px 7px;text-align:right}
th{background:#eef3f8}td:first-child,th:first-child{text-align:left}figure{margin:1em 0}img{max-width:100%}
figcaption,.caption{color:#555;font-size:13px}"""

# Records, in the page itself, whether every figure decoded: a browser check reads data-images.
CHECK = """<script>window.addEventListener('load',function(){var i=[].slice.call(document.images);
var ok=i.filter(function(x){return x.complete&&x.naturalWidth>0}).length;
document.body.setAttribute('data-images',ok+'/'+i.length);});</script>"""


def _write_html(folder: ReportFolder, title: str, sections: list[Section]) -> None:
    parts = [f"<!doctype html><html lang='en'><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
             f"<style>{CSS}</style>{CHECK}</head><body><h1>{html.escape(title)}</h1>"]
    for s in sections:
        parts.append(f"<h{s.level}>{html.escape(s.title)}</h{s.level}>")
        for b in s.blocks:
            if b[0] == "text":
                parts.append(f"<p>{html.escape(b[1])}</p>")
            elif b[0] == "list":
                parts.append("<ul>" + "".join(f"<li>{html.escape(x)}</li>" for x in b[1]) + "</ul>")
            elif b[0] == "table":
                parts.append(html_table(b[2]) + (f"<p class='caption'>{html.escape(b[3])}</p>" if b[3] else ""))
            elif b[0] == "figure":
                shown = _shown(b[1])
                if shown is None:  # PDF only: a browser page cannot inline it, so link the files
                    links = " ".join(f"<a href='figures/{p.name}'>{p.name}</a>" for p in b[1])
                    parts.append(f"<p>{links}</p><p class='caption'>{html.escape(b[2])}</p>")
                    continue
                mime = "image/png" if shown.suffix == ".png" else "image/svg+xml"
                data = base64.b64encode(shown.read_bytes()).decode()
                parts.append(f"<figure><img alt='{html.escape(b[2])}' src='data:{mime};base64,{data}'>"
                             f"<figcaption>{html.escape(b[2])}</figcaption></figure>")
    parts.append("</body></html>")
    folder.claim("index.html").write_text("\n".join(parts), encoding="utf-8")
