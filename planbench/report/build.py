"""Build a report from a store: report.md, a self-contained index.html, figures (PNG/SVG/PDF), tables/*.csv and *.tex."""
from __future__ import annotations

import base64
import json
import html
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path as FsPath

import numpy as np
import pandas as pd

from planbench.errors import ReportError, StoreError
from planbench.harness.plugin_metrics import with_plugin_metrics
from planbench.harness.results import (aggregate_table, final_view, load_histories, load_runs, run_gaps, suite_table,
                                       time_clock)
from planbench.harness.provenance import sessions as recorded_sessions
from planbench.harness.store import Store
from planbench.report import figures, tables
from planbench.report.latex import latex_table
from planbench.report import provenance, suite_stats
from planbench.report.numbers import fmt_value
from planbench.report.output import ReportFolder, ReportOptions, md_text
from planbench.report.render import parallel_figures
from planbench.metrics import TIE_RTOL
from planbench.plot import _pyplot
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


def sentence(text: str) -> str:
    """A spec's description as a sentence: a full stop only where it ends without one ("?." never)."""
    text = text.rstrip()
    return text if text.endswith((".", "?", "!")) else text + "."


def short_caption(caption: str, most: int = 2) -> str:
    """The .tex caption: the long caption's first sentence, or two when the first is short (report.md keeps it all)."""
    parts = re.split(r"(?<=[.!?])\s+(?=[A-Z])", caption.strip())
    out = parts[0]
    if most > 1 and len(parts) > 1 and len(out) < 80:
        out += " " + parts[1]
    return out


def _slug(s: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", s.lower()).strip("-")


def md_table(df: pd.DataFrame) -> str:
    head = "| " + " | ".join(html.escape(str(c), quote=False) for c in df.columns) + " |"
    rule = "|" + "|".join("---" for _ in df.columns) + "|"
    rows = ["| " + " | ".join(html.escape(fmt_value(v, str(c)), quote=False).replace("|", "/") for c, v in zip(df.columns, r)) + " |"
            for r in df.itertuples(index=False)]
    return "\n".join([head, rule, *rows])


def inline_html(text: str) -> str:
    """Escaped prose with Markdown code spans (`x`) as <code>: the page shows what report.md renders."""
    return re.sub(r"`([^`]+)`", r"<code>\1</code>", html.escape(text))


def html_table(df: pd.DataFrame) -> str:
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in df.columns)
    body = "".join("<tr>" + "".join(f"<td>{inline_html(fmt_value(v, str(c)))}</td>" for c, v in zip(df.columns, r)) + "</tr>"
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
                 intro: str = "", options: ReportOptions | None = None, base: str | FsPath | None = None) -> FsPath:
    """Write the report of one campaign (the store's only one when ``campaign`` is None).

    Only files the report owns are written or replaced (see planbench.report.output): a non-empty
    folder without an earlier report's manifest is refused unless ``options.force``. ``base``: a store to compare
    with, in a "Since base" section.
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
        runs = final_view(load_runs(store_path, campaign))  # every table, test, figure and sentence: final paths
        grids = {m: store.load_map(campaign, m) for m in dict.fromkeys(runs["grid"])}
        sessions = recorded_sessions(store.db, campaign)
        left_out = store.skipped(campaign)  # skip_unreachable: scenario problems the robot could not reach
    _check_show(options.show, list(dict.fromkeys(runs["map"])))
    folder = ReportFolder.open(out_dir, force=options.force)
    folder.reserve([(e, m) for e in dict.fromkeys(runs["experiment"]) for m in (None, *dict.fromkeys(runs.loc[runs["experiment"] == e, "map"]))])
    try:
        meta = _experiments_meta(spec_text)
        camp_doc = tomllib.loads(spec_text).get("campaign", {}) if spec_text else {}
        hist = load_histories(runs)
        agg = with_plugin_metrics(aggregate_table(runs), runs)  # plugin metrics' means as metric:NAME columns
        style = figures.FigureStyle(options.formats, options.dpi, figures.make_palette(runs["label"]))
        records, _ = provenance.entry_records(sessions, runs)
        sections = [_overview(campaign, camp_doc, runs, intro)]
        if base is not None:  # `planbench report NEW --base BASE` (planbench.compare.report)
            from planbench.compare.report import since_base

            sections.append(since_base(base, store_path, campaign))
        with parallel_figures(_pyplot().close):  # every figure is on disk before the HTML embeds it
            for ex in dict.fromkeys(runs["experiment"]):
                sections += _experiment_sections(ex, meta.get(ex, {}), runs[runs["experiment"] == ex],
                                                 hist[hist["experiment"] == ex], agg[agg["experiment"] == ex], grids,
                                                 _FigureSink(folder, style), options.show, records)
            readings = _readings(runs, sessions)
            if readings is not None:
                sections.append(readings)
            sections.append(_failures(runs))
            sections.append(_what_ran(runs, sessions, meta, camp_doc))
            if left_out:
                sections[-1].text(_left_out(left_out))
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
        for fmt in (*self.style.formats, "csv"):  # the figure, and the numbers it draws (figures.write_data)
            self.folder.claim(f"figures/{name}.{fmt}")
        return {"out": self.folder.root / "figures" / name, "style": self.style}


def _overview(campaign: str, camp: dict, runs: pd.DataFrame, intro: str) -> Section:
    s = Section("Overview")
    if camp.get("description"):
        s.text(sentence(camp["description"]))
    if intro:
        s.text(intro)
    counts = runs["status"].value_counts().to_dict()
    s.text(f"{len(runs)} runs in campaign `{campaign}`: " + ", ".join(f"{v} {k}" for k, v in sorted(counts.items())) + ". "
           "Every path was re-checked by the referee (exact cell traversal, endpoints, grid moves); a rejected path "
           "counts as a failure, never as a result. Metrics are computed by the harness the same way for every planner: "
           "length in cells, turns = turning stretches (a polyline vertex or a run of curve samples turning one way), min turn "
           "radius = 0 at a polyline kink and the arc radius of a referee-verified curve, convergence generation = first "
           "iteration reaching the run's final best, std = sample standard deviation (ddof 1) of the runs' lengths, "
           "a run's gap = 100 (length / its own problem's continuous optimum - 1), the exact Euclidean shortest path "
           "among the obstacle cells for the run's robot (the grid gap, to the 8-connected A* optimum, in its own column), "
           "an entry's gap % = the mean over the problems "
           "it solved of each problem's mean run gap (problem-weighted; for one problem: 100 (mean - optimum) / optimum) "
           "and its best gap % the mean over the same problems of each one's best run (so best <= mean), time = the "
           "planner's own seconds, plus its smoother's where one ran (what the harness prepares once per map, such as "
           "its move mask and distance field, and the refereeing are not counted). Values equal within a relative "
           f"{TIE_RTOL:g} are ties: named together, never a win.")
    return s


def _reference(meta: dict, runs) -> str | None:
    """The label the pairwise tests compare against: the experiment's ``reference``, else its first planner listed."""
    labels = list(dict.fromkeys(runs["label"]))
    if meta.get("reference") in labels:
        return meta["reference"]
    listed = [p.get("label", p.get("name")) for p in meta.get("planners", []) if isinstance(p, dict)]
    return next((l for l in listed if l in labels), labels[0] if labels else None)


