"""pandas views of a store: tidy runs, long-format histories, and the aggregate table per map and planner."""
from __future__ import annotations

import functools
import json
import sqlite3
from pathlib import Path as FsPath
from typing import Sequence

import numpy as np
import pandas as pd

from planbench.errors import StoreError
from planbench.harness.store import Store
from planbench.metrics import STD_DDOF, gap_pct, gap_summary

AGG_COLUMNS = ["experiment", "map", "planner", "label", "runs", "success_rate", "best_length", "mean_length", "mean_turns",
               "mean_convergence_generation", "std_length", "gap_to_optimum", "median_time_s", "optimum",
               "smoothed_mean_length", "smoothed_max_curvature", "smoothed_valid_rate", "median_first_solution_s",
               "deadlock_rate", "problems", "best_gap_pct", "std_gap_pct", "median_smoother_time_s",
               "continuous_optimum", "grid_gap_pct", "grid_best_gap_pct", "problems_solved", "median_cpu_s",
               "median_peak_rss_mb", "median_expanded", "planner_mean_length", "planner_gap_pct", "planner_median_time_s"]

# What makes two runs the same problem within a map entry: the stored map (one per entry, or map i of a generated
# family), the corner rule, start and goal.
PROBLEM_KEY = ["grid", "corner", "start_x", "start_y", "goal_x", "goal_y"]


def load_runs(path: str | FsPath, campaign: str | None = None, columns: Sequence[str] | None = None) -> pd.DataFrame:
    """One row per run the campaign's latest spec asks for, in spec order (tidy); JSON columns stay strings.
    ``columns``: only these (existing) run columns, e.g. without the paths and histories."""
    store = Store(path, create=False)
    try:
        # Only the runs the campaign's latest spec asks for, in the spec's order (`current` is written in
        # task order; the runs table is in the order runs finished, which differs between executors).
        # Stores from before `current` existed: all runs, as stored.
        q = ("SELECT " + (", ".join(f"r.{c}" for c in columns) if columns else "r.*") + " FROM runs r LEFT JOIN current c ON c.campaign = r.campaign AND c.experiment = r.experiment "
             "AND c.key = r.key WHERE (c.key IS NOT NULL OR NOT EXISTS (SELECT 1 FROM current o WHERE o.campaign = r.campaign))"
             + (" AND r.campaign = ?" if campaign else "") + " ORDER BY r.campaign, c.rowid, r.rowid")
        df = pd.read_sql_query(q, store.db, params=(campaign,) if campaign else None)
    except (sqlite3.DatabaseError, pd.errors.DatabaseError) as exc:
        raise StoreError(f"{path}: cannot read runs ({exc})") from None
    finally:
        store.close()
    if df.empty:
        raise StoreError(f"{path}: no runs for campaign {campaign!r}" if campaign else
                         f"{path}: the store holds no runs yet (run a campaign into it: planbench run SPEC --store {path})")
    from planbench.harness.store import KINEMATIC_COLUMNS, MEASURE_COLUMNS

    for col in (*KINEMATIC_COLUMNS, "smoothed_time_s", "continuous_optimum", *MEASURE_COLUMNS):  # a store from before them
        if col not in df:
            df[col] = np.nan
    df["grid"] = df["grid"].fillna(df["map"]) if "grid" in df else df["map"]  # before families: the entry's own map
    df["valid"] = df["valid"].fillna(0).astype(bool)
    return df


def run_history(history: str | None, history_time: str | None, time_s: float) -> tuple[np.ndarray, np.ndarray]:
    """A run's stored history (NaN where it had no path yet) and the second of each entry: the clock the
    planner recorded (anytime OMPL planners), else the run's time spread evenly over its iterations (ACO
    records no clock per generation). Every reader of histories goes through here."""
    if not isinstance(history, str) or not history:
        return np.zeros(0), np.zeros(0)
    if not isinstance(history_time, str) or not history_time:
        history_time = None
    total = float(time_s) if time_s is not None and np.isfinite(time_s) else 0.0
    return _parsed_history(history, history_time, 0.0 if history_time else total)


