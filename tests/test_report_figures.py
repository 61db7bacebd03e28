"""Figures that show their data (issue 27): no 1e300 sentinel on an axis, +inf for "no path yet" in one rule for the
report and the explorer, a share-solved panel, iteration axes per family, and each figure's data as CSV beside it."""
from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from planbench.report import figures
from planbench.report.curves import band, padded, quantiles_with_inf, step_values
from planbench.report.figures import FigureStyle

NAN = math.nan


def _hist(label: str, histories: list[list[float]], clocked: bool = False, scale: float = 1.0) -> pd.DataFrame:
    rows = []
    for i, h in enumerate(histories):
        n = len(h)
        rows.append(pd.DataFrame({"key": f"{label}{i}", "experiment": "e", "map": "m", "label": label, "seed": i,
                                  "iteration": np.arange(1, n + 1), "best": h,
                                  "time_s": scale * np.arange(1, n + 1) / n * (1 + i)}))
    return pd.concat(rows, ignore_index=True)


def _capture(monkeypatch) -> dict:
    drawn: dict = {}
    monkeypatch.setattr(figures, "_save", lambda fig, out, style: drawn.setdefault("fig", fig) and [out])
    return drawn


def test_quantiles_treat_no_solution_as_inf_never_a_sentinel():
    v = np.array([[np.inf, 10.0], [np.inf, 12.0], [5.0, np.inf], [7.0, np.inf]])
    q = quantiles_with_inf(v)
    # column 0: sorted 5, 7, inf, inf: q25 = 5 + .75 * 2 = 6.5, median between 7 and inf: inf, q75 inf
    assert q[0, 0] == pytest.approx(6.5) and q[1, 0] == np.inf and q[2, 0] == np.inf
    # column 1: 10, 12, inf, inf: the same shape; never 2.5e299 (np.quantile of a 1e300 stand-in)
    assert np.quantile(np.minimum(v, 1e300), 0.5, axis=0)[1] > 1e299  # the old rule's number
    assert q[1, 1] == np.inf
    assert np.allclose(quantiles_with_inf(np.array([[1.0], [2.0], [3.0]]))[:, 0], np.quantile([1, 2, 3], [.25, .5, .75]))


def test_median_over_runs_never_rises_when_late_runs_solve():
    """The explorer's RRT* median rose 440 -> 505 because runs without a solution dropped out of the median."""
    early = [400.0, 400.0, 400.0, 400.0]
    late = [NAN, NAN, 600.0, 600.0]
    b = band(np.arange(1, 5), padded([np.array(early), np.array(late), np.array(late)]))
    m = b.median
    assert np.isnan(m[:2]).all()  # 2 of 3 runs unsolved: the median is inf, not drawn
    assert m[2] == m[3] == 600.0
    assert b.solved.tolist() == pytest.approx([1 / 3, 1 / 3, 1.0, 1.0])
    finite = m[np.isfinite(m)]
    assert (np.diff(finite) <= 0).all()  # non-increasing where drawn


def test_explorer_curve_uses_the_same_rule():
    from planbench.explore.figures import _step_median

    curves = [(np.array([1.0, 2.0]), np.array([440.0, 440.0])), (np.array([3.0]), np.array([505.0])),
              (np.array([4.0]), np.array([505.0]))]
    ts, med, solved = _step_median(curves)
    assert ts.tolist() == [1.0, 2.0, 3.0, 4.0]
    # before 4 s two of three runs have no path: inf, not drawn; then 505 (the old nanmedian said 440, then 472.5)
    assert np.isnan(med[:2]).all() and med[2] == 505.0 and med[3] == 505.0
    assert solved.tolist() == pytest.approx([1 / 3, 1 / 3, 2 / 3, 1.0])
    np.testing.assert_allclose(step_values(curves, ts)[0], [440.0, 440.0, 440.0, 440.0])


def _axis_within(ax, lo: float, hi: float) -> None:
    """The y axis spans the finite data, with matplotlib's margins (5 % each side) at most."""
    y0, y1 = ax.get_ylim()
    pad = 0.06 * max(hi - lo, abs(hi) * 1e-3, 1e-9)
    assert lo - pad <= y0 <= lo + 1e-9 and hi - 1e-9 <= y1 <= hi + pad, (y0, y1, lo, hi)