def shown_problem(runs: pd.DataFrame, pick: str | None = None) -> tuple[str, str]:
    """The problem a multi-problem entry's figures show, and why: ``pick`` when given (a spec's ``show`` or
    ``--show``), else the longest problem every planner solved, else (none is) the longest one."""
    problems = list(dict.fromkeys(runs["problem"]))
    if pick is not None:
        if pick not in problems:
            raise ReportError(f"show = {pick!r}: no such problem in this entry; it holds {', '.join(problems[:6])}"
                              + (", ..." if len(problems) > 6 else ""))
        return pick, "chosen in the spec or with --show"
    labels = set(runs["label"])
    solved = runs[runs["valid"]].groupby("problem")["label"].agg(lambda x: set(x) >= labels)
    optimum = runs.groupby("problem")["optimum"].first()
    everyone = [p for p in problems if bool(solved.get(p, False))]
    if everyone:
        best = max(everyone, key=lambda p: optimum[p])
        return best, "the longest problem every planner solved"
    return str(optimum.idxmax()), "the longest problem (no problem was solved by every planner)"


def _names_entry(pick: str, entry: str) -> bool:
    """Whether ``--show ENTRY#..`` (or ``ENTRY-i#..``, a family's i-th map) names this map entry."""
    head = pick.split("#")[0]
    return head == entry or head.rsplit("-", 1)[0] == entry


def _check_show(show: tuple[str, ...], entries: list[str]) -> None:
    """Every --show names a map entry of the report, before anything is written (a typo was silently ignored)."""
    for p in show:
        if not any(_names_entry(p, e) for e in entries):
            raise ReportError(f"--show {p!r}: no map entry of this report is named {p.split('#')[0]!r}; its entries: "
                              f"{', '.join(entries[:8])}{' ...' if len(entries) > 8 else ''} (give ENTRY#PROBLEM)")


