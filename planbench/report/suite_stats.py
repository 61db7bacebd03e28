"""Statistics across the problems of an experiment (Demsar 2006): Friedman test, Nemenyi post-hoc, critical differences,
and Wilcoxon signed-rank tests of the reference against each planner, paired by problem.

The tests come from maintained libraries (scipy's Friedman and Wilcoxon tests, scikit-posthocs' Nemenyi test
and critical-difference diagram); this module only builds the problems x planners matrices they read: each
planner's mean length per problem, a planner that never solved a problem counting as infinitely long
(it ranks last; ties share the average rank). Wilcoxon verdicts answer two questions apart (the problems both
solved; every problem with failures penalised) and take their direction from the signed-rank sums, never from counts.
"""
from __future__ import annotations

import functools

from dataclasses import dataclass
from pathlib import Path as FsPath

import numpy as np
import pandas as pd

from planbench.harness.results import final_view, mean_length_matrix, problem_matrix, time_clock
from planbench.report.stats import ALPHA, holm

MIN_PROBLEMS = 5


def length_matrix(runs: pd.DataFrame) -> pd.DataFrame:
    """Problems x labels: mean valid length (see mean_length_matrix), inf where a planner never solved the problem."""
    return mean_length_matrix(runs).fillna(np.inf)


def time_matrix(runs: pd.DataFrame, solved_only: bool = False) -> pd.DataFrame:
    """Problems x labels in mean_length_matrix's order: median final-path seconds over the planner's runs of the problem
    (failed runs included: their time was spent), CPU seconds where every run has them, else wall (time_clock); with
    ``solved_only``, NaN where the planner never solved the problem."""
    runs = final_view(runs)
    m = problem_matrix(runs, runs[time_clock(runs)[0]], "median")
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

    from planbench.report.figures import _pyplot, _save, write_data

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 2.2 + 0.18 * len(result.mean_ranks)))
    write_data(out, result.nemenyi.rename_axis("label").reset_index().assign(**{"mean rank": result.mean_ranks.to_numpy()}))
    colours = {label: style.color(label) for label in result.mean_ranks.index}
    sp.critical_difference_diagram(result.mean_ranks, result.nemenyi, ax=ax, color_palette=colours)
    ax.set_title(f"{title}\nFriedman chi2 = {result.statistic:.2f}, p = {result.p_value:.2g}, {result.problems} problems",
                 fontsize=9)
    return _save(fig, out, style)


def suite_sentences(ex: str, result: FriedmanResult, reference: str | None) -> list[str]:
    """Plain sentences: does the Friedman test see a difference, who ranks first, where the reference stands."""
    best = result.mean_ranks.idxmin()
    if result.p_value < ALPHA:
        out = [f"{ex}: over {result.problems} problems the Friedman test finds the planners differ (chi2 = "
               f"{result.statistic:.2f}, p = {result.p_value:.2g}); " + significant_order(result) + "."]
    else:
        out = [f"{ex}: over {result.problems} problems the Friedman test finds no difference (p = {result.p_value:.2g}): "
               f"the planners are indistinguishable in rank ({best} has the best mean rank, "
               f"{result.mean_ranks[best]:.2f}, by chance as far as the test can tell)."]
    if reference is not None and reference in result.mean_ranks.index and reference != best:
        p = float(result.nemenyi.loc[reference, best])
        out.append(f"{reference} has mean rank {result.mean_ranks[reference]:.2f}; against {best} the Nemenyi p-value is "
                   f"{p:.2g} ({'a significant' if p < ALPHA else 'no significant'} difference).")
    return out


def significant_order(result: FriedmanResult) -> str:
    """The rank order said only where Nemenyi separates it: groups of planners, best mean rank first, each group
    significantly ahead of every later one it is said to lead; within a group (and between groups that overlap)
    the planners are indistinguishable."""
    ranks = result.mean_ranks.sort_values(kind="stable")
    labels = list(ranks.index)
    best = labels[0]
    tied = [l for l in labels[1:] if float(result.nemenyi.loc[best, l]) >= ALPHA]
    behind = [l for l in labels[1:] if l not in tied]
    head = f"{best} has the best mean rank ({ranks[best]:.2f})"
    if tied:
        head += (f", indistinguishable (Nemenyi p >= {ALPHA:g}) from " + ", ".join(f"{l} ({ranks[l]:.2f})" for l in tied))
    if behind:
        head += f"; significantly behind {best} (Nemenyi p < {ALPHA:g}): " + ", ".join(
            f"{l} ({ranks[l]:.2f})" for l in behind)
    else:
        head += "; no planner is significantly behind it"
    return head


