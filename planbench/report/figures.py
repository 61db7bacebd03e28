"""Report figures (seaborn/matplotlib, headless): best paths, convergence bands, distributions, smoothed path."""
from __future__ import annotations

import json
import textwrap
from dataclasses import dataclass, field
from pathlib import Path as FsPath

import numpy as np
import pandas as pd

from planbench.plot import _pyplot, draw_map, offset_polyline
from planbench.report.curves import Band, band, padded, step_values

# No version string or date in the files: the same data give the same bytes, in every format.
METADATA = {"png": {"Software": None}, "svg": {"Date": None, "Creator": None},
            "pdf": {"CreationDate": None, "Producer": None, "Creator": None}}
DASHES = ["-", (0, (5, 2)), (0, (1.5, 1.5)), (0, (6, 2, 1.5, 2)), (0, (3, 1, 1, 1, 1, 1))]
LEGEND_WRAP = 24  # characters per legend line ("Alg.2 nf-aco (interpretation of [18])" takes two)


@dataclass(frozen=True)
class FigureStyle:
    """How a report's figures are written: formats, raster dpi, and one colour per label for every figure."""

    formats: tuple[str, ...] = ("png",)
    dpi: int = 100
    palette: dict = field(default_factory=dict)

    def color(self, label: str):
        return self.palette.get(label, "0.35")


def make_palette(labels) -> dict:
    """One colour per label, fixed for a whole report (tab10, tab20 beyond 10 labels, husl beyond 20)."""
    import seaborn as sns

    labels = list(dict.fromkeys(labels))
    n = len(labels)
    name = "tab10" if n <= 10 else "tab20" if n <= 20 else "husl"
    return dict(zip(labels, sns.color_palette(name, n)))


def wrap(label: str, width: int = LEGEND_WRAP) -> str:
    """Long labels over several lines, so legend entries and tick labels never run into their neighbours."""
    return textwrap.fill(str(label), width=width, break_long_words=False) or str(label)


def _save(fig, out: FsPath, style: FigureStyle) -> list[FsPath]:
    """Write the figure once per format (``out`` without suffix); the legend may sit outside the axes."""
    import matplotlib

    from planbench.report.render import save_figure

    written = [out.with_name(out.name + "." + fmt) for fmt in style.formats]

    def save() -> None:
        # SVG text stays text (searchable, editable for a paper); fixed ids keep the bytes reproducible.
        with matplotlib.rc_context({"svg.hashsalt": "planbench", "svg.fonttype": "none"}):
            for fmt, path in zip(style.formats, written):
                fig.savefig(path, dpi=style.dpi, metadata=METADATA[fmt], bbox_inches="tight", pad_inches=0.1)

    save_figure(fig, save, _pyplot().close)  # in a forked child while a report is being built (report.render)
    return written


def _points(path_json: str | None) -> np.ndarray | None:
    if not path_json:
        return None
    return np.asarray(json.loads(path_json), dtype=float) + 0.5


def _legend_outside(ax, **kw) -> None:
    """Legend to the right of the axes, outside the data."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False, **kw)


MARKERS = ["D", "o", "s", "^", "v"]


class _Repeats:
    """Styles for curves equal to one already drawn: a dashed line, another (hollow) marker, and the twin's name."""

    def __init__(self) -> None:
        self.seen: list[tuple[str, np.ndarray]] = []

    def style(self, label: str, y: np.ndarray) -> tuple[object, dict, str]:
        """(line style, marker keywords, legend suffix) for the curve ``y`` of ``label``."""
        y = np.asarray(y, dtype=float)
        twins = [other for other, s in self.seen if s.shape == y.shape and np.allclose(s, y, equal_nan=True)]
        self.seen.append((label, y))
        same = len(twins)
        marker = {"marker": MARKERS[same % len(MARKERS)], "ms": 5 + 3 * same}
        if same:
            marker["markerfacecolor"] = "none"
        return DASHES[same % len(DASHES)], marker, f"; same curve as {twins[0]}" if twins else ""


def _legend_text(label: str, runs: int, twin: str) -> str:
    notes = ("1 run" if runs == 1 else "") + twin
    return wrap(label + (f" ({notes.lstrip('; ')})" if notes else ""))


def _path_key(pts: np.ndarray) -> bytes:
    return np.round(pts, 6).tobytes()