def _pick(meta: dict, entry: str, show: tuple[str, ...]) -> str | None:
    """The problem to show for a map entry: a --show naming one of the entry's problems (``entry#..`` or
    ``entry-i#..``), else the experiment's ``show = { entry = "problem" }``, else None (the default rule)."""
    for p in show:
        if _names_entry(p, entry):
            return p
    return (meta.get("show") or {}).get(entry)


DEADLOCK_FLAG = 0.9
FINAL_NOTE = (" Compared on final paths: the smoothed path where a smoother ran (valid only when it passed the "
              "referee), its time the planner's plus the smoother's.")


def _parameters_sentence(ex: str, runs: pd.DataFrame, records: dict, most: int = 4) -> str:
    """What ran, from the parameters table rather than the spec's prose (which said "every ACO variant at Table 1
    settings" of entries that ran their own): which entries ran their planner's defaults, which other values."""
    import dataclasses

    from planbench.registry import registry

    reg = registry()
    defaults, others = [], []
    for label in dict.fromkeys(runs["label"]):
        e = records.get((ex, label))
        if not e:
            continue
        try:
            cls = reg.planner(e["planner"])
            base = json.loads(json.dumps(dataclasses.asdict(cls.configure({}).params), default=str))
        except Exception:
            continue
        diff = {k: v for k, v in e["params"].items() if k in base and base[k] != v}
        if not diff:
            defaults.append(label)
        else:
            shown = ", ".join(f"{k} = {v}" for k, v in list(diff.items())[:most]) + (", ..." if len(diff) > most else "")
            others.append(f"{label} ({shown})")
    if not others:
        return f"Every entry ran its planner's default parameters ({', '.join(defaults)})." if defaults else ""
    return ((f"At their planner's default parameters: {', '.join(defaults)}; with" if defaults else "With")
            + f" other values than their planner's defaults: {'; '.join(others)} (all values: the parameters table "
            "under What ran).")


def _metrics_caption(main: pd.DataFrame, several: bool, paper: bool) -> str:
    """The metrics table's caption, naming only the columns the table has."""
    cols = set(main.columns)
    parts = ["Final paths (smoothed where a smoother ran; median ms = planner + smoother, over all runs as success is)."]
    if several:
        parts.append("Lengths of different problems are never pooled: gap % (each problem's mean run gap to its own "
                     "continuous optimum), best gap % (each problem's best run) and gap std (spread of a problem's runs) "
                     "are per problem, averaged over the problems solved (solved), so best gap % <= gap %; grid gap % is "
                     "to the 8-connected grid optimum; success, turns, convergence generation and median time are over "
                     "all the entry's runs.")
    else:
        parts.append(("Five metrics of the paper" if paper else "Best, mean and std length, turns, convergence generation")
                     + " plus success rate, gap % to the continuous optimum (grid gap %: to the grid optimum) and median "
                     "time.")
    if "smoother ms" in cols:
        parts.append("Smoother ms: the smoother's share of the time.")
    if "smoothed length" in cols:
        parts.append("Smoothed length and max curvature: the smoothed path where a smoother ran (inf: it has kinks).")
    if "deadlock rate" in cols:
        parts.append("Deadlock rate: the share of launched ants that got stuck, over all runs.")
    parts.append("The convergence generation counts the planner's own iterations (an ACO generation, an OMPL iteration): "
                 "compare it only within one family.")
    return " ".join(parts)


def _deadlock_flags(ex: str, agg: pd.DataFrame, records: dict, paper: bool) -> list[str]:
    """Entries whose ants deadlock in at least DEADLOCK_FLAG of launches: said plainly, with what was run and why."""
    out = []
    for r in agg.itertuples():
        rate = getattr(r, "deadlock_rate", np.nan)
        if not (isinstance(rate, float) and np.isfinite(rate) and rate >= DEADLOCK_FLAG):
            continue
        success = float(getattr(r, "success_rate", np.nan))
        if np.isfinite(success) and success >= 0.5:  # worded from the runs: most runs still returned a path
            line = (f"{r.label}: deadlock rate {rate:.2f} (at least {DEADLOCK_FLAG:g} of its launched ants got stuck), yet "
                    f"{success:.0%} of its runs returned a path: it works on this map at the cost of the ants it loses.")
        else:
            line = (f"{r.label}: deadlock rate {rate:.2f} (at least {DEADLOCK_FLAG:g} of its launched ants got stuck)"
                    + (f" and {success:.0%} of its runs returned a path" if np.isfinite(success) else "")
                    + ": this configuration does not work on this map; its lengths describe the few ants that arrived.")
        params = records.get((ex, r.label), {}).get("params", {})
        if params.get("preset") == "source":
            line += (" It runs its source's defaults (tuned for the TSP): " + (
                "the paper's comparison publishes no settings for it, so the reproduction keeps them; "
                if paper else "") + "its documented grid values are `preset = \"grid\"` (README, Tuning).")
        out.append(line)
    return out