@functools.lru_cache(maxsize=4096)
def _parsed_history(history: str, history_time: str | None, total: float) -> tuple[np.ndarray, np.ndarray]:
    """run_history's parse, once per run: a report reads each history in several tables and figures, and an anytime
    OMPL history holds an entry per iteration (3.5 million numbers in the head-to-head store, 1.5 s to parse).
    The arrays are read-only, as they are shared."""
    h = np.array([np.nan if v is None else v for v in json.loads(history)], dtype=float)
    if history_time is not None:
        t = np.asarray(json.loads(history_time), dtype=float)
    else:
        t = total * np.arange(1, len(h) + 1) / max(len(h), 1)
    h.setflags(write=False)
    t.setflags(write=False)
    return h, t


def load_histories(runs: pd.DataFrame) -> pd.DataFrame:
    """Long format: one row per (run, iteration) with the stored best cost and its second (see run_history)."""
    parts = []
    # A history is the planner's: its seconds spread over the planner's own time, never the smoother's (final_view).
    clock = runs["planner_time_s"] if "planner_time_s" in runs else runs["time_s"]
    for r, own_s in zip(runs.itertuples(), clock):
        h, t = run_history(r.history, r.history_time, own_s)
        if len(h):
            parts.append(pd.DataFrame({"key": r.key, "experiment": r.experiment, "map": r.map, "label": r.label, "seed": r.seed,
                                       "iteration": np.arange(1, len(h) + 1), "best": h, "time_s": t}))
    cols = ["key", "experiment", "map", "label", "seed", "iteration", "best", "time_s"]
    return pd.concat(parts, ignore_index=True)[cols] if parts else pd.DataFrame(columns=cols)


def first_solution_s(history: str | None, history_time: str | None, time_s: float) -> float:
    """Seconds to the first solution: the second of the run's first finite history entry."""
    h, t = run_history(history, history_time, time_s)
    hit = np.flatnonzero(np.isfinite(h))
    return float(t[hit[0]]) if len(hit) else float("nan")


def median_first_solution_s(runs: pd.DataFrame) -> float:
    """Median seconds to a first path over the given runs (NaN when none has a history)."""
    clock = runs["planner_time_s"] if "planner_time_s" in runs else runs["time_s"]  # the planner's own seconds
    t = np.array([first_solution_s(h, ht, ts) for h, ht, ts in zip(runs["history"], runs["history_time"], clock)],
                 dtype=float)
    t = t[np.isfinite(t)]
    return float(np.median(t)) if len(t) else float("nan")


def deadlock_rate(runs: pd.DataFrame) -> float:
    """Mean share of launched ants that deadlocked (from each run's info; every run counts, failed ones too); NaN when
    no run records it (non-ACO planners)."""
    rates = []
    for info in runs["info"]:
        if isinstance(info, str) and '"deadlock_rate"' in info:
            v = json.loads(info).get("deadlock_rate")
            if v is not None:
                rates.append(float(v))
    return float(np.mean(rates)) if rates else float("nan")


# The planner's raw path, kept beside the final one under these names (final_view).
PLANNER_COLUMNS = {"valid": "planner_valid", "length": "planner_length", "turns": "planner_turns",
                   "heading_change": "planner_heading_change", "max_curvature": "planner_max_curvature",
                   "min_turn_radius": "planner_min_turn_radius", "min_clearance": "planner_min_clearance",
                   "path": "planner_path", "time_s": "planner_time_s"}
# Where a smoother ran, the final path's value of each column comes from its smoothed twin.
SMOOTHED_OF = {"length": "smoothed_length", "turns": "smoothed_turns", "heading_change": "smoothed_heading_change",
               "max_curvature": "smoothed_max_curvature", "min_turn_radius": "smoothed_min_turn_radius",
               "min_clearance": "smoothed_min_clearance", "path": "smoothed_path"}