def best_paths(runs: pd.DataFrame, grid, title: str, out: FsPath, path_col: str = "path", length_col: str = "length",
               valid_col: str = "valid", style: FigureStyle = FigureStyle()) -> list[FsPath]:
    """Each algorithm's best valid path on the map (the paper's Figs. 5a-8a); columns name which path.

    Paths are drawn side by side (each label shifted sideways by its own small offset, like lines on
    a transit map), and a path identical to an earlier label's is dashed and says so in the legend,
    so four planners with the same 42.18 path are four visible lines.
    """
    plt = _pyplot()

    fig, ax = plt.subplots(figsize=(7, 7))
    draw_map(ax, grid)
    labels = list(dict.fromkeys(runs["label"]))
    drawn: list[tuple[str, np.ndarray, float]] = []
    for label in labels:
        ok = runs[(runs["label"] == label) & runs["valid"] & runs[valid_col].astype(bool)]
        if ok.empty:  # never hidden: named in the legend with no line
            ax.plot([], [], ls="none", marker="x", color=style.color(label), label=wrap(f"{label}: no valid path here", 34))
            continue
        best = ok.loc[ok[length_col].idxmin()]
        drawn.append((label, _points(best[path_col]), float(best[length_col])))
    n = len(drawn)
    spacing = min(0.12, 0.7 / max(n, 1))
    first_with: dict[bytes, str] = {}
    repeats: dict[bytes, int] = {}
    for i, (label, pts, length) in enumerate(drawn):
        key = _path_key(pts)
        same = repeats.get(key, 0)
        repeats[key] = same + 1
        text = f"{label}: {length:.2f}" + (f" (same path as {first_with[key]})" if same else "")
        first_with.setdefault(key, label)
        shifted = offset_polyline(pts, (i - (n - 1) / 2) * spacing)
        ax.plot(shifted[:, 0], shifted[:, 1], lw=1.5, color=style.color(label), ls=DASHES[same % len(DASHES)],
                label=wrap(text, 34), zorder=3 + i * 0.01)
    start = runs.iloc[0]
    ax.plot(start["start_x"] + 0.5, start["start_y"] + 0.5, "o", color="tab:green", ms=8, zorder=5, label="start")
    ax.plot(start["goal_x"] + 0.5, start["goal_y"] + 0.5, "*", color="tab:red", ms=12, zorder=5, label="goal")
    ax.set_title(title)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=2, fontsize=8, frameon=False)
    write_data(out, pd.DataFrame([{"label": label, "length": length, "points": json.dumps(np.round(pts - 0.5, 6).tolist())}
                                  for label, pts, length in drawn], columns=["label", "length", "points"]))
    return _save(fig, out, style)


def write_data(out: FsPath, data: pd.DataFrame) -> FsPath:
    """The numbers a figure draws, as ``<figure>.csv`` beside it (issue 27: a reader can check every figure)."""
    path = out.with_name(out.name + ".csv")
    path.parent.mkdir(parents=True, exist_ok=True)
    data.to_csv(path, index=False, float_format="%.6g")
    return path


def _draw_band(ax, share_ax, b: Band, label: str, color, ls, marker: dict, text: str, last: float, step: bool) -> None:
    """Median and IQR band where finite (curves.band), the share of runs solved on ``share_ax``; a single run or a
    curve of at most two finite points is a marker with a dotted line to ``last``."""
    finite = np.isfinite(b.median)
    single = b.runs == 1 or finite.sum() <= 2
    draw = ax.step if step else ax.plot
    kw = {"where": "post"} if step else {}
    draw(b.x, b.median, color=color, lw=1.6, ls=ls, label=None if single else text, **kw)
    if single:
        i = int(np.flatnonzero(finite)[0])
        ax.plot([b.x[-1], max(last, b.x[-1])], [b.median[-1], b.median[-1]], color=color, lw=1.2, ls=":")
        ax.plot([b.x[i]], [b.median[i]], color=color, ls=ls, lw=1.2, label=text, **marker)
    else:
        ax.fill_between(b.x, b.q25, b.q75, color=color, alpha=0.18, lw=0, **({"step": "post"} if step else {}))
    share_ax.step(b.x, b.solved, where="post", color=color, lw=1.2, ls=ls)


def _band_rows(b: Band, label: str, family: str, xname: str) -> pd.DataFrame:
    return pd.DataFrame({"family": family, "label": label, xname: b.x, "q25": b.q25, "median": b.median, "q75": b.q75,
                         "share solved": b.solved, "runs": b.runs})


def _share_axes(ax, xlabel: str) -> None:
    ax.set_ylim(-0.02, 1.02)
    ax.set_ylabel("share of runs solved")
    ax.set_xlabel(xlabel)
    ax.grid(True, lw=0.3, alpha=0.5)