def _not_drawn(runs: pd.DataFrame, hist: pd.DataFrame) -> str:
    """Names the entries a history figure cannot show, and why."""
    missing = [l for l in dict.fromkeys(runs["label"]) if l not in set(hist["label"])]
    return f" Not shown (no per-iteration history recorded): {', '.join(missing)}." if missing else ""


def _absent_note(runs: pd.DataFrame) -> str:
    """Names the planners with no valid run on the problem a figure shows (the legend names them too)."""
    absent = [l for l in dict.fromkeys(runs["label"]) if not runs.loc[runs["label"] == l, "valid"].any()]
    return f" No valid path on this problem: {', '.join(absent)}." if absent else ""


def _showcase(runs, hist, grids, s: Section, pick: str | None = None):
    """An entry of several problems: describe them, and keep the runs and histories of the problem its figures show
    (see shown_problem), one problem's start and goal under its own paths only."""
    maps = [grids[g] for g in dict.fromkeys(runs["grid"])]
    opt = runs.drop_duplicates("problem")["optimum"]
    sizes = sorted({f"{g.width}x{g.height}" for g in maps})
    rules = ", ".join(f"`{r}`" for r in dict.fromkeys(runs["corner"]))
    shown, why = shown_problem(runs, pick)
    shown_opt = float(runs.loc[runs["problem"] == shown, "optimum"].iloc[0])
    s.text(f"{runs['problem'].nunique()} problems on {len(maps)} map{'s' if len(maps) > 1 else ''} ({', '.join(sizes)}, "
           f"{np.mean([g.obstacle_ratio for g in maps]):.1%} obstacles on average), corner rule {rules}; exact A* optima "
           f"from {opt.min():.3f} to {opt.max():.3f}. Gaps are per problem; the figures show {why}, "
           f"{shown} (optimum {shown_opt:.3f}).")
    rows = runs[runs["problem"] == shown]
    return rows, hist[hist["key"].isin(rows["key"])], grids[rows["grid"].iloc[0]], shown


