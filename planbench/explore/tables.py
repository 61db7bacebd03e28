"""The explorer's tables as DataFrames (one builder per view); the app shows them sortable, the export as HTML."""
from __future__ import annotations

import numpy as np
import pandas as pd

from planbench.explore.data import ExploreData, ProblemRef
from planbench.harness.results import final_view, suite_table

FAILED = "not valid"


def experiments_table(data: ExploreData) -> pd.DataFrame:
    """One row per experiment: its problems, map entries, planners, runs, success rate and failed runs."""
    rows = []
    for ex in data.experiments:
        r = data.runs_of(ex)
        rows.append({"experiment": ex, "problems": len(data.problems[ex]), "maps": r["map"].nunique(),
                     "planners": r["label"].nunique(), "runs": len(r), "success %": round(100 * float(r["valid"].mean()), 2),
                     "failed runs": int((~r["valid"]).sum())})
    return pd.DataFrame(rows)


def planners_table(data: ExploreData) -> pd.DataFrame:
    """planbench.harness.results.suite_table over every experiment: success, gaps per problem, mean rank, time."""
    t = suite_table(data.runs)
    out = pd.DataFrame({"experiment": t["experiment"], "planner": t["label"], "problems": t["problems"], "runs": t["runs"],
                        "success %": (100 * t["success_rate"]).round(2), "problems solved": t["problems_solved"],
                        "mean gap %": t["mean_gap_pct"].round(3), "median gap %": t["median_gap_pct"].round(3),
                        "gap on common problems %": t["common_gap_pct"].round(3), "mean rank": t["mean_rank"].round(3),
                        "median time ms": (1e3 * t["median_time_s"]).round(3)})
    return out


def maps_table(data: ExploreData) -> pd.DataFrame:
    """One row per map entry of each experiment: its stored maps, corner rule, problems and runs."""
    r = data.runs
    g = r.groupby(["experiment", "map"], sort=False)
    return pd.DataFrame({"maps stored": g["grid"].nunique(), "corner": g["corner"].first(), "problems": g["pid"].nunique(),
                         "runs": g.size(), "success %": (100 * g["valid"].mean()).round(2)}).reset_index()


def runs_table(runs: pd.DataFrame) -> pd.DataFrame:
    """A problem's runs, final paths (final_view): planner, seed, status and the referee's verdict, length, gap, turns,
    time (planner + smoother), and the planner's own length."""
    runs = final_view(runs)
    return pd.DataFrame({"planner": runs["label"], "seed": runs["seed"], "status": runs["status"],
                         "valid": np.where(runs["valid"], "yes", "no"), "length": runs["length"].round(4),
                         "gap %": runs["gap_pct"].round(3), "turns": runs["turns"], "time ms": (1e3 * runs["time_s"]).round(3),
                         "iterations": runs["iterations"], "planner length": runs["planner_length"].round(4),
                         "reason": runs["reason"].fillna("")}).reset_index(drop=True)


def failures_table(data: ExploreData) -> tuple[pd.DataFrame, list[ProblemRef]]:
    """Every run that failed or whose path the referee rejected, with its reason, and the problem it belongs to."""
    bad = data.runs[~data.runs["valid"]]
    by_pid = {(p.experiment, p.pid): p for ex in data.experiments for p in data.problems[ex]}
    refs = [by_pid[(e, pid)] for e, pid in zip(bad["experiment"], bad["pid"])]
    t = pd.DataFrame({"experiment": bad["experiment"], "problem": [r.slug for r in refs], "planner": bad["label"],
                      "seed": bad["seed"], "status": np.where(bad["status"] == "solved", "rejected", bad["status"]),
                      "reason": bad["reason"].fillna("")}).reset_index(drop=True)
    return t, refs
