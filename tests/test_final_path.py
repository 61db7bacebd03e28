"""One final path everywhere (issue 27): the smoothed path where a smoother ran and passed the referee, else the
planner's; its time planner + smoother; a failed smoothing a failed final path; the raw path in planner_* columns."""
from __future__ import annotations

import io
import math

import numpy as np
import pandas as pd
import pytest

from planbench import registry
from planbench.cli import main
from planbench.harness import SerialExecutor, aggregate_table, load_runs, load_spec, run_campaign
from planbench.harness.results import common_problems, final_view, suite_table, time_clock
from planbench.metrics import gap_pct
from planbench.report import suite_stats, tables

NAN = math.nan
ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]
SCEN = ROOT / "maps" / "movingai" / "map3.scen"


def _runs(**cols) -> pd.DataFrame:
    """A tiny frame of stored runs: one problem unless the columns say otherwise."""
    n = len(next(iter(cols.values())))
    base = {"experiment": ["e"] * n, "map": ["m"] * n, "grid": ["m"] * n, "corner": ["no-cut"] * n, "start_x": [0] * n,
            "start_y": [0] * n, "goal_x": [5] * n, "goal_y": [5] * n, "problem": ["m"] * n, "planner": ["astar"] * n,
            "smoother": [None] * n, "smoothed_valid": [NAN] * n, "smoothed_length": [NAN] * n,
            "smoothed_time_s": [NAN] * n, "turns": [1.0] * n, "smoothed_turns": [NAN] * n, "history": [None] * n,
            "history_time": [None] * n, "info": [None] * n, "convergence_generation": [1.0] * n, "optimum": [10.0] * n,
            "path": ["[[0, 0], [5, 5]]"] * n, "smoothed_path": [None] * n, "key": [f"k{i}" for i in range(n)],
            "seed": list(range(n)), "status": ["solved"] * n}
    base.update(cols)
    return pd.DataFrame(base)


def test_final_view_takes_the_smoothed_path_and_adds_the_smoothers_time():
    runs = _runs(label=["A*", "A* + s", "A* + s", "A* + s"], valid=[True, True, True, False],
                 length=[10.0, 10.0, 10.0, NAN], time_s=[0.001, 0.001, 0.001, 0.002],
                 smoother=[None, "bspline", "bspline", "bspline"], smoothed_valid=[NAN, 1, 0, NAN],
                 smoothed_length=[NAN, 9.5, 9.0, NAN], smoothed_time_s=[NAN, 0.019, NAN, NAN],
                 continuous_optimum=[9.0] * 4)
    f = final_view(runs)
    assert f["length"].tolist()[:2] == [10.0, 9.5]
    assert f["planner_length"].tolist()[:3] == [10.0, 10.0, 10.0]
    # a failed smoothing is a failed final path; a failed planner run is failed, smoothing never ran
    assert f["valid"].tolist() == [True, True, False, False]
    assert f["planner_valid"].tolist() == [True, True, True, False]
    assert f["time_s"].tolist() == pytest.approx([0.001, 0.020, 0.001, 0.002])
    assert f["planner_time_ms"].tolist() == pytest.approx([1.0, 1.0, 1.0, 2.0])
    assert f["gap_pct"].iloc[1] == pytest.approx(100 * (9.5 / 9 - 1))
    assert f["grid_gap_pct"].iloc[1] == pytest.approx(-5.0)
    assert math.isnan(f["gap_pct"].iloc[2])
    assert final_view(f) is f  # idempotent: every reader may call it
    assert time_clock(runs) == ("time_s", "wall")  # no CPU columns: wall, said


def test_medians_and_success_over_the_same_runs():
    """maze-41's NMS-EACO: median time over valid runs only (23.50 ms of 15) differed from all runs' (13.80 of 60)."""
    runs = _runs(label=["S"] * 4, valid=[True, True, False, False], length=[10.0, 10.0, NAN, NAN],
                 time_s=[0.010, 0.010, 0.002, 0.002], smoother=["bspline"] * 4, smoothed_valid=[1, 1, NAN, NAN],
                 smoothed_length=[9.0, 9.0, NAN, NAN], smoothed_time_s=[0.010, 0.010, NAN, NAN])
    agg = aggregate_table(runs).iloc[0]
    assert agg["success_rate"] == 0.5
    # all four runs: 20, 20, 2, 2 ms -> median 11 ms (valid ones alone would say 20)
    assert agg["median_time_s"] == pytest.approx(0.011)
    assert agg["planner_median_time_s"] == pytest.approx(0.006)
    assert agg["mean_length"] == 9.0 and agg["planner_mean_length"] == 10.0