def _experiment_sections(ex: str, meta: dict, runs, hist, agg, grids, fig: _FigureSink,
                         show: tuple[str, ...] = (), records: dict | None = None) -> list[Section]:
    paper_table = meta.get("paper_table", "")
    head = Section(f"Experiment: {ex}")
    if meta.get("description"):
        head.text(sentence(meta["description"]))
    what = _parameters_sentence(ex, runs, records or {})
    if what:
        head.text(what)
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
            r_m, h_m, grid, shown = _showcase(r_m, h_m, grids, s, _pick(meta, m, show))
        else:
            grid = grids[r_m["grid"].iloc[0]]
            s.text(f"{grid.width}x{grid.height}, {grid.obstacle_ratio:.1%} obstacles, corner rule `{r_m['corner'].iloc[0]}`, "
                   f"exact A* optimum {a_m['optimum'].iloc[0]:.3f}.")
        s.table(f"{slug}-metrics", main, _metrics_caption(main, several, bool(paper_table)))
        for line in _deadlock_flags(ex, a_m, records or {}, bool(paper_table)):
            s.text(line)
        side = tables.beside_paper(a_m, m, paper_table) if not several else None
        if side is not None:
            which = "Table 3" if paper_table == "3" else tables.PN.TABLE_OF_MAP.get(m, "")
            s.table(f"{slug}-vs-paper", side, f"Ours (final paths) beside the paper's {which} (the paper's maps are not ours: compare "
                    "orderings and gaps, not absolute lengths)." + (" Table 3 prints no row for ACO5 (NMS-EACO): '-'."
                                                                    if paper_table == "3" else ""))
            s.items(tables.paper_orderings(side))
        # Per-entry distributions and tests: of lengths for one problem, of each run's gap to its own optimum for several.
        entry = runs[runs["map"] == m]
        first = ("gap_pct", "gap %") if several else ("length", "length")
        entry = entry.assign(gap_pct=run_gaps(entry)) if several else entry
        s.table(f"{slug}-medians", tables.medians(entry, first), ("Final paths: medians over the entry's valid runs, gap % per "
                "run to its own problem's continuous optimum, with percentile-bootstrap 95% confidence intervals that "
                "resample problems (a cluster bootstrap: runs of one problem are not independent)." if several else
                "Final paths: medians over valid runs with percentile-bootstrap 95% confidence intervals."))
        if ref is not None and len(set(entry["label"])) > 1 and several:
            paired = suite_stats.wilcoxon_table(entry, ref)
            s.table(f"{slug}-tests", paired, f"{ref} against each algorithm over this entry's problems, paired by problem "
                    "(runs of different problems are never pooled): two-sided Wilcoxon signed-rank test, Holm-corrected per "
                    "metric and question; the direction is read from the signed-rank sums (R+: problems where "
                    f"{ref} is lower, weighted by rank). Both solved: the problems both solved; failures penalised: every "
                    "problem, one only one of the two solved counting for the solver. min p (Holm): the smallest corrected "
                    "p this many problems allow." + FINAL_NOTE)
            s.items(suite_stats.wilcoxon_sentences(paired, ref))
        elif ref is not None and len(set(entry["label"])) > 1:
            s.table(f"{slug}-tests", tables.comparisons(entry, ref, first[0], over_problems=suite),
                    f"Two-sided Mann-Whitney U of {ref} against each algorithm over this problem's successful runs, "
                    f"Holm-corrected per metric; A12 < 0.5 means {ref}'s values are lower. Turns and convergence "
                    "generation are compared within one planner family only, heading change (radians) across families; "
                    "where success rates differ the verdict says how many runs each solved. min p (Holm): the smallest "
                    "corrected p these run counts allow." + FINAL_NOTE)
        title = f"{m}, problem {shown}" if several else m
        s.figure(figures.best_paths(r_m, grid, f"{title}: best final path of each algorithm", **fig(f"{slug}-paths")),
                 "Best final path of each algorithm (smoothed where a smoother ran)" + (" (the paper's Figs. 5a-8a)." if paper_table else ".")
                 + _absent_note(r_m))
        families = tables.planner_families(r_m)
        if not h_m.empty:  # one column of panels per family: an OMPL iteration is not an ACO generation
            s.figure(figures.convergence(h_m, f"{title}: convergence (median, IQR band)", families=families,
                                         **fig(f"{slug}-convergence")),
                     "Best length so far of the planner's path per iteration: median over runs with the interquartile "
                     "band, a run without a path yet counting as infinitely long (drawn where finite), the share of runs "
                     "solved below; one column per planner family" + (" (the paper's Figs. 5b-8b)" if paper_table else "")
                     + "." + _not_drawn(r_m, h_m))
        if r_m["history_time"].notna().any():
            s.figure(figures.convergence_time(h_m, f"{title}: best length against time (median, IQR band)",
                                              **fig(f"{slug}-convergence-time")),
                     "Best length so far of the planner's path against wall-clock seconds, so planners with different "
                     "iteration counts compare on one axis (ACO generations spread evenly over each run's time); a run "
                     "without a path yet counts as infinitely long, the band and median are drawn where finite, the "
                     "share of runs solved below." + _not_drawn(r_m, h_m))
        s.figure(figures.distributions(r_m, f"{title}: distributions over runs", **fig(f"{slug}-distributions")),
                 "Final path's length and turns, and the planner's convergence generation, per algorithm (valid runs).")
        radius = meta.get("turning_radius")
        if not radius and meta.get("summary"):
            s.table(f"{slug}-final", tables.drivability(r_m, None),
                    "The final path of each algorithm (smoothed where a smoother ran, else the planner's own): length, "
                    "min turn radius (0 at a polyline kink), turning stretches, total heading change and angle over length "
                    "(Bench-MR's AOL), time to a first path and the final path's median time: the planner's plus the smoother's, "
                    "both measured in the worker (refereeing and metrics excluded), the smoother's share in its own column.")
        if radius:
            s.table(f"{slug}-drivability", tables.drivability(r_m, float(radius)),
                    f"The path a car would drive (smoothed where a smoother ran, else the planner's own): its length, its "
                    f"min turn radius (0 at a polyline kink; the arc radius of a curve whose headings and radius the referee "
                    f"verified), turning stretches, and the share of runs whose min turn radius is at least {radius:g} "
                    f"(2 % slack), i.e. drivable by the Ackermann car of turning radius {radius:g}. Median ms is the final "
                    f"path's time: the planner's plus the smoother's, both measured in the worker (refereeing and metrics "
                    f"excluded), with the smoother's share in its own column.")
            s.figure(figures.best_paths(tables.final_paths(r_m), grid, f"{title}: shortest final path of each algorithm",
                                        path_col="final_path", length_col="final_length", valid_col="final_valid",
                                        **fig(f"{slug}-final-paths")),
                     "The shortest final (smoothed or kinematic) path of each algorithm.")
        sm = r_m[(r_m["planner"] == "nms-eaco") & (r_m["smoother"] == "bezier") & r_m["valid"] & (r_m["smoothed_valid"] == 1)]
        if not sm.empty:
            best = sm.loc[sm["length"].idxmin()]
            s.figure(figures.smoothed_path(best, grid, f"{title}: NMS-EACO best path, Bezier-smoothed (Eq. 15)",
                                           **fig(f"{slug}-bezier")),
                     ("The paper's Fig. 9: the" if paper_table else "The") + " cubic Bezier smoothing of NMS-EACO's best "
                     "path, coloured by curvature.")
        sections.append(s)
    if suite:
        sections.append(_across_problems(ex, runs, matrix, ref, meta.get("rivals"), fig))
    if meta.get("tuned") and ref is not None:
        s = Section(f"{ex}: does {ref} still lead?", level=3)
        s.items(tables.tuned_leads(agg, ref, meta.get("tuning_budget", ""), runs=runs))
        sections.append(s)
    if meta.get("summary"):
        s = Section(f"{ex}: who wins on what", level=3)
        radius = meta.get("turning_radius")
        s.items(tables.summary_sentences(runs, float(radius) if radius else None))
        sections.insert(1, s)
    if paper_table == "6-8" and ref is not None and agg["map"].nunique() > 1:
        s = Section(f"{ex}: Table 9 and the paper's orderings", level=3)
        s.table(f"{fig.folder.name(ex)}-table9", tables.table9(agg, ref), "Final paths: mean over the maps of (other - "
                "NMS-EACO); positive = NMS-EACO lower. The paper's rows: its Table 9 (Alg.4 - Alg.5) as printed, and the "
                "same differences recomputed from its own Tables 6-8.")
        mine = tables.PN.table9_from_tables_6_8()
        s.text(f"Table 9 checked against the paper: mean, turns, convergence generation and std recomputed from its "
               f"Tables 6-8 ({mine[1]:.2f}, {mine[2]:.2f}, {mine[3]:.2f}, {mine[4]:.2f}) agree with its Table 9 "
               f"({tables.PN.TABLE9[1]:.2f}, {tables.PN.TABLE9[2]:.2f}, {tables.PN.TABLE9[3]:.2f}, "
               f"{tables.PN.TABLE9[4]:.2f}); the best length does not ({mine[0]:.2f} against {tables.PN.TABLE9[0]:.2f}) "
               f"because Table 8 prints Alg.5's best as {tables.PN.TABLES_6_8['Map-3']['Alg.5'][0]:.2f} where the paper's "
               f"text says {tables.PN.TABLE8_ALG5_BEST_IN_TEXT:.2f} (which gives 0.03): our transcription is the "
               "paper's, the disagreement is within the paper.")
        s.items(tables.orderings(agg, ref, runs))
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
    clock = time_clock(runs)[1]
    s.items([x for x in sentences if x] + [profiles.profile_sentence(lengths, times, ref, clock=clock)])
    suite_rows = suite_table(runs).drop(columns=["experiment"])
    s.table(f"{slug}-suite", tables.suite_rows(suite_rows),
            "Final paths, per planner over all problems: gaps to each problem's continuous optimum (grid gap: to its "
            "8-connected grid optimum), averaged over the problems the planner solved and, to compare planners, over "
            "the common problems every planner solved; mean rank per problem by mean length. Gaps and "
            "ranks use valid runs (a problem a planner never solved ranks it last); success_rate is the share of all its "
            "runs with an accepted path, so read the two together.")
    if paired is not None:
        s.table(f"{slug}-wilcoxon", paired, f"Final paths: {ref} against each planner over problems, paired by problem: two-sided "
                "Wilcoxon signed-rank test (scipy; zero differences dropped), Holm-corrected per metric and question, the "
                f"direction read from the signed-rank sums (R+: problems where {ref} is lower, weighted by rank; R-: "
                "where it is higher), never from counts. Two questions, reported apart: both solved (each planner's mean "
                f"valid final-path length, or median final-path {clock} seconds (planner + smoother, on this machine), per problem, over the problems both solved: the quality of their paths) "
                "and failures penalised (every problem either solved; one only one of the two solved counts as a "
                "difference larger than any between two paths, in the solver's favour). Hodges-Lehmann: the estimated "
                f"shift other - {ref} on the problems both solved (cells; ms for time; positive: {ref} lower). min p "
                "(Holm): the smallest corrected p the exact test can give with this many problems and comparisons. "
                "Deterministic planners (1 run per problem) are compared here.")
    if result is not None:
        s.table(f"{slug}-friedman", suite_stats.friedman_table(result, ref), "Final paths: Friedman test over the problems (scipy; "
                "a planner that never solved a problem ranks last there) and Nemenyi post-hoc p-values against "
                f"{ref} (scikit-posthocs): the numbers the sentences above quote.")
    s.table(f"{slug}-profile", profiles.profile_table(lengths, times), "Final paths: performance-profile shares the sentence quotes: "
            "of all problems, those on which the planner has the best mean length, a length within 1.05x the best, and "
            "the best median time (ties count for each).")
    if result is not None:
        s.figure(suite_stats.critical_difference(result, f"{ex}: critical differences (Nemenyi, alpha {ALPHA:g})",
                                                 **fig(f"{slug}-critical-difference")),
                 "Mean rank per problem (1 = shortest); a bar joins planners the Nemenyi test cannot tell apart.")
    s.figure(profiles.profile_figure(lengths, times, f"{ex}: performance profiles", **fig(f"{slug}-performance-profile")),
             "Dolan-More performance profiles: the share of all problems on which a planner's value is within tau x the "
             "best planner's on that problem (left: mean valid final-path length per problem; right: median final-path "
             f"{clock} seconds, planner + smoother, over its runs of the problem). A problem the planner never solved "
             "never counts as within, so the curve's right end is its share of problems solved; tau = 1 is the share on which it is best (ties count for each).")
    by_bucket = buckets.bucket_table(runs)
    if not by_bucket.empty:
        s.figure(buckets.bucket_figure(by_bucket, f"{ex}: by Moving AI bucket", **fig(f"{slug}-by-bucket")),
                 "Final paths: gap to the continuous optimum (per-problem mean over valid runs; unsolved problems are "
                 "left out, the legend says how many each planner solved) and median "
                 f"{clock} seconds per problem, planner + smoother (all runs, failed ones included), against the Moving AI "
                 "bucket floor(optimal length / 4), computed from each problem's exact grid optimum: median over the "
                 "problems of a bucket with the interquartile band.")
    return s