def friedman_table(result: FriedmanResult, reference: str | None) -> pd.DataFrame:
    """The numbers the Friedman sentences quote: each planner's mean rank and Nemenyi p against the reference, with
    the test's chi-square, p-value and problem count on every row."""
    rows = [{"algorithm": label, "mean rank": float(rank),
             "Nemenyi p vs reference": float(result.nemenyi.loc[reference, label])
             if reference in result.nemenyi.index and label != reference else np.nan,
             "Friedman chi2": result.statistic, "Friedman p": result.p_value, "problems": result.problems}
            for label, rank in result.mean_ranks.items()]
    return pd.DataFrame(rows)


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


def wilcoxon(d: np.ndarray, ranks: "SignedRanks | None" = None) -> tuple[float, float]:
    """scipy's two-sided Wilcoxon signed-rank test on paired differences (zeros dropped, scipy's default):
    (W, p); (0, 1) when every difference is zero (scipy's own answer, without its division warning).

    The test sees only the signed ranks of the non-zero differences and how many zeros it dropped, so each such
    pattern is computed once: a suite repeats few patterns many times. ``ranks``: signed_ranks(d), when the caller
    has it already."""
    if len(d) == 0:
        return (np.nan, np.nan)
    ranks = ranks if ranks is not None else signed_ranks(d)
    if ranks.n == 0:
        return (0.0, 1.0)
    return _wilcoxon_of_pattern(ranks.pattern, len(d) - ranks.n)


PERMUTATION_MAX_N = 13  # scipy's own rule: with ties or zeros and at most 13 differences its p is exact (all 2^n signs)


@functools.lru_cache(maxsize=4096)
def _wilcoxon_of_pattern(signed_ranks: tuple[float, ...], zeros: int) -> tuple[float, float]:
    """scipy's answer for differences with these signed ranks and this many zeros (they steer its choice of method).

    Where scipy would enumerate all 2^n sign flips (ties or zeros, n <= 13: up to seconds per test), the same exact
    p comes from the null distribution of R+ counted by a subset-sum recurrence over the doubled ranks instead."""
    ranks = np.abs(np.asarray(signed_ranks, dtype=float))
    tied = len(np.unique(ranks)) < len(ranks)
    if (tied or zeros) and len(ranks) + zeros <= PERMUTATION_MAX_N:
        r_plus = float(sum(r for r in signed_ranks if r > 0))
        r_minus = float(-sum(r for r in signed_ranks if r < 0))
        return (min(r_plus, r_minus), _exact_signed_rank_p(ranks, r_plus))
    from scipy import stats

    d = np.asarray(signed_ranks + (0.0,) * zeros, dtype=float)
    r = stats.wilcoxon(d, alternative="two-sided")
    return (float(r.statistic), float(r.pvalue))


def _exact_signed_rank_p(ranks: np.ndarray, r_plus: float) -> float:
    """Two-sided exact p of R+ under random signs (2 x the smaller tail, at most 1), as scipy's permutation test.

    Average ranks are multiples of 1/2, so doubled they are integers and counts[k] = number of sign patterns
    whose doubled R+ is k (exact integers; a zero difference doubles every count and cancels)."""
    doubled = np.rint(2 * ranks).astype(np.int64)
    counts = np.zeros(int(doubled.sum()) + 1, dtype=np.int64)
    counts[0] = 1
    for r in doubled:
        counts[r:] = counts[r:] + counts[: len(counts) - r]
    k = int(round(2 * r_plus))
    tails = min(int(counts[: k + 1].sum()), int(counts[k:].sum()))
    return min(1.0, 2 * (tails / 2.0 ** len(doubled)))


QUESTIONS = {
    "both solved": "on the problems both solved",
    "failures penalised": "over all problems, a problem only one of the two solved counting for the solver",
}


