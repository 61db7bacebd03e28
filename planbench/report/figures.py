"""Report figures (seaborn/matplotlib, headless): best paths, convergence bands, distributions, smoothed path."""
from __future__ import annotations

import json
from pathlib import Path as FsPath

import numpy as np
import pandas as pd

from planbench.plot import _pyplot, draw_map

PNG_META = {"Software": None}  # no version string in the files: the same data give the same bytes


def _save(fig, path: FsPath) -> FsPath:
    fig.tight_layout()
    fig.savefig(path, dpi=100, metadata=PNG_META)
    _pyplot().close(fig)
    return path


def _points(path_json: str | None) -> np.ndarray | None:
    if not path_json:
        return None
    return np.asarray(json.loads(path_json), dtype=float) + 0.5


def _convergence_axes(fig, ax, xlabel: str, title: str, log_x: bool, out: FsPath) -> FsPath:
    """Labels, scale and legend shared by the convergence figures, then save."""
    if log_x:
        ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("best length so far")
    ax.set_title(title)
    ax.legend(fontsize=7, ncol=2)
    return _save(fig, out)


def best_paths(runs: pd.DataFrame, grid, title: str, out: FsPath, path_col: str = "path", length_col: str = "length",
               valid_col: str = "valid") -> FsPath:
    """Each algorithm's best valid path on the map (the paper's Figs. 5a-8a); columns name which path."""
    plt = _pyplot()
    import seaborn as sns

    fig, ax = plt.subplots(figsize=(7, 7))
    draw_map(ax, grid)
    labels = list(dict.fromkeys(runs["label"]))
    colors = sns.color_palette("tab10", len(labels))
    for color, label in zip(colors, labels):
        ok = runs[(runs["label"] == label) & runs["valid"] & runs[valid_col].astype(bool)]
        if ok.empty:
            continue
        best = ok.loc[ok[length_col].idxmin()]
        pts = _points(best[path_col])
        ax.plot(pts[:, 0], pts[:, 1], lw=1.8, color=color, label=f"{label}: {best[length_col]:.2f}")
    start = runs.iloc[0]
    ax.plot(start["start_x"] + 0.5, start["start_y"] + 0.5, "o", color="tab:green", ms=8)
    ax.plot(start["goal_x"] + 0.5, start["goal_y"] + 0.5, "*", color="tab:red", ms=12)
    ax.set_title(title)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.06), ncol=2, fontsize=8, frameon=False)
    return _save(fig, out)


def convergence(hist: pd.DataFrame, title: str, out: FsPath) -> FsPath:
    """Best-so-far length per iteration: median over runs with the interquartile band (Figs. 5b-8b)."""
    plt = _pyplot()
    import seaborn as sns

    fig, ax = plt.subplots(figsize=(7, 4.2))
    labels = list(dict.fromkeys(hist["label"]))
    for color, label in zip(sns.color_palette("tab10", len(labels)), labels):
        h = hist[hist["label"] == label]
        # A run without a path yet counts as infinitely long, so the median is non-increasing and is
        # drawn only once half the runs have a path (quantiles over the solved runs alone jump about).
        g = h.assign(best=h["best"].fillna(np.inf)).groupby("iteration")["best"]
        q = g.quantile([0.25, 0.5, 0.75]).unstack().replace(np.inf, np.nan)
        if q.empty or q[0.5].isna().all():
            continue
        ax.plot(q.index, q[0.5], color=color, lw=1.6, label=label)
        ax.fill_between(q.index, q[0.25], q[0.75], color=color, alpha=0.18, lw=0)
    # OMPL's thousands of iterations beside ACO's tens need a log axis.
    return _convergence_axes(fig, ax, "iteration", title, hist["iteration"].max() > 500, out)


