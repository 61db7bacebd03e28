"""The one gap formula (metrics.gap_pct) and the places that used to keep their own copy."""
import math

import numpy as np
import pandas as pd

from planbench.metrics import aggregate, gap_pct


def test_gap_pct_scalar_values():
    assert abs(gap_pct(11.0, 10.0) - 10.0) < 1e-12
    assert gap_pct(10.0, 10.0) == 0.0
    assert abs(gap_pct(9.0, 10.0) + 10.0) < 1e-12
    assert isinstance(gap_pct(3.0, 2.0), float)


def test_gap_pct_is_nan_when_either_is_missing_or_not_finite():
    for length, ref in [(None, 1.0), (1.0, None), (math.nan, 1.0), (1.0, math.nan), (math.inf, 1.0),
                        (1.0, math.inf), (1.0, 0.0), (1.0, -2.0)]:
        assert math.isnan(gap_pct(length, ref)), (length, ref)


def test_gap_pct_vectorised_matches_scalar():
    L = pd.Series([10.0, 12.0, np.nan, 5.0])
    ref = pd.Series([10.0, 10.0, 10.0, np.nan])
    got = gap_pct(L, ref)
    assert got.shape == (4,)
    assert got[0] == 0.0 and abs(got[1] - 20.0) < 1e-12 and np.isnan(got[2]) and np.isnan(got[3])
    assert [gap_pct(a, b) for a, b in zip(L, ref)][:2] == list(got[:2])


def test_aggregate_gap_uses_gap_pct():
    agg = aggregate([11.0, 13.0], [1, 1], [1.0, 1.0], runs=2, optimum=10.0)
    assert agg.gap_to_optimum == gap_pct(12.0, 10.0)
    assert math.isnan(aggregate([11.0], [1], [1.0], runs=1, optimum=None).gap_to_optimum)


def test_run_gaps_and_tune_objective_use_gap_pct():
    from planbench.harness.results import run_gaps
    from planbench.tune.study import objective

    runs = pd.DataFrame({"map": ["m"] * 3, "problem": ["p"] * 3, "valid": [True, False, True],
                         "length": [11.0, 9.0, 12.0], "optimum": [10.0] * 3})
    g = run_gaps(runs, "grid_gap_pct")  # the headline run_gaps is to the continuous optimum (absent here)
    assert abs(g.iloc[0] - 10.0) < 1e-12 and np.isnan(g.iloc[1]) and abs(g.iloc[2] - 20.0) < 1e-12
    assert abs(objective(runs, penalty=100.0) - (gap_pct(11.0, 10.0) + 100.0 + gap_pct(12.0, 10.0)) / 3) < 1e-12


def test_export_ompl_gap_property():
    from planbench.export_ompl import RUN_PROPERTIES

    fn = dict((name, f) for name, _, f in RUN_PROPERTIES)["gap to optimum"]
    row = pd.Series({"length": 11.0, "optimum": 10.0})
    assert abs(fn(row) - 10.0) < 1e-12
    assert fn(pd.Series({"length": float("nan"), "optimum": 10.0})) is None