@dataclass(frozen=True)
class SignedRanks:
    """The signed-rank sums of paired differences (other - reference): r_plus where the reference is lower, r_minus
    where it is higher, over the non-zero differences (average ranks for ties), and the Hodges-Lehmann estimate."""

    n: int
    r_plus: float
    r_minus: float
    hodges_lehmann: float
    pattern: tuple[float, ...] = ()  # the signed ranks, sorted: all the test itself reads (with the zeros' count)

    @property
    def direction(self) -> int:
        """+1: the reference is lower, -1: higher, 0: neither (equal rank sums); from the ranks, never from counts."""
        return int(np.sign(self.r_plus - self.r_minus))


def signed_ranks(d: np.ndarray) -> SignedRanks:
    """Rank sums of |d| over non-zero differences (the Wilcoxon statistic's two halves) and the Hodges-Lehmann
    estimate of the shift, the median of the Walsh averages (d_i + d_j) / 2 over i <= j (zeros included)."""
    from scipy import stats

    d = np.asarray(d, dtype=float)
    nz = d[d != 0]
    ranks = stats.rankdata(np.abs(nz)) if len(nz) else np.zeros(0)
    i, j = np.triu_indices(len(d))
    hl = float(np.median((d[i] + d[j]) / 2.0)) if len(d) else np.nan
    pattern = tuple(sorted((np.sign(nz) * ranks).tolist()))
    return SignedRanks(len(nz), float(ranks[nz > 0].sum()), float(ranks[nz < 0].sum()), hl, pattern)


def min_two_sided_p(n: int) -> float:
    """The smallest two-sided p the exact signed-rank test can give with n non-zero differences: all one way."""
    return min(1.0, 2.0 ** (1 - n)) if n > 0 else 1.0


def _verdict(ref: str, metric: str, question: str, ranks: SignedRanks, p_holm: float, ref_failed: int = 0,
             other_failed: int = 0) -> str:
    """The direction from the signed-rank sums (R+: problems where the reference is lower, weighted by rank), the
    question it answers, and how many problems each side failed, so "longer" never hides "it failed"."""
    better, worse = WILCOXON_METRICS[metric]
    if not np.isfinite(p_holm):
        return f"{ref}: not tested (no problem {'solved by both' if question == 'both solved' else 'solved by either'})"
    sums = f"R+ = {ranks.r_plus:g}, R- = {ranks.r_minus:g}"
    if ranks.n == 0:
        direction = "equal on every problem"
    elif ranks.direction == 0:
        direction = f"neither {better} nor {worse} ({sums})"
    else:
        direction = f"{better if ranks.direction > 0 else worse} ({sums})"
    failed = []
    if question == "failures penalised" and ref_failed:
        failed.append(f"{ref_failed} unsolved by {ref}")
    if question == "failures penalised" and other_failed:
        failed.append(f"{other_failed} unsolved by the other")
    tail = f" ({', '.join(failed)})" if failed else ""
    return f"{ref}: {direction} {QUESTIONS[question]}{tail}, {'significant' if p_holm < ALPHA else 'not significant'}"


WILCOXON_COLUMNS = ["metric", "question", "against", "problems", "solved by both", "only reference solved",
                    "only other solved", "reference lower", "ties", "other lower", "n (non-zero)", "R+", "R-",
                    "Hodges-Lehmann", "W", "p", "comparisons", "p (Holm)", "min p (Holm)", "verdict"]


