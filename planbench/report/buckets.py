"""Suboptimality and time against problem difficulty: Moving AI buckets, floor(optimal length / 4).

Moving AI's .scen files number their lines' buckets this way (the first column; Sturtevant 2012), so
the bucket is computed here from each run's own ``optimum`` rather than read from a .scen file: .scen
lines and generated problems are bucketed alike, and a problem without a finite optimum has no bucket.
Every statistic is per problem first (a planner's mean gap, its median time), then median and IQR
across the problems of a bucket.
"""
from __future__ import annotations

from pathlib import Path as FsPath

import numpy as np
import pandas as pd

from planbench.generate.problems import BUCKET_WIDTH  # Moving AI: bucket = floor(optimal length / 4)
from planbench.harness.results import final_view, problem_ids, run_gaps, time_clock

BUCKET_COLUMNS = ["metric", "bucket", "label", "problems", "median", "q25", "q75"]


def bucket_of(optimum) -> np.ndarray:
    """Moving AI bucket of each optimal length (NaN without a finite positive optimum)."""
    opt = np.asarray(optimum, dtype=float)
    ok = np.isfinite(opt) & (opt > 0)
    return np.where(ok, np.floor(np.where(ok, opt, 0.0) / BUCKET_WIDTH), np.nan)


def per_problem(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per (problem, label), final paths: its bucket, mean gap % to the continuous optimum over valid runs (NaN
    if never solved), median time of all runs (CPU where recorded, else wall: time_clock).

    Failed runs count in the time: what a planner spends on a problem it cannot solve is spent."""
    runs = final_view(runs)
    r = runs.assign(_pid=problem_ids(runs), _gap=run_gaps(runs), _bucket=bucket_of(runs["optimum"]),
                    _time=runs[time_clock(runs)[0]])
    r = r[r["_bucket"].notna()]
    g = r.groupby(["_pid", "label"], sort=False)
    out = pd.DataFrame({"bucket": g["_bucket"].first().astype(int), "gap_pct": g["_gap"].mean(),
                        "time_s": g["_time"].median()})
    return out.reset_index().rename(columns={"_pid": "problem"})


def bucket_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Long format, per metric (gap_pct, time_s), bucket and label: problems with a value, median, 25th and 75th percentile."""
    pp = per_problem(runs)
    labels = list(dict.fromkeys(runs["label"]))
    parts = []
    for metric in ("gap_pct", "time_s"):
        g = pp.dropna(subset=[metric]).groupby(["bucket", "label"])[metric]
        t = pd.DataFrame({"problems": g.size(), "median": g.median(), "q25": g.quantile(0.25), "q75": g.quantile(0.75)})
        parts.append(t.reset_index().assign(metric=metric))
    out = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=BUCKET_COLUMNS)
    out["_order"] = out["label"].map({l: i for i, l in enumerate(labels)})
    return out.sort_values(["metric", "_order", "bucket"]).drop(columns="_order")[BUCKET_COLUMNS].reset_index(drop=True)


def _legend_label(table: pd.DataFrame, label: str) -> str:
    """The label, and how many of its problems it solved when not all (the gap panel shows only those)."""
    n = table[table["label"] == label].groupby("metric")["problems"].sum()
    solved, total = int(n.get("gap_pct", 0)), int(n.get("time_s", 0))
    return label if solved >= total else f"{label} (solved {solved} of {total} problems)"


def bucket_figure(table: pd.DataFrame, title: str, out: FsPath, style) -> list[FsPath]:
    """Two panels against the bucket: gap % and median time, per planner the median across problems with an IQR band."""
    from planbench.report.figures import DASHES, MARKERS, _legend_outside, _pyplot, _save, wrap, write_data

    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharex=True)
    panels = (("gap_pct", "gap to the continuous optimum, % (per-problem mean)"), ("time_s", "seconds (per-problem median)"))
    for ax, (metric, ylabel) in zip(axes, panels):
        t = table[table["metric"] == metric]
        seen: list[np.ndarray] = []
        for label in dict.fromkeys(t["label"]):
            g = t[t["label"] == label].sort_values("bucket")
            y = g["median"].to_numpy()
            same = sum(1 for s in seen if s.shape == y.shape and np.allclose(s, y))  # A* and Dijkstra: the same gaps
            seen.append(y)
            colour = style.color(label)
            ax.plot(g["bucket"], y, color=colour, lw=1.5, ls=DASHES[same % len(DASHES)], marker=MARKERS[same % len(MARKERS)],
                    ms=4 + 2 * same, mfc="none" if same else colour, label=wrap(_legend_label(table, label)))
            ax.fill_between(g["bucket"], g["q25"], g["q75"], color=colour, alpha=0.15, lw=0)
        if metric == "time_s":
            ax.set_yscale("log")
            _legend_outside(ax)
        ax.set_xlabel("Moving AI bucket, floor(optimal length / 4)")
        ax.set_ylabel(ylabel)
        ax.grid(True, lw=0.3, alpha=0.5)
    from matplotlib.ticker import MaxNLocator

    for ax in axes:  # whole buckets only, few enough that their labels never run together
        ax.xaxis.set_major_locator(MaxNLocator(nbins=10, integer=True))
    fig.suptitle(f"{title}: median over the problems of each bucket, IQR band")
    write_data(out, table)
    return _save(fig, out, style)