def final_view(runs: pd.DataFrame) -> pd.DataFrame:
    """Runs as the robot would drive them (DESIGN: a run's final path): where a smoother ran, the smoothed path and its
    metrics, valid only when the planner's path and the smoothing both passed the referee (a failed smoothing is a
    failed final path); elsewhere the planner's own. ``time_s`` is planner + smoother wall seconds, ``cpu_s`` planner +
    smoother CPU seconds (NaN where the store has no CPU columns). The planner's raw path stays in ``planner_*``
    columns (PLANNER_COLUMNS, ``planner_time_ms``, ``planner_cpu_s``, ``planner_gap_pct``). Gaps: ``gap_pct`` against
    the problem's continuous (any-angle) optimum, ``grid_gap_pct`` against the 8-connected grid optimum. Idempotent:
    every table, statistic, figure and sentence reads this view, so a frame already final is returned as it is."""
    if "planner_length" in runs:
        return runs
    r = runs.copy()
    for col in (*PLANNER_COLUMNS, *SMOOTHED_OF.values(), "smoothed_valid", "smoothed_time_s", "cpu_s", "smooth_cpu_s",
                "continuous_optimum", "optimum"):
        if col not in r:
            r[col] = np.nan
    r["valid"] = r["valid"].fillna(0).astype(bool)
    smoothed = r["smoother"].fillna("").astype(str).astype(bool) if "smoother" in r else pd.Series(False, index=r.index)
    for col, name in PLANNER_COLUMNS.items():
        r[name] = r[col]
    for col, twin in SMOOTHED_OF.items():  # numbers stay float even where a store column is all NULL (object dtype)
        if col == "path":
            r[col] = r[twin].where(smoothed, r[col])
        else:
            r[col] = pd.to_numeric(r[twin], errors="coerce").astype(float).where(
                smoothed, pd.to_numeric(r[col], errors="coerce").astype(float))
    r["valid"] = r["planner_valid"] & (~smoothed | (r["smoothed_valid"].fillna(0) == 1))
    # The smoother ran only on a valid planner path: elsewhere it cost nothing (so failed runs keep their time and the
    # medians stay over the same runs as success); a smoothed run without a recorded smoother time stays NaN.
    ran = smoothed & r["planner_valid"]
    r["smoother_time_s"] = r["smoothed_time_s"].astype(float).where(ran, 0.0)
    r.loc[ran & ~(r["smoothed_valid"].fillna(0) == 1), "smoother_time_s"] = \
        r["smoother_time_s"].fillna(0.0)  # a smoother that raised recorded no time: its failure counts, not its clock
    r["time_s"] = r["planner_time_s"].astype(float) + r["smoother_time_s"]
    r["planner_time_ms"] = r["planner_time_s"].astype(float) * 1e3
    r["planner_cpu_s"] = r["cpu_s"].astype(float)
    r["cpu_s"] = r["planner_cpu_s"] + r["smooth_cpu_s"].astype(float).where(ran, 0.0).fillna(0.0)
    cont = r["continuous_optimum"].astype(float)
    r["gap_pct"] = pd.Series(gap_pct(r["length"].astype(float), cont), index=r.index).where(r["valid"])
    r["grid_gap_pct"] = pd.Series(gap_pct(r["length"].astype(float), r["optimum"].astype(float)), index=r.index).where(r["valid"])
    r["planner_gap_pct"] = pd.Series(gap_pct(r["planner_length"].astype(float), cont),
                                     index=r.index).where(r["planner_valid"].astype(bool))
    return r


def time_clock(runs: pd.DataFrame) -> tuple[str, str]:
    """The column time verdicts and profiles read, and its name: the final path's CPU seconds (``cpu_s``) when every
    run has them, else its wall seconds (``time_s``), as stores from before CPU time was recorded have."""
    r = final_view(runs)
    cpu = r["cpu_s"].astype(float)
    return ("cpu_s", "CPU") if len(cpu) and bool(np.isfinite(cpu).all()) else ("time_s", "wall")


def run_gaps(runs: pd.DataFrame, column: str = "gap_pct") -> pd.Series:
    """Each run's final-path gap % (``gap_pct``: to its problem's continuous optimum; ``grid_gap_pct``: to its grid
    optimum), see final_view: NaN without a valid final path or a reference."""
    return final_view(runs)[column]


def _final_time_s(runs: pd.DataFrame) -> pd.Series:
    """A run's final-path wall seconds, planner + smoother (final_view's ``time_s``; the explorer's attributes read it)."""
    return final_view(runs)["time_s"]


def final_cpu_s(runs: pd.DataFrame) -> pd.Series:
    """A run's final-path CPU seconds: planning plus, where a smoother ran, smoothing (final_view's ``cpu_s``)."""
    return final_view(runs)["cpu_s"]


def _column(runs: pd.DataFrame, name: str) -> pd.Series:
    """A float column, all NaN where the frame has none (one built by hand, or from a store before the column)."""
    return runs[name].astype(float) if name in runs else pd.Series(np.nan, index=runs.index)