def test_cpu_time_is_planner_plus_smoother_and_drives_the_time_matrix():
    runs = _runs(label=["A", "B"], valid=[True, True], length=[10.0, 10.0], time_s=[0.5, 0.1],
                 smoother=[None, "bspline"], smoothed_valid=[NAN, 1], smoothed_length=[NAN, 10.0],
                 smoothed_time_s=[NAN, 0.1], cpu_s=[0.05, 0.1], smooth_cpu_s=[NAN, 0.2])
    f = final_view(runs)
    assert f["cpu_s"].tolist() == pytest.approx([0.05, 0.3])
    assert time_clock(runs) == ("cpu_s", "CPU")
    m = suite_stats.time_matrix(runs)
    assert m.iloc[0].tolist() == pytest.approx([0.05, 0.3])  # CPU, not wall (0.5, 0.2)


def test_common_problems_and_gap_on_them():
    """NMS-EACO's 5.69 % over 70 solved problems ranked ahead of planners that solved more: compare on common ones."""
    rows = []
    for p, (a, b) in enumerate([(10.0, 11.0), (10.0, NAN), (10.0, 10.5)]):
        for label, L in (("A", a), ("B", b)):
            rows.append({"label": label, "start_x": p, "problem": f"p{p}", "length": L, "valid": not math.isnan(L)})
    df = pd.DataFrame(rows)
    runs = _runs(label=df["label"].tolist(), start_x=df["start_x"].tolist(), problem=df["problem"].tolist(),
                 length=df["length"].tolist(), valid=df["valid"].tolist(), time_s=[0.001] * 6,
                 continuous_optimum=[10.0] * 6)
    assert len(common_problems(runs)) == 2
    t = suite_table(runs).set_index("label")
    assert t.loc["A", "problems_solved"] == 3 and t.loc["B", "problems_solved"] == 2
    assert t.loc["A", "common_problems"] == 2 and t.loc["A", "common_gap_pct"] == pytest.approx(0.0)
    assert t.loc["B", "common_gap_pct"] == pytest.approx(7.5)
    assert t.loc["B", "mean_gap_pct"] == pytest.approx(7.5)


def test_tables_read_the_same_final_path():
    """A* + B-spline 42.42 in the medians table and 44.53 in the metrics table: one path for both now."""
    runs = _runs(label=["A* + s"] * 2, valid=[True, True], length=[44.53, 44.53], time_s=[0.001, 0.001],
                 smoother=["bspline"] * 2, smoothed_valid=[1, 1], smoothed_length=[42.42, 42.42],
                 smoothed_time_s=[0.02, 0.02])
    f = final_view(runs)
    med = tables.medians(f)
    agg = aggregate_table(runs)
    assert med["length median"].iloc[0] == pytest.approx(42.42) == agg["mean_length"].iloc[0]
    assert tables.final_paths(runs)["final_length"].tolist() == [42.42, 42.42]


def _campaign(tmp_path, planners: str, name: str) -> pd.DataFrame:
    spec = tmp_path / f"{name}.toml"
    spec.write_text(f'[campaign]\nname = "{name}"\nruns = 1\n[[experiments]]\nname = "scen"\n[[experiments.maps]]\n'
                    f'scen = "{SCEN}"\nname = "map3-scen"\n' + planners)
    reg = registry()
    run_campaign(load_spec(spec, reg), tmp_path / f"{name}.sqlite", SerialExecutor(), reg, quiet=True)
    return load_runs(tmp_path / f"{name}.sqlite")


def _csv(capsys, *args) -> pd.DataFrame:
    capsys.readouterr()
    assert main(["results", *args, "--csv"]) == 0
    return pd.read_csv(io.StringIO(capsys.readouterr().out))


