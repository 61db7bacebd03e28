"""Problem identity in aggregates (a first part of issue 11): gaps per problem, a problems count, a chosen reference."""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from planbench import registry
from planbench.harness import SerialExecutor, aggregate_table, load_runs, load_spec, run_campaign
from planbench.report.build import _reference

ROOT = Path(__file__).resolve().parents[1]


def _scen_campaign(tmp_path: Path, extra: str = "") -> Path:
    for f in ("map3.map", "map3.scen"):
        shutil.copy(ROOT / "maps" / "movingai" / f, tmp_path / f)
    spec = tmp_path / "suite.toml"
    spec.write_text(f'[campaign]\nname = "suite"\n[[experiments]]\nname = "scen"\n{extra}'
                    '[[experiments.maps]]\nscen = "map3.scen"\nname = "map3"\n'
                    '[[experiments.planners]]\nname = "astar"\n[[experiments.planners]]\nname = "dijkstra"\n'
                    '[[experiments.planners]]\nname = "thetastar"\n')
    return spec


def test_many_problems_per_entry_are_normalised_per_problem(tmp_path):
    reg = registry()
    spec = load_spec(_scen_campaign(tmp_path), reg)
    run_campaign(spec, tmp_path / "s.sqlite", SerialExecutor(), reg, quiet=True)
    runs = load_runs(tmp_path / "s.sqlite")
    lines = len((tmp_path / "map3.scen").read_text().splitlines()) - 1
    agg = aggregate_table(runs).set_index("label")
    assert (agg["problems"] == lines).all() and (agg["runs"] == lines).all()
    assert agg["optimum"].isna().all()  # no single line's optimum stands for the entry
    assert abs(agg.loc["astar", "grid_gap_pct"]) < 1e-6 and abs(agg.loc["dijkstra", "grid_gap_pct"]) < 1e-6
    assert agg.loc["thetastar", "grid_gap_pct"] <= 1e-9  # any-angle paths are never longer than the grid optimum
    # The old pooled formula, (mean length - first line's optimum) / first line's optimum, was far from 0 here.
    pooled = 100 * (runs[runs["label"] == "astar"]["length"].mean() / runs["optimum"].iloc[0] - 1)
    assert abs(pooled) > 1.0


def test_reference_is_checked_and_defaults_to_the_first_planner(tmp_path, capsys):
    from planbench.cli import main

    bad = _scen_campaign(tmp_path, 'reference = "nobody"\n')
    assert main(["run", str(bad), "--serial", "--quiet"]) == 2
    assert "reference 'nobody' is not a planner label" in capsys.readouterr().err
    import pandas as pd

    runs = pd.DataFrame({"label": ["astar", "thetastar", "dijkstra"]})
    meta = {"planners": [{"name": "thetastar"}, {"name": "astar"}]}
    assert _reference(meta, runs) == "thetastar"
    assert _reference({**meta, "reference": "dijkstra"}, runs) == "dijkstra"
    assert _reference({}, runs) == "astar"


def test_suite_table_ranks_and_gaps_per_problem(tmp_path, capsys):
    import io

    import pandas as pd

    from planbench.cli import main
    from planbench.harness.results import suite_table

    reg = registry()
    spec = load_spec(_scen_campaign(tmp_path), reg)
    run_campaign(spec, tmp_path / "s.sqlite", SerialExecutor(), reg, quiet=True)
    lines = len((tmp_path / "map3.scen").read_text().splitlines()) - 1
    t = suite_table(load_runs(tmp_path / "s.sqlite")).set_index("label")
    assert (t["problems"] == lines).all() and (t["success_rate"] == 1.0).all()
    assert abs(t.loc["astar", "grid_mean_gap_pct"]) < 1e-6 and abs(t.loc["dijkstra", "grid_median_gap_pct"]) < 1e-6
    assert t.loc["thetastar", "grid_mean_gap_pct"] <= 1e-9
    assert t["mean_rank"].sum() == pytest.approx(6.0)  # ranks 1..3 per problem, ties averaged
    assert t.loc["astar", "mean_rank"] == pytest.approx(t.loc["dijkstra", "mean_rank"])  # equal lengths tie
    assert main(["results", str(tmp_path / "s.sqlite"), "--suite", "--csv"]) == 0
    csv = pd.read_csv(io.StringIO(capsys.readouterr().out))
    assert list(csv.columns[:12]) == ["experiment", "label", "problems", "runs", "success_rate", "problems_solved",
                                     "mean_gap_pct", "median_gap_pct", "common_problems", "common_gap_pct", "mean_rank",
                                     "median_time_s"]
    assert main(["results", str(tmp_path / "s.sqlite")]) == 0
    assert "problems" in capsys.readouterr().out.splitlines()[0]


def test_friedman_and_critical_difference_across_problems(tmp_path):
    import numpy as np
    import pandas as pd
    from scipy import stats

    from planbench.report import build_report
    from planbench.report.suite_stats import friedman, length_matrix

    spec_path = _scen_campaign(tmp_path)
    spec_path.write_text(spec_path.read_text() + '[[experiments.planners]]\nname = "aco"\nparams = { iterations = 3, ants = 5 }\n')
    reg = registry()
    spec = load_spec(spec_path, reg)
    run_campaign(spec, tmp_path / "s.sqlite", SerialExecutor(), reg, quiet=True)
    runs = load_runs(tmp_path / "s.sqlite")
    m = length_matrix(runs)
    assert m.shape == (12, 4) and list(m.columns) == ["astar", "dijkstra", "thetastar", "aco"]
    res = friedman(m)
    finite = m.replace(np.inf, 10 * np.nanmax(m.replace(np.inf, np.nan).to_numpy()) + 1)
    ref = stats.friedmanchisquare(*[finite[c] for c in finite.columns])
    assert res.statistic == pytest.approx(ref.statistic) and res.p_value == pytest.approx(ref.pvalue)
    assert res.mean_ranks.sum() == pytest.approx(10.0) and res.mean_ranks.idxmin() == "thetastar"
    assert res.mean_ranks["aco"] == res.mean_ranks.max()  # a few ants for 3 iterations: the longest on every problem
    out = build_report(tmp_path / "s.sqlite", tmp_path / "rep")
    assert (out / "figures" / "scen-critical-difference.png").stat().st_size > 5000
    suite = pd.read_csv(out / "tables" / "scen-suite.csv")
    assert list(suite["algorithm"]) == ["astar", "dijkstra", "thetastar", "aco"] and (suite["problems"] == 12).all()
    text = (out / "report.md").read_text()
    assert "Friedman test finds the planners differ" in text and "thetastar has the best mean rank" in text
