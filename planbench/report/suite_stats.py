"""Statistics across the problems of an experiment (Demsar 2006): Friedman test, Nemenyi post-hoc, critical differences,
and Wilcoxon signed-rank tests of the reference against each planner, paired by problem.

The tests come from maintained libraries (scipy's Friedman and Wilcoxon tests, scikit-posthocs' Nemenyi test
and critical-difference diagram); this module only builds the problems x planners matrices they read: each
planner's mean length per problem, a planner that never solved a problem counting as infinitely long
(it ranks last; ties share the average rank).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path as FsPath

import numpy as np
import pandas as pd

from planbench.harness.results import mean_length_matrix, problem_matrix
from planbench.report.stats import ALPHA, holm

MIN_PROBLEMS = 5


def length_matrix(runs: pd.DataFrame) -> pd.DataFrame:
    """Problems x labels: mean valid length (see mean_length_matrix), inf where a planner never solved the problem."""
    return mean_length_matrix(runs).fillna(np.inf)


def time_matrix(runs: pd.DataFrame, solved_only: bool = False) -> pd.DataFrame:
    """Problems x labels in mean_length_matrix's order: median time_s over the planner's runs of the problem (failed
    runs included: their time was spent); with ``solved_only``, NaN where the planner never solved the problem."""
    m = problem_matrix(runs, runs["time_s"], "median")
    if solved_only:
        m = m.where(mean_length_matrix(runs).notna())
    return m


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
              if result.p_value < ALPHA else f"finds no difference (p = {result.p_value:.2g})")
           + f"; {best} has the best mean rank ({result.mean_ranks[best]:.2f})."]
    if reference is not None and reference in result.mean_ranks.index and reference != best:
        p = float(result.nemenyi.loc[reference, best])
        out.append(f"{reference} has mean rank {result.mean_ranks[reference]:.2f}; against {best} the Nemenyi p-value is "
                   f"{p:.2g} ({'a significant' if p < ALPHA else 'no significant'} difference).")
    return out


WILCOXON_METRICS = {"length": ("shorter", "longer"), "time": ("faster", "slower")}


def paired_differences(ref: pd.Series, other: pd.Series) -> np.ndarray:
    """other - ref per problem (positive: the reference is lower), for the Wilcoxon signed-rank test.

    NaN is "never solved". A problem only one of the two solved gets a difference larger than any between two
    solutions, in the solver's favour (such problems tie among themselves); a problem neither solved is dropped."""
    a, b = ref.to_numpy(dtype=float), other.to_numpy(dtype=float)
    d = b - a
    finite = np.isfinite(d)
    big = 2.0 * float(np.abs(d[finite]).max()) + 1.0 if finite.any() else 1.0
    d = np.where(np.isfinite(a) & ~np.isfinite(b), big, d)
    d = np.where(~np.isfinite(a) & np.isfinite(b), -big, d)
    return d[np.isfinite(a) | np.isfinite(b)]


def wilcoxon(d: np.ndarray) -> tuple[float, float]:
    """scipy's two-sided Wilcoxon signed-rank test on paired differences (zeros dropped, scipy's default):
    (W, p); (0, 1) when every difference is zero (scipy's own answer, without its division warning)."""
    from scipy import stats

    if len(d) == 0:
        return (np.nan, np.nan)
    if not np.any(d != 0):
        return (0.0, 1.0)
    r = stats.wilcoxon(d, alternative="two-sided")
    return (float(r.statistic), float(r.pvalue))


def _verdict(ref: str, metric: str, lower: int, higher: int, n: int, p_holm: float, ref_failed: int = 0,
             other_failed: int = 0) -> str:
    """The direction over problems, saying how many of the wins are the loser's failures (an unsolved problem counts
    as the largest difference), so "longer" is never read as "its paths are longer" when it means "it failed"."""
    better, worse = WILCOXON_METRICS[metric]
    if not np.isfinite(p_holm):
        return f"{ref}: no problem solved by either"
    if lower == higher:
        direction = "equal on every problem" if lower == 0 else f"{better} on as many problems as {worse}"
    elif lower > higher:
        direction = f"{better} on {lower} of {n} problems" + (f" ({other_failed} of them unsolved by the other)"
                                                              if other_failed else "")
    else:
        direction = f"{worse} on {higher} of {n} problems" + (f" ({ref_failed} of them unsolved by {ref})"
                                                             if ref_failed else "")
    return f"{ref}: {direction}, {'significant' if p_holm < ALPHA else 'not significant'}"


