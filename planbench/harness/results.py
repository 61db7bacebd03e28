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
               "median_cpu_s", "median_peak_rss_mb", "median_expanded"]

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
    for r in runs.itertuples():
        h, t = run_history(r.history, r.history_time, r.time_s)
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
    t = np.array([first_solution_s(h, ht, ts) for h, ht, ts in zip(runs["history"], runs["history_time"], runs["time_s"])],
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


def run_gaps(runs: pd.DataFrame) -> pd.Series:
    """Each run's gap %, 100 * (length / its own problem's optimum - 1): NaN without a valid path or an optimum."""
    gaps = pd.Series(gap_pct(runs["length"].astype(float), runs["optimum"].astype(float)), index=runs.index)
    return gaps.where(runs["valid"].astype(bool))


def _final_time_s(runs: pd.DataFrame) -> pd.Series:
    """A run's final-path seconds: the planner's plus, where a smoother ran, the smoother's (both timed in the worker;
    NaN for a smoothed run from a store that did not record the smoother's time)."""
    smoothed = runs["smoother"].fillna("").astype(bool)
    return runs["time_s"].astype(float) + runs["smoothed_time_s"].astype(float).where(smoothed, 0.0)


def final_cpu_s(runs: pd.DataFrame) -> pd.Series:
    """A run's final-path CPU seconds: planning plus, where a smoother ran, smoothing (NaN where the store has none)."""
    smoothed = runs["smoother"].fillna("").astype(bool)
    return _column(runs, "cpu_s") + _column(runs, "smooth_cpu_s").where(smoothed, 0.0)


def _column(runs: pd.DataFrame, name: str) -> pd.Series:
    """A float column, all NaN where the frame has none (one built by hand, or from a store before the column)."""
    return runs[name].astype(float) if name in runs else pd.Series(np.nan, index=runs.index)


def aggregate_table(runs: pd.DataFrame) -> pd.DataFrame:
    """The paper's five metrics plus success rate, gap to optimum, median time and time to a first path, per map and label.

    The gap is normalised per problem first and problem-weighted (planbench.metrics.gap_summary), so a map entry holding many
    problems (a .scen selection, a generated family) never measures one problem's path against another's
    optimum. Such an entry has no single ``optimum``, and no best, mean or std length (they would pool
    different problems): NaN there, with ``problems`` saying how many it holds and ``best_gap_pct`` /
    ``std_gap_pct`` (per problem, then averaged) in their place. For one problem per entry the figures are
    the paper's, as before."""
    out = []
    runs = runs.assign(_gap=run_gaps(runs), _pid=problem_ids(runs))
    for (ex, m, label), g in runs.groupby(["experiment", "map", "label"], sort=False):
        ok = g[g["valid"]]
        n = len(ok)
        problems = g["_pid"].nunique()
        single = problems == 1
        gaps = gap_summary(ok["_gap"], ok["_pid"])
        sm = ok[ok["smoothed_valid"] == 1] if "smoothed_valid" in ok else ok.iloc[0:0]
        out.append({
            "experiment": ex, "map": m, "planner": g["planner"].iloc[0], "label": label, "runs": len(g),
            "success_rate": n / len(g), "best_length": ok["length"].min() if n and single else np.nan,
            "mean_length": ok["length"].mean() if n and single else np.nan,
            "mean_turns": ok["turns"].mean() if n else np.nan,
            "mean_convergence_generation": ok["convergence_generation"].mean() if n else np.nan,
            "std_length": (ok["length"].std(ddof=STD_DDOF) if n > 1 else (0.0 if n else np.nan)) if single else np.nan,
            "gap_to_optimum": gaps.mean_gap,
            "median_time_s": _final_time_s(g).median(), "optimum": g["optimum"].iloc[0] if single else np.nan,
            "median_first_solution_s": median_first_solution_s(ok),
            "smoothed_mean_length": sm["smoothed_length"].mean() if len(sm) and single else np.nan,
            "smoothed_max_curvature": sm["smoothed_max_curvature"].max() if len(sm) else np.nan,
            "smoothed_valid_rate": len(sm) / n if n and g["smoother"].notna().any() else np.nan,
            "deadlock_rate": deadlock_rate(g), "problems": problems, "best_gap_pct": gaps.best_gap, "std_gap_pct": gaps.std_gap,
            "median_smoother_time_s": g["smoothed_time_s"].astype(float).median() if g["smoother"].fillna("").astype(bool).any()
            else np.nan,
            "median_cpu_s": final_cpu_s(g).median(), "median_peak_rss_mb": _column(g, "peak_rss_mb").median(),
            "median_expanded": _column(g, "expanded").median(),
        })
    return pd.DataFrame(out, columns=AGG_COLUMNS)


SUITE_COLUMNS = ["experiment", "label", "problems", "runs", "success_rate", "mean_gap_pct", "median_gap_pct", "mean_rank",
                 "median_time_s"]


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

    Lengths are rounded to 1e-9 so that two optimal paths summed in another order tie."""
    return problem_matrix(runs, runs["length"].where(runs["valid"]), "mean").round(9)


def suite_table(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per (experiment, label) over all its problems: per-problem gaps summarised across problems, and the
    mean rank per problem by mean length (a planner that never solved a problem ranks last; ties share the average)."""
    out = []
    runs = runs.assign(_gap=run_gaps(runs), _pid=problem_ids(runs))
    for ex, g in runs.groupby("experiment", sort=False):
        labels = list(dict.fromkeys(g["label"]))
        ranks = mean_length_matrix(g).fillna(np.inf).rank(axis=1, method="average")
        for label in labels:
            r = g[g["label"] == label]
            gaps = gap_summary(r["_gap"], r["_pid"])
            out.append({
                "experiment": ex, "label": label, "problems": r["_pid"].nunique(), "runs": len(r),
                "success_rate": float(r["valid"].mean()), "mean_gap_pct": gaps.mean_gap,
                "median_gap_pct": gaps.median_gap, "mean_rank": float(ranks[label].mean()),
                "median_time_s": float(r["time_s"].median()),
            })
    return pd.DataFrame(out, columns=SUITE_COLUMNS)