def best_over_time(hist: pd.DataFrame, points: int = 200) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Best cost so far on one log-spaced time grid, per label: an array [runs, points] (inf before a path).

    ``hist`` is load_histories' long format, whose seconds are the planner's clock where it kept one
    and the run's time spread evenly over its iterations otherwise (ACO).
    """
    pos = hist["time_s"][hist["time_s"] > 0]
    if hist.empty or pos.empty or pos.max() <= pos.min():
        return np.zeros(0), {}
    grid = np.geomspace(pos.min(), pos.max(), points)
    rows: dict[str, list[np.ndarray]] = {}
    for _, g in hist.groupby("key", sort=False):
        t = g["time_s"].to_numpy()
        best = np.fmin.accumulate(g["best"].fillna(np.inf).to_numpy())
        i = np.searchsorted(t, grid, side="right") - 1
        rows.setdefault(g["label"].iloc[0], []).append(np.where(i >= 0, best[np.clip(i, 0, None)], np.inf))
    return grid, {label: np.vstack(r) for label, r in rows.items()}


def convergence_time(hist: pd.DataFrame, title: str, out: FsPath) -> FsPath:
    """Best length so far against seconds: median over runs with the interquartile band, log time axis."""
    plt = _pyplot()
    import seaborn as sns

    grid, curves = best_over_time(hist)
    fig, ax = plt.subplots(figsize=(7, 4.2))
    labels = list(curves)
    for color, label in zip(sns.color_palette("tab10", len(labels)), labels):
        none = 1e300  # "no path yet" as a finite sentinel, so quantiles need no inf arithmetic
        q = np.quantile(np.minimum(curves[label], none), [0.25, 0.5, 0.75], axis=0)
        q[q >= none / 2] = np.nan
        if np.isnan(q[1]).all():
            continue
        ax.step(grid, q[1], where="post", color=color, lw=1.6, label=label)
        ax.fill_between(grid, q[0], q[2], step="post", color=color, alpha=0.18, lw=0)
    return _convergence_axes(fig, ax, "seconds", title, True, out)


def distributions(runs: pd.DataFrame, title: str, out: FsPath) -> FsPath:
    """Box plots with the runs on top: length, turns and convergence generation per algorithm."""
    plt = _pyplot()
    import seaborn as sns

    import warnings

    warnings.filterwarnings("ignore", message="vert: bool was deprecated", module="seaborn")
    ok = runs[runs["valid"]].copy()
    metrics = [("length", "path length"), ("turns", "turns"), ("convergence_generation", "convergence generation")]
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.6))
    order = list(dict.fromkeys(runs["label"]))
    for ax, (col, name) in zip(axes, metrics):
        if ok.empty:
            continue
        sns.boxplot(data=ok, x="label", y=col, order=order, ax=ax, color="#cfe0f3", fliersize=0, linewidth=0.8)
        np.random.seed(0)  # seaborn's jitter draws from numpy's global generator: fix it for identical figures
        sns.stripplot(data=ok, x="label", y=col, order=order, ax=ax, size=2.5, color="#1f4e79", alpha=0.6, jitter=0.25)
        ax.set_xlabel("")
        ax.set_ylabel(name)
        ax.tick_params(axis="x", rotation=60, labelsize=7)
    fig.suptitle(title)
    return _save(fig, out)


def smoothed_path(run: pd.Series, grid, title: str, out: FsPath) -> FsPath:
    """The Bezier-smoothed path of a run with its curvature along the curve (the paper's Fig. 9)."""
    plt = _pyplot()
    from matplotlib.collections import LineCollection

    fig, ax = plt.subplots(figsize=(7, 7))
    draw_map(ax, grid)
    raw = _points(run["path"])
    ax.plot(raw[:, 0], raw[:, 1], color="0.45", lw=1.0, ls="--", label=f"grid path {run['length']:.2f}")
    pts = _points(run["smoothed_path"])
    if pts is not None and len(pts) >= 3:
        a, b, c = pts[:-2], pts[1:-1], pts[2:]
        cross = np.abs((b - a)[:, 0] * (c - b)[:, 1] - (b - a)[:, 1] * (c - b)[:, 0])
        den = np.linalg.norm(b - a, axis=1) * np.linalg.norm(c - b, axis=1) * np.linalg.norm(c - a, axis=1)
        kappa = np.where(den > 1e-12, 2 * cross / np.maximum(den, 1e-12), 0.0)
        kappa = np.concatenate([[kappa[0]], kappa, [kappa[-1]]])
        segs = np.stack([pts[:-1], pts[1:]], axis=1)
        lc = LineCollection(segs, cmap="plasma", linewidths=2.4)
        lc.set_array(np.minimum((kappa[:-1] + kappa[1:]) / 2, 2.0))
        ax.add_collection(lc)
        fig.colorbar(lc, ax=ax, fraction=0.046, pad=0.04, label="curvature, 1/cell (clipped at 2)")
        ax.plot([], [], color="purple", lw=2.4, label=f"Bezier {run['smoothed_length']:.2f}, max curvature {run['smoothed_max_curvature']:.2f}")
    ax.set_title(title)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.05), fontsize=8, frameon=False)
    return _save(fig, out)