def wilcoxon_table(runs: pd.DataFrame, ref: str) -> pd.DataFrame:
    """The reference against every other planner over problems, paired by problem, as two questions reported apart:
    "both solved" (quality: the problems both solved) and "failures penalised" (all problems; one only one of the two
    solved is a difference larger than any between two paths, see paired_differences). Per-problem mean valid length
    and median time (see time_matrix), two-sided Wilcoxon signed-rank (scipy), Holm-corrected per metric and question
    over the planners; the direction comes from the signed-rank sums, ``min p (Holm)`` is the smallest corrected p the
    test could reach with this many problems and comparisons (its power floor)."""
    matrices = {"length": mean_length_matrix(runs), "time": time_matrix(runs, solved_only=True)}
    rows = []
    for metric, m in matrices.items():
        others = [l for l in m.columns if l != ref]
        for question in QUESTIONS:
            part = []
            for label in others:
                a, b = m[ref], m[label]
                both = np.isfinite(a) & np.isfinite(b)
                d = (b - a)[both].to_numpy(dtype=float) if question == "both solved" else paired_differences(a, b)
                ranks = signed_ranks(d)
                w, p = wilcoxon(d, ranks)
                scale = 1e3 if metric == "time" else 1.0
                part.append({"metric": metric, "question": question, "against": label, "problems": len(d),
                             "solved by both": int(both.sum()),
                             "only reference solved": int((np.isfinite(a) & ~np.isfinite(b)).sum()),
                             "only other solved": int((~np.isfinite(a) & np.isfinite(b)).sum()),
                             "reference lower": int((d > 0).sum()), "ties": int((d == 0).sum()),
                             "other lower": int((d < 0).sum()), "n (non-zero)": ranks.n,
                             "R+": ranks.r_plus, "R-": ranks.r_minus,
                             "Hodges-Lehmann": ranks.hodges_lehmann * scale if question == "both solved" else np.nan,
                             "W": w, "p": p, "_ranks": ranks})
            tested = sum(np.isfinite(r["p"]) for r in part)
            for r, q in zip(part, holm([r["p"] for r in part])):
                r["p (Holm)"] = float(q)
                r["comparisons"] = tested
                r["min p (Holm)"] = min(1.0, tested * min_two_sided_p(r["_ranks"].n)) if np.isfinite(q) else np.nan
                r["verdict"] = _verdict(ref, metric, question, r.pop("_ranks"), q, r["only other solved"],
                                        r["only reference solved"])
            rows += part
    return pd.DataFrame(rows, columns=WILCOXON_COLUMNS)


def _power_note(rows: list[dict]) -> str:
    """When no comparison of the family can reach ALPHA after Holm: say so, with the floor and why."""
    floors = [r["min p (Holm)"] for r in rows if np.isfinite(r["min p (Holm)"])]
    if not floors or min(floors) < ALPHA:
        return ""
    n = max(r["n (non-zero)"] for r in rows)
    return (f"with at most {n} non-tied problems and {max(r['comparisons'] for r in rows)} Holm-corrected comparisons no p-value can fall below "
            f"{min(floors):.3g} (alpha {ALPHA:g}), so \"not significant\" here says nothing either way")


def wilcoxon_sentences(table: pd.DataFrame, ref: str, metric: str = "length") -> list[str]:
    """One sentence per question on ``metric``: against whom the reference is significantly better or worse, the
    direction from the signed-rank sums, and the test's power floor when no comparison can reach significance."""
    better, worse = WILCOXON_METRICS[metric]
    out = []
    for question, what in QUESTIONS.items():
        rows = table[(table["metric"] == metric) & (table["question"] == question)].to_dict("records")
        if not rows:
            continue
        tested = [r for r in rows if np.isfinite(r["p (Holm)"])]
        sig = [r for r in tested if r["p (Holm)"] < ALPHA and r["R+"] != r["R-"]]
        name = lambda r: f"{r['against']} (Holm p = {r['p (Holm)']:.2g}, R+ = {r['R+']:g}, R- = {r['R-']:g})"  # noqa: E731
        low = [name(r) for r in sig if r["R+"] > r["R-"]]
        high = [name(r) for r in sig if r["R+"] < r["R-"]]
        same = [r["against"] + (f" ({r['n (non-zero)']} non-tied problems: no Holm p below {r['min p (Holm)']:.3g})"
                                 if r["min p (Holm)"] >= ALPHA else "") for r in tested if r not in sig]
        untested = [r["against"] for r in rows if r not in tested]
        parts = ([f"significantly {better} than {', '.join(low)}"] if low else []) + \
                ([f"significantly {worse} than {', '.join(high)}"] if high else []) + \
                ([f"not significantly different from {', '.join(same)}"] if same else []) + \
                ([f"not tested against {', '.join(untested)} (no problem to pair)"] if untested else [])
        power = _power_note(tested)
        if power:
            parts.append(power)
        label = "both solved" if question == "both solved" else "failures penalised"
        out.append(f"Paired by problem (Wilcoxon signed-rank, Holm; {label}: {metric} {what}): {ref} is "
                   + "; ".join(parts) + ".")
    return out


def wilcoxon_sentence(table: pd.DataFrame, ref: str) -> str:
    """The length sentences of both questions, one after the other."""
    return " ".join(wilcoxon_sentences(table, ref, "length"))