def aggregate_table(runs: pd.DataFrame) -> pd.DataFrame:
    """The paper's five metrics plus success rate, gap to optimum, median time and time to a first path, per map and
    label, all of the final path (final_view); the planner's raw path in the ``planner_*`` columns.

    The gap is normalised per problem first and problem-weighted (planbench.metrics.gap_summary), so a map entry holding
    many problems (a .scen selection, a generated family) never measures one problem's path against another's optimum.
    ``gap_to_optimum``, ``best_gap_pct`` and ``std_gap_pct`` are to each problem's continuous optimum, ``grid_gap_pct``
    and ``grid_best_gap_pct`` to its 8-connected grid optimum. Such an entry has no single ``optimum``, and no best, mean
    or std length (they would pool different problems): NaN there, with ``problems`` saying how many it holds. Success
    and median time are over the same runs (all of them, failed ones included)."""
    out = []
    runs = final_view(runs)
    runs = runs.assign(_pid=problem_ids(runs))
    for (ex, m, label), g in runs.groupby(["experiment", "map", "label"], sort=False):
        ok = g[g["valid"]]
        n = len(ok)
        problems = g["_pid"].nunique()
        single = problems == 1
        gaps = gap_summary(ok["gap_pct"], ok["_pid"])
        grid = gap_summary(ok["grid_gap_pct"], ok["_pid"])
        raw = g[g["planner_valid"].astype(bool)]
        smoothed = g["smoother"].fillna("").astype(bool)
        sm = g[smoothed & g["planner_valid"].astype(bool) & (g["smoothed_valid"] == 1)]
        cpu = g["cpu_s"].astype(float)
        out.append({
            "experiment": ex, "map": m, "planner": g["planner"].iloc[0], "label": label, "runs": len(g),
            "success_rate": n / len(g), "best_length": ok["length"].min() if n and single else np.nan,
            "mean_length": ok["length"].mean() if n and single else np.nan,
            "mean_turns": ok["turns"].mean() if n else np.nan,
            "mean_convergence_generation": ok["convergence_generation"].mean() if n else np.nan,
            "std_length": (ok["length"].std(ddof=STD_DDOF) if n > 1 else (0.0 if n else np.nan)) if single else np.nan,
            "gap_to_optimum": gaps.mean_gap,
            "median_time_s": g["time_s"].astype(float).median(), "optimum": g["optimum"].iloc[0] if single else np.nan,
            "median_first_solution_s": median_first_solution_s(raw),
            "smoothed_mean_length": sm["smoothed_length"].mean() if len(sm) and single else np.nan,
            "smoothed_max_curvature": sm["smoothed_max_curvature"].max() if len(sm) else np.nan,
            "smoothed_valid_rate": len(sm) / len(raw) if len(raw) and smoothed.any() else np.nan,
            "deadlock_rate": deadlock_rate(g), "problems": problems, "best_gap_pct": gaps.best_gap,
            "std_gap_pct": gaps.std_gap,
            "median_smoother_time_s": g["smoother_time_s"].astype(float).median() if smoothed.any() else np.nan,
            "continuous_optimum": g["continuous_optimum"].iloc[0] if single else np.nan,
            "grid_gap_pct": grid.mean_gap, "grid_best_gap_pct": grid.best_gap, "problems_solved": int(ok["_pid"].nunique()),
            "median_cpu_s": cpu.median() if len(cpu) and bool(np.isfinite(cpu).all()) else np.nan,
            "median_peak_rss_mb": _column(g, "peak_rss_mb").median(), "median_expanded": _column(g, "expanded").median(),
            "planner_mean_length": raw["planner_length"].mean() if len(raw) and single else np.nan,
            "planner_gap_pct": gap_summary(raw["planner_gap_pct"], raw["_pid"]).mean_gap,
            "planner_median_time_s": g["planner_time_s"].astype(float).median(),
        })
    return pd.DataFrame(out, columns=AGG_COLUMNS)


SUITE_COLUMNS = ["experiment", "label", "problems", "runs", "success_rate", "problems_solved", "mean_gap_pct",
                 "median_gap_pct", "common_problems", "common_gap_pct", "mean_rank", "median_time_s", "median_cpu_s",
                 "grid_mean_gap_pct", "grid_median_gap_pct", "planner_mean_gap_pct", "planner_median_time_s"]