def convergence(hist: pd.DataFrame, title: str, out: FsPath, style: FigureStyle = FigureStyle(),
                families: dict[str, str] | None = None) -> list[FsPath]:
    """Best-so-far length per iteration: median over runs with the interquartile band (Figs. 5b-8b), one column of
    panels per planner family (``families``: label -> family; an OMPL iteration is not an ACO generation), the share
    of runs solved below each. A run without a path yet is +inf in the median (planbench.report.curves).

    A label with one run (a deterministic planner) or a single iteration has no band and would be a
    dot: it gets a marker and a dotted line to the right edge, and "(1 run)" in the legend.
    """
    plt = _pyplot()

    labels = list(dict.fromkeys(hist["label"]))
    families = families or {}
    groups = list(dict.fromkeys(families.get(l, "") for l in labels))
    fig, axes = plt.subplots(2, len(groups), figsize=(7.5 if len(groups) == 1 else 5.2 * len(groups), 5.6),
                             squeeze=False, sharex="col", gridspec_kw={"height_ratios": [3, 1]})
    repeats = _Repeats()
    rows = []
    for col, family in enumerate(groups):
        ax, share_ax = axes[0, col], axes[1, col]
        mine = [l for l in labels if families.get(l, "") == family]
        h_f = hist[hist["label"].isin(mine)]
        last = int(h_f["iteration"].max()) if len(h_f) else 1
        for label in mine:
            h = hist[hist["label"] == label]
            color = style.color(label)
            histories = [g["best"].to_numpy(dtype=float) for _, g in h.groupby("key", sort=False)]
            b = band(np.arange(1, max(len(x) for x in histories) + 1), padded(histories))
            rows.append(_band_rows(b, label, family, "iteration"))
            if np.isnan(b.median).all():  # never hidden: named in the legend with no line
                ax.plot([], [], ls="none", marker="x", color=color, label=wrap(f"{label}: no path in half its runs"))
                share_ax.step(b.x, b.solved, where="post", color=color, lw=1.2)
                continue
            ls, marker, twin = repeats.style(label, b.median)
            _draw_band(ax, share_ax, b, label, color, ls, marker, _legend_text(label, b.runs, twin), last, step=False)
        if last > 500:  # OMPL's thousands of iterations need a log axis
            ax.set_xscale("log")
        ax.set_ylabel("best length so far")
        ax.set_title(family or title, fontsize=9 if family else None)
        _share_axes(share_ax, "iteration" + (f" ({family})" if family else ""))
        if len(groups) == 1:
            _legend_outside(ax)
        elif ax.get_legend_handles_labels()[0]:  # beside a neighbouring panel a legend outside would run into it
            ax.legend(loc="upper right", fontsize=7, frameon=False)
    if len(groups) > 1 or groups[0]:
        fig.suptitle(title)
    if rows:
        write_data(out, pd.concat(rows, ignore_index=True))
    return _save(fig, out, style)