def _failures(runs: pd.DataFrame) -> Section:
    s = Section("Failed and rejected runs")
    bad = runs[~runs["valid"]]
    if bad.empty:
        s.text("None: every run returned a path that passed the referee.")
        return s
    t = bad.groupby(["experiment", "map", "label", "status"]).agg(runs=("key", "size"), example=("reason", "first")).reset_index()
    s.table("failures", t, "Runs without an accepted final path (the planner's, or its smoothing), grouped; the reason "
            "is the first one recorded.")
    return s


def _readings(runs: pd.DataFrame, sessions) -> Section | None:
    """The readings of the paper the report's planners declare, with each entry's value (None when none declares one)."""
    records, _ = provenance.entry_records(sessions, runs)
    table = provenance.readings_table(records)
    if table.empty:
        return None
    s = Section("Readings of the paper")
    s.table("readings", table, "Where the paper leaves room, the reading each planner declares in its code "
            "(`readings` on the planner class, so this table cannot drift from it): the paper's text or equation, our "
            "reading, why, and the entries it applies to with their effective value of the parameter that carries it "
            "(a different value is a different, named configuration).")
    return s


def _what_ran(runs: pd.DataFrame, sessions, meta: dict, camp_doc: dict) -> Section:
    """What ran and where, as the store recorded it when the runs were made (never the rendering machine's)."""
    s = Section("What ran")
    s.text(provenance.run_dates(runs))
    s.table("what-ran-task", provenance.task_table(runs, meta, camp_doc, provenance.entry_records(sessions, runs)[0]),
            "The task each entry faced, one per experiment: the robot every path was refereed as (a disc keeps at "
            "least its radius from every obstacle), the start pose of kinematic entries, the time budget per run and "
            "its clock (`cpu`: CPU seconds of the run's own process, `wall`: wall-clock seconds), the turning radius; "
            "and what ended its runs, as each planner recorded it: the budget, a cap (iterations or nodes), or the "
            "planner finishing by itself, failed runs included where their planner said (`not recorded`: a planner "
            "that does not say, or a run killed before it could).")
    env = provenance.environment_table(sessions, runs)
    if env.empty:
        s.text("The store records no environment for these runs (they were made before planbench recorded it): "
               "software versions, processor and executor are unknown.")
    else:
        s.table("what-ran-environment", env, "Each `planbench run` session that made runs of this report: when it started, how "
                "many of the runs it made, planbench (and its git commit when run from a checkout, +dirty with "
                "uncommitted changes), Python and library versions, processor, cores, operating system and executor, "
                "and how busy the machine was: its 1-minute load average when the session started and ended, and the "
                "CPU seconds its runs got per wall second.")
        warning = provenance.load_warning(sessions, runs)
        if warning:
            s.text(warning)
    entries, resolved = provenance.entries_table(sessions, runs, meta=meta, camp=camp_doc)
    if entries.empty:
        return s
    note = (f" Not recorded at run time, resolved now from the stored overrides with the installed planners (smoother "
            f"parameters at their defaults): {', '.join(resolved)}." if resolved else "")
    s.table("what-ran-parameters", entries, "Each entry's effective parameters, defaults included (after presets, tuned values "
            "and the spec's overrides), its planner's distribution and version, and its smoother's parameters." + note)
    return s


