"""Statistics across the problems of an experiment (Demsar 2006): Friedman test, Nemenyi post-hoc, critical differences.

The tests come from maintained libraries (scipy's Friedman test, scikit-posthocs' Nemenyi test and
critical-difference diagram); this module only builds the problems x planners matrix they read: each
planner's mean length per problem, a planner that never solved a problem counting as infinitely long
(it ranks last; ties share the average rank).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path as FsPath

import numpy as np
import pandas as pd

from planbench.harness.results import mean_length_matrix

MIN_PROBLEMS = 5


def length_matrix(runs: pd.DataFrame) -> pd.DataFrame:
    """Problems x labels: mean valid length (see mean_length_matrix), inf where a planner never solved the problem."""
    return mean_length_matrix(runs).fillna(np.inf)


@dataclass(frozen=True)
class FriedmanResult:
    """Friedman's chi-square over problems, its p-value, and each planner's mean rank (1 = shortest)."""

    statistic: float
    p_value: float
    mean_ranks: pd.Series
    nemenyi: pd.DataFrame  # pairwise p-values (labels x labels)
    problems: int


def friedman(matrix: pd.DataFrame) -> FriedmanResult:
    """Friedman test over the matrix's rows and the Nemenyi post-hoc test (needs >= 3 planners, >= 2 problems)."""
    import scikit_posthocs as sp
    from scipy import stats

    finite = matrix.replace(np.inf, np.nan)
    big = float(np.nanmax(finite.to_numpy())) if np.isfinite(finite.to_numpy()).any() else 1.0
    values = matrix.replace(np.inf, 10.0 * big + 1.0)  # unsolved: longer than anything solved, ties among themselves
    stat, p = stats.friedmanchisquare(*[values[c].to_numpy() for c in values.columns])
    ranks = values.rank(axis=1, method="average").mean(axis=0)
    nemenyi = sp.posthoc_nemenyi_friedman(values.reset_index(drop=True))
    return FriedmanResult(float(stat), float(p), ranks, nemenyi, len(values))


def critical_difference(result: FriedmanResult, title: str, out: FsPath, style) -> list[FsPath]:
    """Demsar's critical-difference diagram: mean ranks on one axis, bars join planners Nemenyi cannot tell apart."""
    import scikit_posthocs as sp

    from planbench.report.figures import _pyplot, _save

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 2.2 + 0.18 * len(result.mean_ranks)))
    colours = {label: style.color(label) for label in result.mean_ranks.index}
    sp.critical_difference_diagram(result.mean_ranks, result.nemenyi, ax=ax, color_palette=colours)
    ax.set_title(f"{title}\nFriedman chi2 = {result.statistic:.2f}, p = {result.p_value:.2g}, {result.problems} problems",
                 fontsize=9)
    return _save(fig, out, style)


def suite_sentences(ex: str, result: FriedmanResult, reference: str | None) -> list[str]:
    """Plain sentences: does the Friedman test see a difference, who ranks first, where the reference stands."""
    best = result.mean_ranks.idxmin()
    out = [f"{ex}: over {result.problems} problems the Friedman test "
           + (f"finds the planners differ (chi2 = {result.statistic:.2f}, p = {result.p_value:.2g})"
              if result.p_value < 0.05 else f"finds no difference (p = {result.p_value:.2g})")
           + f"; {best} has the best mean rank ({result.mean_ranks[best]:.2f})."]
    if reference is not None and reference in result.mean_ranks.index and reference != best:
        p = float(result.nemenyi.loc[reference, best])
        out.append(f"{reference} has mean rank {result.mean_ranks[reference]:.2f}; against {best} the Nemenyi p-value is "
                   f"{p:.2g} ({'a significant' if p < 0.05 else 'no significant'} difference).")
    return out
