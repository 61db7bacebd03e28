"""Dolan-More performance profiles (Dolan & More 2002) across the problems of an experiment.

For planner s and problem p, the performance ratio is r_ps = t_ps / min_s t_ps (t: mean length, or median
time); rho_s(tau) is the share of *all* problems with r_ps <= tau. A problem a planner never solved has
r_ps = inf (never within any tau), so rho_s(inf) is its share of problems solved; a problem no planner
solved stays in the denominator and counts against everyone.
"""
from __future__ import annotations

from pathlib import Path as FsPath

import numpy as np
import pandas as pd

TAU_MARGIN = 1.1  # the profile is drawn a little past the largest finite ratio, so every step is visible
MIN_TAU_MAX = 1.1  # all planners tied everywhere: still a readable x range
TAU_TICKS = [1, 1.01, 1.02, 1.05, 1.1, 1.2, 1.5, 2, 3, 5, 10, 20, 50, 100, 200, 500, 1000, 1e4, 1e5, 1e6]
TIME_FLOOR_S = 1e-6  # a timer's resolution: a 0 s run would make every other ratio infinite


def performance_ratios(matrix: pd.DataFrame) -> pd.DataFrame:
    """Problems x labels: value / the best (smallest) value on that problem; inf where the planner has no value.

    A value equal to the best has ratio 1 exactly, also when the best is 0 (start = goal)."""
    m = matrix.astype(float).replace(np.inf, np.nan)
    best = m.min(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = m.div(best, axis=0)
    return r.mask(m.eq(best, axis=0), 1.0).replace(np.inf, np.nan).fillna(np.inf)


def tau_grid(ratios: pd.DataFrame, tau_max: float | None = None) -> np.ndarray:
    """Every tau where some rho changes (1 and each finite ratio), then tau_max: a step plot on it is exact."""
    r = ratios.to_numpy(dtype=float)
    finite = r[np.isfinite(r)]
    top = tau_max if tau_max is not None else max(MIN_TAU_MAX, TAU_MARGIN * (finite.max() if finite.size else 1.0))
    return np.unique(np.concatenate([[1.0], finite[finite <= top], [top]]))


def performance_profile(matrix: pd.DataFrame, taus=None) -> pd.DataFrame:
    """rho curves: index tau, one column per label, rho_s(tau) = share of problems with ratio <= tau (see module doc)."""
    ratios = performance_ratios(matrix)
    taus = tau_grid(ratios) if taus is None else np.asarray(taus, dtype=float)
    n = max(len(ratios), 1)
    # A hair of slack, so a ratio of 1.05 computed as 1.0500000000000003 is within tau = 1.05.
    rho = {label: np.searchsorted(np.sort(ratios[label].to_numpy(dtype=float)), taus * (1 + 1e-12), side="right") / n
           for label in ratios.columns}
    return pd.DataFrame(rho, index=pd.Index(taus, name="tau"), columns=ratios.columns)


def _ticks(top: float, most: int = 7) -> list[float]:
    """Round taus from 1 to ``top``, at least 1/most of the log range apart, so tick labels never overlap."""
    gap = np.log(top) / most
    out = [1.0]
    for t in TAU_TICKS[1:]:
        if t <= top and np.log(t) - np.log(out[-1]) >= gap:
            out.append(t)
    return out if len(out) > 1 else [1.0, top]


def profile_figure(length: pd.DataFrame, time: pd.DataFrame, title: str, out: FsPath, style) -> list[FsPath]:
    """Two panels of step curves, log tau: share of problems within tau x the best length, and the same for time."""
    from planbench.report.figures import DASHES, _legend_outside, _pyplot, _save, wrap, write_data

    plt = _pyplot()
    from matplotlib.ticker import FuncFormatter, NullFormatter

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    panels = ((length, "length", "mean valid length"), (time.clip(lower=TIME_FLOOR_S), "time", "median time"))
    data = []
    for ax, (matrix, what, value) in zip(axes, panels):
        rho = performance_profile(matrix)
        data.append(rho.reset_index().melt(id_vars="tau", var_name="label", value_name="share").assign(panel=what))
        seen: list[np.ndarray] = []
        for label in rho.columns:
            y = rho[label].to_numpy()
            same = sum(1 for s in seen if np.array_equal(s, y))  # equal curves would hide each other: dash them
            seen.append(y)
            ax.step(rho.index, y, where="post", color=style.color(label), lw=1.6, ls=DASHES[same % len(DASHES)],
                    label=wrap(label))
        ax.set_xscale("log")
        top = float(rho.index[-1])
        ax.set_xlim(1.0, top)
        ax.set_xticks(_ticks(top), minor=False)
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:.3g}"))
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel(f"tau (within tau x the best {what})")
        ax.set_title(f"{what}: {value} per problem", fontsize=9)
        ax.grid(True, which="both", lw=0.3, alpha=0.5)
        if what == "time":
            _legend_outside(ax)
    axes[0].set_ylabel("share of problems")
    fig.suptitle(f"{title} ({len(length)} problems)")
    write_data(out, pd.concat(data, ignore_index=True)[["panel", "label", "tau", "share"]])
    return _save(fig, out, style)


def _leaders(rho_at_1: pd.Series, what: str) -> str:
    """Who has the best value on the most problems (rho at tau 1), ties listed."""
    best = float(rho_at_1.max())
    if best == 0:
        return f"no planner has a {what} (none solved a problem)"
    leaders = list(rho_at_1[rho_at_1 == best].index)
    return f"{', '.join(leaders)} {'has' if len(leaders) == 1 else 'have'} the best {what} on the most problems ({best:.0%})"


def profile_table(length: pd.DataFrame, time: pd.DataFrame, within: float = 1.05) -> pd.DataFrame:
    """The shares the profile sentence quotes, per planner: best length (tau 1), length within ``within`` x the best,
    best median time."""
    rl, rt = performance_profile(length, [1.0, within]), performance_profile(time.clip(lower=TIME_FLOOR_S), [1.0])
    return pd.DataFrame({"algorithm": list(rl.columns), "best length share": rl.iloc[0].to_numpy(),
                         f"length within {within:g}x share": rl.iloc[1].to_numpy(),
                         "best time share": rt.iloc[0].reindex(rl.columns).to_numpy()})


def profile_sentence(length: pd.DataFrame, time: pd.DataFrame, reference: str | None, within: float = 1.05,
                     clock: str = "wall") -> str:
    """Who is best on the most problems (rho at tau 1, ties listed) in final-path length and time (``clock``: CPU or
    wall, a time on this machine); the reference's share within 1.05x."""
    rl, rt = performance_profile(length, [1.0, within]), performance_profile(time.clip(lower=TIME_FLOOR_S), [1.0])
    out = (f"Performance profiles of the final paths: {_leaders(rl.iloc[0], 'length')}; "
           f"{_leaders(rt.iloc[0], f'median {clock} time (planner + smoother, on this machine)')}")
    if reference is not None and reference in rl.columns:
        out += f"; {reference} is within {within:g}x the best length on {rl.iloc[1][reference]:.0%} of the problems"
    return out + "."