def _left_out(rows: list[tuple]) -> str:
    """One sentence per map entry on the scenario problems its ``skip_unreachable`` dropped (count, first lines)."""
    by: dict[tuple[str, str], list[int]] = {}
    for ex, entry, _, line, _ in rows:
        by.setdefault((ex, entry), []).append(int(line))
    parts = [f"{len(lines)} in experiment {ex} map entry {entry} (scenario lines {', '.join(map(str, lines[:5]))}"
             + (", ..." if len(lines) > 5 else "") + ")" for (ex, entry), lines in by.items()]
    return ("Scenario problems left out because the experiment's robot cannot reach their goal (`skip_unreachable = "
            f"true`): {len(rows)} in all, " + "; ".join(parts) + ".")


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
                folder.claim(f"tables/{name}.tex").write_text(latex_table(df, short_caption(caption), name), encoding="utf-8")
                lines += [md_table(df), "", f"*{md_text(caption)}* (`tables/{name}.csv`, `tables/{name}.tex`)" if caption else "", ""]
            elif b[0] == "figure":
                _, paths, caption = b
                shown = _shown(paths)
                others = ", ".join(f"[{p.suffix[1:].upper()}](figures/{p.name})" for p in paths if p is not shown)
                text = md_text(caption)  # a caption may quote labels and failure reasons: HTML taken literally
                if shown is not None:
                    alt = text.replace("[", "\\[").replace("]", "\\]")
                    lines += [f"![{alt}](figures/{shown.name})", ""]
                lines += [f"*{text}*" + (f" ({others})" if others else ""), ""]
    lines[0] = f"# {md_text(title)}"
    folder.claim("report.md").write_text("\n".join(lines), encoding="utf-8")