def test_convergence_time_axes_lie_within_the_finite_data_and_data_is_written(tmp_path, monkeypatch):
    hist = pd.concat([_hist("RRT*", [[NAN, NAN, 50.0, 44.0], [NAN, 60.0, 55.0, 45.0], [NAN, NAN, NAN, 48.0]],
                            scale=0.1),
                      _hist("ACO", [[52.0, 47.0, 46.0], [53.0, 46.0, 46.0]], scale=0.01)], ignore_index=True)
    drawn = _capture(monkeypatch)
    figures.convergence_time(hist, "t", tmp_path / "ct", FigureStyle())
    data = pd.read_csv(tmp_path / "ct.csv")
    assert {"label", "seconds", "q25", "median", "q75", "share solved"} <= set(data.columns)
    values = data[["q25", "median", "q75"]].to_numpy(dtype=float)
    finite = values[np.isfinite(values)]
    assert finite.max() < 100  # no sentinel in the data
    ax, share = drawn["fig"].axes[:2]
    _axis_within(ax, float(finite.min()), float(finite.max()))
    assert share.get_ylim() == pytest.approx((-0.02, 1.02))
    rrt = data[data["label"] == "RRT*"]
    assert rrt["share solved"].iloc[-1] == 1.0 and rrt["share solved"].iloc[0] == 0.0


def test_convergence_draws_every_family_on_its_own_iteration_axis(tmp_path, monkeypatch):
    """OMPL's 8000 iterations are not 50 ACO generations: one column of panels per family, none dropped."""
    hist = pd.concat([_hist("ACO", [[52.0, 47.0, 46.0], [53.0, 46.0, 46.0]]),
                      _hist("RRT*", [[NAN] * 500 + [60.0] * 1500, [NAN] * 800 + [58.0] * 1200])], ignore_index=True)
    drawn = _capture(monkeypatch)
    figures.convergence(hist, "t", tmp_path / "c", FigureStyle(), families={"ACO": "planbench_aco", "RRT*": "anytime"})
    fig = drawn["fig"]
    assert len(fig.axes) == 4  # two families x (curve, share solved)
    aco, rrt = fig.axes[0], fig.axes[1]
    assert aco.get_xlim()[1] < 10 and rrt.get_xlim()[1] > 1000
    data = pd.read_csv(tmp_path / "c.csv")
    assert set(data["family"]) == {"planbench_aco", "anytime"}
    for ax, label in ((aco, "ACO"), (rrt, "RRT*")):
        v = data.loc[data["label"] == label, ["q25", "median", "q75"]].to_numpy(dtype=float)
        _axis_within(ax, float(np.nanmin(v)), float(np.nanmax(v)))


def test_best_paths_data_is_written(tmp_path, monkeypatch):
    from planbench.core.gridmap import GridMap

    grid = GridMap(np.zeros((4, 4), dtype=bool))
    runs = pd.DataFrame({"label": ["A", "A"], "valid": [True, True], "length": [3.0, 4.0],
                         "path": [json.dumps([[0, 0], [3, 0]]), json.dumps([[0, 0], [0, 3], [3, 3]])],
                         "start_x": [0, 0], "start_y": [0, 0], "goal_x": [3, 3], "goal_y": [0, 0]})
    _capture(monkeypatch)
    figures.best_paths(runs, grid, "t", tmp_path / "p", style=FigureStyle())
    data = pd.read_csv(tmp_path / "p.csv")
    assert data["length"].tolist() == [3.0] and json.loads(data["points"].iloc[0]) == [[0, 0], [3, 0]]


def test_bucket_and_profile_axes_lie_within_their_data(tmp_path, monkeypatch):
    from planbench.report import buckets, profiles

    table = pd.DataFrame({"metric": ["gap_pct"] * 3 + ["time_s"] * 3, "bucket": [2, 5, 7] * 2, "label": "X",
                          "problems": 2, "median": [1.0, 3.0, 2.0, 0.01, 0.02, 0.03],
                          "q25": [0.5, 2.0, 1.5, 0.008, 0.015, 0.02], "q75": [1.5, 4.0, 2.5, 0.012, 0.03, 0.05]})
    drawn = _capture(monkeypatch)
    buckets.bucket_figure(table, "t", tmp_path / "b", FigureStyle())
    gap_ax = drawn["fig"].axes[0]
    _axis_within(gap_ax, 0.5, 4.0)
    assert pd.read_csv(tmp_path / "b.csv")["median"].tolist() == table["median"].tolist()
    drawn.clear()
    length = pd.DataFrame({"A": [10.0, 11.0, np.inf], "B": [10.5, 10.0, 12.0]})
    profiles.profile_figure(length, length / 100, "t", tmp_path / "p", FigureStyle())
    data = pd.read_csv(tmp_path / "p.csv")
    ax = drawn["fig"].axes[0]
    lo, hi = ax.get_xlim()
    assert lo == 1.0 and hi <= 1.1 * data["tau"].replace(np.inf, np.nan).max() + 1e-9
    assert ax.get_ylim() == pytest.approx((-0.02, 1.02)) and data["share"].between(0, 1).all()