def common_problems(runs: pd.DataFrame) -> set[str]:
    """The problems (problem_ids) every label of these runs solved at least once: where gaps compare like with like."""
    r = final_view(runs)
    pid = problem_ids(r)
    labels = set(r["label"])
    solved = r[r["valid"]].groupby(pid[r["valid"]])["label"].agg(lambda x: set(x) >= labels)
    return {p for p, every in solved.items() if every}


def problem_ids(runs: pd.DataFrame) -> pd.Series:
    """A run's problem across the entries of an experiment: map entry, corner rule, start and goal (column-wise string
    concatenation: a row-wise join took most of a suite report's statistics time)."""
    cols = ["map", *PROBLEM_KEY]
    out = runs[cols[0]].astype(str)
    for c in cols[1:]:
        out = out + "|" + runs[c].astype(str)
    return out


def problem_matrix(runs: pd.DataFrame, values: pd.Series, aggfunc: str) -> pd.DataFrame:
    """Problems (rows) x labels (columns), both in spec order: ``values`` (one per run) aggregated per cell, NaN where a
    planner has none. Every problems x planners statistic reads one of these."""
    r = runs.assign(_pid=problem_ids(runs), _v=values)
    m = r.pivot_table(index="_pid", columns="label", values="_v", aggfunc=aggfunc, dropna=False)
    return m.reindex(index=list(dict.fromkeys(r["_pid"])), columns=list(dict.fromkeys(r["label"])))


def mean_length_matrix(runs: pd.DataFrame) -> pd.DataFrame:
    """Problems x labels (see problem_matrix): mean valid length, NaN where a planner never solved the problem.

    Lengths are rounded to 1e-9 so that two optimal paths summed in another order tie. Final paths (final_view)."""
    runs = final_view(runs)
    return problem_matrix(runs, runs["length"].where(runs["valid"]), "mean").round(9)


def suite_table(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per (experiment, label) over all its problems, final paths (final_view): per-problem gaps summarised
    across the problems it solved (``problems_solved``) and across the problems every planner of the experiment
    solved (``common_problems``, ``common_gap_pct``: the gap to compare between planners), and the mean rank per
    problem by mean length (a planner that never solved a problem ranks last; ties share the average). Success and
    median time are over the same runs (all of them); ``grid_*`` gaps are to the grid optimum, ``planner_*`` are the
    planner's raw path's."""
    out = []
    runs = final_view(runs)
    runs = runs.assign(_pid=problem_ids(runs))
    for ex, g in runs.groupby("experiment", sort=False):
        labels = list(dict.fromkeys(g["label"]))
        ranks = mean_length_matrix(g).fillna(np.inf).rank(axis=1, method="average")
        common = common_problems(g)
        for label in labels:
            r = g[g["label"] == label]
            ok = r[r["valid"]]
            gaps = gap_summary(ok["gap_pct"], ok["_pid"])
            grid = gap_summary(ok["grid_gap_pct"], ok["_pid"])
            on_common = ok[ok["_pid"].isin(common)]
            raw = r[r["planner_valid"].astype(bool)]
            cpu = r["cpu_s"].astype(float)
            out.append({
                "experiment": ex, "label": label, "problems": r["_pid"].nunique(), "runs": len(r),
                "success_rate": float(r["valid"].mean()), "problems_solved": int(ok["_pid"].nunique()),
                "mean_gap_pct": gaps.mean_gap, "median_gap_pct": gaps.median_gap, "common_problems": len(common),
                "common_gap_pct": gap_summary(on_common["gap_pct"], on_common["_pid"]).mean_gap,
                "mean_rank": float(ranks[label].mean()), "median_time_s": float(r["time_s"].astype(float).median()),
                "median_cpu_s": float(cpu.median()) if len(cpu) and bool(np.isfinite(cpu).all()) else np.nan,
                "grid_mean_gap_pct": grid.mean_gap, "grid_median_gap_pct": grid.median_gap,
                "planner_mean_gap_pct": gap_summary(raw["planner_gap_pct"], raw["_pid"]).mean_gap,
                "planner_median_time_s": float(r["planner_time_s"].astype(float).median()),
            })
    return pd.DataFrame(out, columns=SUITE_COLUMNS)