CSS = """body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:.6em 0;font-size:13px}th,td{border:1px solid #ccc;padding:3px 7px;text-align:right}
th{background:#eef3f8}td:first-child,th:first-child{text-align:left}figure{margin:1em 0}img{max-width:100%}
figcaption,.caption{color:#555;font-size:13px}code{background:#f3f3f3;padding:0 3px;border-radius:3px}"""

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
                parts.append(f"<p>{inline_html(b[1])}</p>")
            elif b[0] == "list":
                parts.append("<ul>" + "".join(f"<li>{inline_html(x)}</li>" for x in b[1]) + "</ul>")
            elif b[0] == "table":
                parts.append(html_table(b[2]) + (f"<p class='caption'>{inline_html(b[3])}</p>" if b[3] else ""))
            elif b[0] == "figure":
                shown = _shown(b[1])
                if shown is None:  # PDF only: a browser page cannot inline it, so link the files
                    links = " ".join(f"<a href='figures/{p.name}'>{p.name}</a>" for p in b[1])
                    parts.append(f"<p>{links}</p><p class='caption'>{inline_html(b[2])}</p>")
                    continue
                mime = "image/png" if shown.suffix == ".png" else "image/svg+xml"
                data = base64.b64encode(shown.read_bytes()).decode()
                parts.append(f"<figure><img alt='{html.escape(b[2].replace('`', ''))}' src='data:{mime};base64,{data}'>"
                             f"<figcaption>{inline_html(b[2])}</figcaption></figure>")
    parts.append("</body></html>")
    folder.claim("index.html").write_text("\n".join(parts), encoding="utf-8")
