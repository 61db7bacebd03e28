"""Verdicts you can quote: directions from signed ranks, two questions apart, power floors, ties, one gap definition."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from planbench.report import suite_stats
from tests.test_suite_stats import _runs

NAN = np.nan


def _exact_but_failing(n: int = 120, failed: int = 54) -> pd.DataFrame:
    """A planner exact where it succeeds but failing on ``failed`` of ``n`` problems against one always 2 cells longer."""
    opt = np.arange(20.0, 20.0 + n)
    exact = opt.copy()
    exact[np.arange(n) % n < failed] = NAN  # the first 45 %
    return pd.DataFrame({"exact": exact, "long": opt + 2.0}, index=[f"p{i}" for i in range(n)])


def test_failure_penalised_and_both_solved_verdicts_answer_two_questions():
    t = suite_stats.wilcoxon_table(_runs(_exact_but_failing()), "exact")
    length = t[t["metric"] == "length"].set_index("question")
    pen, both = length.loc["failures penalised"], length.loc["both solved"]
    # Counts favour "exact" (66 problems lower against 54), the signed ranks do not: the 54 failures are the largest.
    assert (pen["reference lower"], pen["other lower"]) == (66, 54)
    assert (pen["R+"], pen["R-"]) == (66 * 33.5, 54 * 93.5)
    assert pen["p (Holm)"] < 0.05 and pen["p"] == pytest.approx(stats.wilcoxon(np.r_[np.full(66, 2.0), np.full(54, -5.0)]).pvalue)
    assert pen["verdict"].startswith("exact: longer (R+ = 2211, R- = 5049) over all problems")
    assert "(54 unsolved by exact), significant" in pen["verdict"]
    assert (both["problems"], both["R+"], both["R-"], both["Hodges-Lehmann"]) == (66, 2211.0, 0.0, 2.0)
    assert both["p (Holm)"] < 0.05 and both["verdict"].startswith("exact: shorter (R+ = 2211, R- = 0) on the problems both")
    text = suite_stats.wilcoxon_sentence(t, "exact")
    assert "both solved: length on the problems both solved): exact is significantly shorter than long" in text
    assert "failures penalised: length over all problems" in text and "exact is significantly longer than long" in text


def test_direction_comes_from_rank_sums_not_win_counts():
    # ref lower on 6 problems by 0.1, higher on 4 by 5: more wins, but the signed ranks say it is longer.
    base = np.arange(10.0, 20.0)
    d = np.r_[np.full(6, 0.1), np.full(4, -5.0)]
    row = suite_stats.wilcoxon_table(_runs(pd.DataFrame({"ref": base, "o": base + d})), "ref") \
        .set_index(["metric", "question"]).loc[("length", "both solved")]
    assert (row["reference lower"], row["other lower"]) == (6, 4)
    assert (row["R+"], row["R-"]) == (21.0, 34.0)  # ranks 1-6 against 7-10
    assert row["verdict"].startswith("ref: longer (R+ = 21, R- = 34)")
    walsh = [(d[i] + d[j]) / 2 for i in range(10) for j in range(i, 10)]
    assert row["Hodges-Lehmann"] == pytest.approx(np.median(walsh))


def test_power_floor_is_stated_when_no_test_can_reach_alpha():
    # 6 problems, 7 comparisons: the exact test's smallest two-sided p is 2/2^6, times 7 after Holm = 0.219.
    base = np.arange(10.0, 16.0)
    lengths = pd.DataFrame({"ref": base, **{f"o{k}": base + 1.0 + 0.1 * k for k in range(7)}})
    t = suite_stats.wilcoxon_table(_runs(lengths), "ref")
    rows = t[(t["metric"] == "length") & (t["question"] == "both solved")]
    assert rows["min p (Holm)"].tolist() == pytest.approx([7 * 2 / 64] * 7)
    assert (rows["p (Holm)"] >= 0.2).all()
    text = suite_stats.wilcoxon_sentence(t, "ref")
    assert "with at most 6 non-tied problems and 7 Holm-corrected comparisons no p-value can fall below 0.219" in text
    # With 12 problems the floor (7 * 2 / 4096) is below alpha: no note.
    base = np.arange(10.0, 22.0)
    more = pd.DataFrame({"ref": base, **{f"o{k}": base + 1.0 + 0.1 * k for k in range(7)}})
    assert "no p-value can fall below" not in suite_stats.wilcoxon_sentence(suite_stats.wilcoxon_table(_runs(more), "ref"), "ref")