ASTAR = '[[experiments.planners]]\nname = "astar"\nlabel = "A*"\n'
BSPLINE = '[[experiments.planners]]\nname = "astar"\nlabel = "A* + B-spline"\nsmoother = "bspline"\n'


def test_must_show_suite_time_is_planner_plus_smoother_and_gap_below_astar(tmp_path, capsys):
    """The issue's first must-show: 12 problems of map3.scen, A* and A* + B-spline; in `results --suite --csv` the
    smoothed entry's median time is planner + smoother (not the planner's 0.15 ms) and its gap below A*'s."""
    runs = _campaign(tmp_path, ASTAR + BSPLINE, "ab")
    assert runs["problem"].nunique() == 12
    f = final_view(runs)
    sm = f[f["label"] == "A* + B-spline"]
    assert sm["smoother_time_s"].gt(0).all()
    t = _csv(capsys, str(tmp_path / "ab.sqlite"), "--suite").set_index("label")
    expect = (sm["planner_time_s"] + sm["smoother_time_s"]).median() * 1e3
    assert t.loc["A* + B-spline", "median_time_ms"] == pytest.approx(expect, rel=1e-5)
    assert t.loc["A* + B-spline", "median_time_ms"] > t.loc["A* + B-spline", "planner_median_time_ms"]
    assert t.loc["A* + B-spline", "grid_mean_gap_pct"] < t.loc["A*", "grid_mean_gap_pct"]
    assert abs(t.loc["A*", "grid_mean_gap_pct"]) < 1e-9  # A* is the grid optimum
    if f["continuous_optimum"].notna().any():  # once the continuous optimum is recorded (issue 27, engineer i27a)
        assert t.loc["A* + B-spline", "mean_gap_pct"] < t.loc["A*", "mean_gap_pct"]
    agg = _csv(capsys, str(tmp_path / "ab.sqlite")).set_index("label")
    assert agg.loc["A* + B-spline", "median_time_ms"] == pytest.approx(expect, rel=1e-5)


@pytest.mark.slow
def test_must_show_every_gap_but_the_grid_gap_is_non_negative(tmp_path, capsys):
    """The issue's second must-show: A*, Theta*, A* + B-spline and RRT* (R2, 2000 iterations) on map3.scen. Every gap
    column except grid_* is >= 0 and Theta*'s below 10 %. The non-negativity needs the continuous optimum (engineer
    i27a's `continuous_optimum` column): until it is recorded those columns are NaN and only Theta*'s grid gap
    (<= 0: any-angle beats the grid) is checked."""
    rrt = ('[[experiments.planners]]\nname = "ompl-rrtstar"\nlabel = "RRT* (R2)"\n'
           'params = { space = "r2", max_iterations = 2000, time_limit = 30.0 }\n')
    theta = '[[experiments.planners]]\nname = "thetastar"\nlabel = "Theta*"\n'
    runs = _campaign(tmp_path, ASTAR + theta + BSPLINE + rrt, "four")
    store = str(tmp_path / "four.sqlite")
    recorded = final_view(runs)["continuous_optimum"].notna().any()
    for table in (_csv(capsys, store), _csv(capsys, store, "--suite")):
        gaps = [c for c in table.columns if "gap" in c and not c.startswith("grid_")]
        assert gaps
        if recorded:
            for c in gaps:
                assert (table[c].dropna() >= -1e-9).all(), c
            theta_gap = table.set_index("label").loc["Theta*", "gap_to_optimum" if "gap_to_optimum" in table else
                                                                 "mean_gap_pct"]
            assert theta_gap < 10.0
        grid = "grid_gap_pct" if "grid_gap_pct" in table else "grid_mean_gap_pct"
        assert table.set_index("label").loc["Theta*", grid] <= 1e-9


def test_gap_pct_is_one_formula():
    assert gap_pct(11.0, 10.0) == pytest.approx(10.0)
    assert math.isnan(gap_pct(11.0, NAN)) and math.isnan(gap_pct(11.0, 0.0))
    assert np.allclose(gap_pct(np.array([10.0, 12.0]), np.array([10.0, 10.0])), [0.0, 20.0])