def wilcoxon_table(runs: pd.DataFrame, ref: str) -> pd.DataFrame:
    """The reference against every other planner over problems, paired by problem: per-problem mean valid length and
    median time (see time_matrix), two-sided Wilcoxon signed-rank (scipy), Holm-corrected per metric over the planners;
    a problem a planner never solved is "no value" in both metrics (see paired_differences)."""
    matrices = {"length": mean_length_matrix(runs), "time": time_matrix(runs, solved_only=True)}
    rows = []
    for metric, m in matrices.items():
        others = [l for l in m.columns if l != ref]
        part = []
        for label in others:
            a, b = m[ref], m[label]
            d = paired_differences(a, b)
            both = np.isfinite(a) & np.isfinite(b)
            w, p = wilcoxon(d)
            part.append({"metric": metric, "against": label, "problems": len(d), "solved by both": int(both.sum()),
                         "only reference solved": int((np.isfinite(a) & ~np.isfinite(b)).sum()),
                         "only other solved": int((~np.isfinite(a) & np.isfinite(b)).sum()),
                         "reference lower": int((d > 0).sum()), "ties": int((d == 0).sum()),
                         "other lower": int((d < 0).sum()),
                         "median difference": float((b - a)[both].median()) * (1e3 if metric == "time" else 1.0)
                         if both.any() else np.nan,
                         "W": w, "p": p})
        for r, q in zip(part, holm([r["p"] for r in part])):
            r["p (Holm)"] = float(q)
            r["verdict"] = _verdict(ref, metric, r["reference lower"], r["other lower"], r["problems"], q,
                                    r["only other solved"], r["only reference solved"])
        rows += part
    cols = ["metric", "against", "problems", "solved by both", "only reference solved", "only other solved",
            "reference lower", "ties", "other lower", "median difference", "W", "p", "p (Holm)", "verdict"]
    return pd.DataFrame(rows, columns=cols)


def wilcoxon_sentence(table: pd.DataFrame, ref: str) -> str:
    """One sentence on length: against whom the reference is significantly shorter or longer, paired by problem."""
    rows = table[table["metric"] == "length"].to_dict("records")
    sig = [r for r in rows if r["p (Holm)"] < ALPHA]
    name = lambda r: f"{r['against']} (Holm p = {r['p (Holm)']:.2g})"  # noqa: E731
    shorter = [name(r) for r in sig if r["reference lower"] > r["other lower"]]
    longer = [name(r) for r in sig if r["reference lower"] < r["other lower"] and r["only other solved"] < r["other lower"]]
    failing = [name(r) for r in sig if r["reference lower"] < r["other lower"] and r["only other solved"] >= r["other lower"]]
    same = [r["against"] for r in rows if r["p (Holm)"] >= ALPHA]
    untested = [r["against"] for r in rows if not np.isfinite(r["p (Holm)"])]
    parts = ([f"significantly shorter than {', '.join(shorter)}"] if shorter else []) + \
            ([f"significantly longer than {', '.join(longer)}"] if longer else []) + \
            ([f"behind {', '.join(failing)} only through problems it did not solve"] if failing else []) + \
            ([f"not significantly different from {', '.join(same)}"] if same else []) + \
            ([f"not tested against {', '.join(untested)} (no problem solved by either)"] if untested else [])
    n = max((r["problems"] for r in rows), default=0)
    if n and 2.0 ** (1 - n) >= ALPHA:  # the exact test's smallest two-sided p: every difference one way
        parts.append(f"with {n} problems no two-sided p-value can fall below {2.0 ** (1 - n):.2g}")
    return f"Paired by problem (Wilcoxon signed-rank, Holm): {ref} is " + "; ".join(parts) + "." if parts else ""