def best_over_time(hist: pd.DataFrame, points: int = 200) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Best cost so far on one log-spaced time grid, per label: an array [runs, points] (inf before a path).

    ``hist`` is load_histories' long format, whose seconds are the planner's clock where it kept one
    and the run's time spread evenly over its iterations otherwise (ACO).
    """
    pos = hist["time_s"][hist["time_s"] > 0]
    if hist.empty or pos.empty or pos.max() <= pos.min():
        return np.zeros(0), {}
    grid = np.geomspace(pos.min(), pos.max(), points)
    rows: dict[str, list] = {}
    for _, g in hist.groupby("key", sort=False):
        rows.setdefault(g["label"].iloc[0], []).append((g["time_s"].to_numpy(), g["best"].to_numpy(dtype=float)))
    return grid, {label: step_values(r, grid) for label, r in rows.items()}


def convergence_time(hist: pd.DataFrame, title: str, out: FsPath, style: FigureStyle = FigureStyle()) -> list[FsPath]:
    """Best length so far against seconds: median over runs with the interquartile band, log time axis, and the share
    of runs solved below. A run without a path yet is +inf (planbench.report.curves): no sentinel reaches an axis.

    Single-run labels are marked where their first path appears; a curve equal to an earlier one is dashed.
    """
    plt = _pyplot()

    grid, curves = best_over_time(hist)
    fig, (ax, share_ax) = plt.subplots(2, 1, figsize=(7.5, 5.6), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    repeats = _Repeats()
    rows = []
    for label in curves:
        color = style.color(label)
        b = band(grid, curves[label])
        rows.append(_band_rows(b, label, "", "seconds"))
        if np.isnan(b.median).all():  # never hidden: named in the legend with no line
            ax.plot([], [], ls="none", marker="x", color=color, label=wrap(f"{label}: no path in half its runs"))
            share_ax.step(b.x, b.solved, where="post", color=color, lw=1.2)
            continue
        ls, marker, twin = repeats.style(label, b.median)
        _draw_band(ax, share_ax, b, label, color, ls, marker, _legend_text(label, b.runs, twin),
                   float(grid[-1]), step=True)
    ax.set_xscale("log")
    ax.set_ylabel("best length so far")
    ax.set_title(title)
    _legend_outside(ax)
    _share_axes(share_ax, "seconds")
    if rows:
        write_data(out, pd.concat(rows, ignore_index=True))
    return _save(fig, out, style)


def distributions(runs: pd.DataFrame, title: str, out: FsPath, style: FigureStyle = FigureStyle()) -> list[FsPath]:
    """Box plots with the runs on top: length, turns and convergence generation per algorithm (its report colour)."""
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
        palette = {label: style.color(label) for label in order}
        sns.boxplot(data=ok, x="label", y=col, order=order, ax=ax, hue="label", hue_order=order, palette=palette,
                    legend=False, fliersize=0, linewidth=0.8, boxprops={"alpha": 0.35})
        np.random.seed(0)  # seaborn's jitter draws from numpy's global generator: fix it for identical figures
        sns.stripplot(data=ok, x="label", y=col, order=order, ax=ax, hue="label", hue_order=order, palette=palette,
                      legend=False, size=2.5, alpha=0.8, jitter=0.25)
        ax.set_xlabel("")
        ax.set_ylabel(name)
        ax.set_xticks(range(len(order)), [wrap(label, 16) for label in order])
        ax.tick_params(axis="x", rotation=55, labelsize=7)
        for t in ax.get_xticklabels():
            t.set_horizontalalignment("right")
            t.set_rotation_mode("anchor")
    fig.suptitle(title)
    write_data(out, ok[["label", "seed", *[c for c, _ in metrics]]] if not ok.empty else
               pd.DataFrame(columns=["label", "seed", *[c for c, _ in metrics]]))
    return _save(fig, out, style)


def smoothed_path(run: pd.Series, grid, title: str, out: FsPath, style: FigureStyle = FigureStyle()) -> list[FsPath]:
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
        write_data(out, pd.DataFrame({"x": pts[:, 0] - 0.5, "y": pts[:, 1] - 0.5, "curvature": kappa}))
    else:
        write_data(out, pd.DataFrame(columns=["x", "y", "curvature"]))
    ax.set_title(title)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.08), fontsize=8, frameon=False)
    return _save(fig, out, style)


def entry_maps(runs: pd.DataFrame, grids: dict, title: str, out: FsPath, style: FigureStyle = FigureStyle(),
               most: int = 12) -> list[FsPath]:
    """The maps of an entry of several problems (a generated family), each with its problems' starts and goals joined
    by a line, so a reader sees what the suite is made of; at most ``most`` maps."""
    plt = _pyplot()
    names = list(dict.fromkeys(runs["grid"]))[:most]
    cols = min(4, len(names))
    rows = -(-len(names) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.1 * cols, 3.1 * rows + 0.4), squeeze=False)
    problems = runs.drop_duplicates("problem")
    for ax, name in zip(axes.flat, names):
        grid = grids[name]
        draw_map(ax, grid, cells=False)
        for p in problems[problems["grid"] == name].itertuples():
            ax.plot([p.start_x + 0.5, p.goal_x + 0.5], [p.start_y + 0.5, p.goal_y + 0.5], color="tab:blue", lw=0.8, alpha=0.7)
            ax.plot(p.start_x + 0.5, p.start_y + 0.5, "o", color="tab:green", ms=4)
            ax.plot(p.goal_x + 0.5, p.goal_y + 0.5, "*", color="tab:red", ms=6)
        ax.set_title(f"{name} ({grid.obstacle_ratio:.0%})", fontsize=9)
        ax.set_xlabel("")
        ax.set_ylabel("")
    for ax in list(axes.flat)[len(names):]:
        ax.axis("off")
    fig.suptitle(title)
    write_data(out, problems[problems["grid"].isin(names)][["grid", "problem", "start_x", "start_y", "goal_x", "goal_y",
                                                            "optimum"]])
    return _save(fig, out, style)
