"""A verdict per matched entry and metric: improved, regressed or no significant change, Holm-corrected.

Two Holm families, each across metrics and planners: the path metrics (length, gap, success, turns, expanded nodes:
what the planner computes, the same on any machine) and the machine metrics (CPU time, memory: what the machine
measures, noisy on a loaded CI runner), so a noisy clock does not take the power of the path checks. A test with
nothing informative (every difference zero, no problem whose success changed) cannot reject: it is "no change" with
p = 1 and not counted in its family (Tarone 1990), so identical results never dilute a real change.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from planbench.compare.matching import METRICS, Matching, Pair
from planbench.compare.stats import PairedShift, SuccessChange, paired_shift, success_change

MOVED = 5  # problems listed each way per metric
ROUND = 9  # decimals of a difference: two paths of one length summed in another order differ by 1e-15


@dataclass
class MetricResult:
    """One entry's comparison on one metric, with its corrected p and verdict."""

    experiment: str
    label: str  # "L" or "A -> B" when the labels differ
    metric: str
    n: int  # paired problems
    base_median: float
    new_median: float
    test: PairedShift | SuccessChange
    informative: int
    p_holm: float = math.nan
    verdict: str = "no significant change"
    underpowered: bool = False  # even all problems moving one way could not reach alpha after Holm
    worse: list[tuple[str, float]] = field(default_factory=list)  # (problem id, change), largest first
    better: list[tuple[str, float]] = field(default_factory=list)

    @property
    def p(self) -> float:
        return self.test.p

    @property
    def significant(self) -> bool:
        return self.verdict in ("improved", "regressed")

    @property
    def shift(self) -> float:
        """New - base: the Hodges-Lehmann shift, or for success the change in the mean success rate."""
        t = self.test
        return t.new_rate - t.base_rate if isinstance(t, SuccessChange) else t.shift


def _problem_ids(probs: pd.DataFrame) -> list[str]:
    return [f"{r.problem} [{r.corner} start={r.start_x},{r.start_y} goal={r.goal_x},{r.goal_y}]"
            for r in probs.itertuples()]


def _moved(ids: list[str], d: np.ndarray, lower_is_better: bool) -> tuple[list, list]:
    """The MOVED largest changes each way: (worse, better), each as (problem id, new - base)."""
    up = [(ids[i], float(d[i])) for i in np.argsort(-d, kind="stable") if d[i] > 0][:MOVED]  # ties in problem order
    down = [(ids[i], float(d[i])) for i in np.argsort(d, kind="stable") if d[i] < 0][:MOVED]
    return (up, down) if lower_is_better else (down, up)


def metric_result(pair: Pair, metric: str, confidence: float) -> MetricResult | None:
    """The test of one metric on one matched entry pair (None when no problem has both values)."""
    p = pair.problems
    b, a = p[f"base_{metric}"].to_numpy(dtype=float), p[f"new_{metric}"].to_numpy(dtype=float)
    keep = np.isfinite(a) & np.isfinite(b)
    if not keep.any():
        return None
    label = pair.base_label if pair.base_label == pair.new_label else f"{pair.base_label} -> {pair.new_label}"
    d = np.round(a[keep] - b[keep], ROUND)  # equal changes rank as ties, not by floating-point noise
    ids = [i for i, k in zip(_problem_ids(p), keep) if k]
    m = METRICS[metric]
    if metric == "success":
        test: PairedShift | SuccessChange = success_change(b[keep], a[keep])
        informative = test.up + test.down
    else:
        test = paired_shift(d, confidence)
        informative = test.nonzero
    worse, better = _moved(ids, d, m.lower_is_better)
    return MetricResult(pair.experiment, label, metric, int(keep.sum()), float(np.median(b[keep])),
                        float(np.median(a[keep])), test, informative, worse=worse, better=better)


def smallest_p(r: MetricResult) -> float:
    """The smallest p its test could give with its informative problems all moving one way."""
    from planbench.compare.stats import mcnemar_midp
    from planbench.report.suite_stats import min_two_sided_p

    return mcnemar_midp(r.informative, 0) if r.metric == "success" else min_two_sided_p(r.informative)


def holm_within(results: list[MetricResult], alpha: float) -> None:
    """Holm's step-down correction over the informative tests of each family; sets p_holm and the verdicts."""
    from planbench.report.stats import holm

    for family in {METRICS[r.metric].family for r in results}:
        part = [r for r in results if METRICS[r.metric].family == family]
        adj = holm([r.p if r.informative else math.nan for r in part])
        m = sum(1 for r in part if r.informative)
        for r, q in zip(part, adj):
            r.p_holm = float(q) if r.informative else 1.0
            r.underpowered = bool(r.informative) and m * smallest_p(r) >= alpha
            direction = r.test.direction
            if r.p_holm < alpha and direction != 0:
                higher_better = not METRICS[r.metric].lower_is_better
                r.verdict = "improved" if (direction > 0) == higher_better else "regressed"
            else:
                r.verdict = "no significant change"


def compare_matching(matching: Matching, metrics: list[str], alpha: float = 0.05) -> list[MetricResult]:
    """Every matched entry pair on every metric, corrected and judged."""
    results = [r for pair in matching.pairs for m in metrics if (r := metric_result(pair, m, 1.0 - alpha)) is not None]
    holm_within(results, alpha)
    return results


def regressions(results: list[MetricResult]) -> list[MetricResult]:
    return [r for r in results if r.verdict == "regressed"]
