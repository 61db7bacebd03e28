"""Fair baselines (issue 12): Eq. 6 isolation, a working nf-aco, and deadlock accounting with numbers."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from scipy.stats import mannwhitneyu

from planbench import Problem, read_map
from tests.conftest import shared_map


@pytest.fixture(scope="module")
def base40(reg) -> Problem:
    grid = read_map(shared_map("iqaco/map_base_40.txt"), reg.formats, diagonal="cut")
    return Problem(grid, (0, 0), (39, 39))


def cells(reg, problem, name, seed, **params):
    r = reg.planner(name).configure(params).plan(problem, seed=seed)
    return None if r.path is None else r.path.cells.tolist()


@pytest.mark.parametrize("name", ["aco", "aco2", "aco3", "aco4", "nf-aco"])
def test_u_mode_does_not_touch_planners_without_the_astar_heuristic(reg, base40, name):
    for seed in (1, 2, 3):
        base = cells(reg, base40, name, seed, iterations=15)
        assert cells(reg, base40, name, seed, iterations=15, u_mode="factor") == base
        assert cells(reg, base40, name, seed, iterations=15, u_mode="exponent", epsilon_mode="rising") == base


def test_u_mode_changes_nms_eaco_and_aco1(reg, base40):
    for name in ("nms-eaco", "aco1"):
        differs = [cells(reg, base40, name, s, iterations=15) != cells(reg, base40, name, s, iterations=15, u_mode="factor")
                   for s in (1, 2, 3)]
        assert any(differs), name


def lengths(reg, problem, **params) -> np.ndarray:
    pl = reg.planner("nf-aco").configure(params)
    out = []
    for seed in range(30):
        r = pl.plan(problem, seed=seed)
        out.append(r.path.length if r.path is not None else np.inf)
    return np.array(out)


def test_nf_aco_extended_ants_beat_nf_aco_without_them(reg, base40):
    with_ext = lengths(reg, base40)
    without = lengths(reg, base40, extended_fraction=0.0)
    assert np.isfinite(with_ext).all()
    p = mannwhitneyu(with_ext, without, alternative="less").pvalue
    assert p < 0.05, (with_ext.mean(), without.mean(), p)
    assert with_ext.mean() < without.mean() - 5  # measured 78.3 against 88.5


def test_nf_aco_negative_feedback_acts(reg, base40):
    on = lengths(reg, base40, extended_fraction=0.0)
    off = lengths(reg, base40, extended_fraction=0.0, sigma=0.0)
    assert on.mean() < off.mean() - 2  # measured 88.5 against 94.1


def test_extended_ants_back_out_of_dead_ends(reg):
    # A pocket below the start: an extended ant that walks into it must back out, not deadlock.
    from planbench import GridMap

    occ = np.zeros((5, 7), bool)
    occ[1, 0:6] = True  # a wall with one gap at x = 6
    p = Problem(GridMap(occ), (0, 0), (0, 4))
    r = reg.planner("nf-aco").configure({"extended_fraction": 0.5, "extended_from": 0.0, "extended_start": "start",
                                         "iterations": 5, "ants": 10}).plan(p, seed=0)
    dead = r.info["deadlocks_per_iteration"]
    assert r.info["ants_launched"] == 50
    assert r.info["deadlock_rate"] == pytest.approx(sum(dead) / 50)
    assert r.path is not None


def test_deadlock_rate_in_plan_json():
    m = shared_map("iqaco/map_base_40.txt")
    r = subprocess.run([sys.executable, "-m", "planbench.cli", "plan", str(m), "--start", "0,0", "--goal", "39,39", "--planner",
                        "mmas", "--corner", "cut", "--json", "--param", "iterations=10"], capture_output=True, text=True)
    out = json.loads(r.stdout)
    rate = out["metrics"]["deadlock_rate"]
    assert 0.0 <= rate <= 1.0 and rate > 0.5  # MMAS at its TSP defaults loses most of its ants


def test_deadlock_rate_in_results_and_report(tmp_path):
    import csv

    spec = tmp_path / "d.toml"
    spec.write_text(f"""
[campaign]
name = "dead"
runs = 3

[[maps]]
file = "{shared_map('iqaco/map_base_20.txt')}"
name = "base20"
corner = "cut"
start = [0, 0]
goal = [19, 19]

[[planners]]
name = "mmas"
label = "MMAS"
params = {{ iterations = 5 }}

[[planners]]
name = "astar"
label = "A*"
runs = 1
""")
    store = tmp_path / "d.sqlite"
    run = lambda *a: subprocess.run([sys.executable, "-m", "planbench.cli", *map(str, a)], capture_output=True, text=True)
    assert run("run", spec, "--store", store, "--serial", "--quiet").returncode == 0
    r = run("results", store, "--csv")
    rows = {row["label"]: row for row in csv.DictReader(r.stdout.splitlines())}
    rate = float(rows["MMAS"]["deadlock_rate"])
    assert 0.0 < rate <= 1.0 and rows["A*"]["deadlock_rate"] == ""
    table = run("results", store)
    assert "deadlocks" in table.stdout.splitlines()[0]
    assert run("report", store, "-o", tmp_path / "rep").returncode == 0
    metrics = list(csv.DictReader((tmp_path / "rep" / "tables" / "dead-base20-metrics.csv").open()))
    got = {m["algorithm"]: m["deadlock rate"] for m in metrics}
    assert float(got["MMAS"]) == pytest.approx(rate, rel=1e-4) and got["A*"] == ""


def test_presets_keep_source_defaults(reg):
    mm = reg.planner("mmas")
    assert (mm.Params().beta, mm.Params().rho, mm.Params().preset) == (2.0, 0.02, "source")
    grid = mm.configure({"preset": "grid"}).params
    assert (grid.beta, grid.rho, grid.alpha) == (7.0, 0.2, 1.0)
    assert mm.configure({"preset": "grid", "beta": 5.0}).params.beta == 5.0  # explicit values stay
    acs = reg.planner("acs")
    assert (acs.Params().beta, acs.Params().rho) == (2.0, 0.1)
    assert (acs.configure({"preset": "grid"}).params.beta, acs.configure({"preset": "grid"}).params.rho) == (5.0, 0.3)


def test_mmas_grid_preset_beats_its_tsp_defaults(reg, base40):
    def run(**params):
        pl = reg.planner("mmas").configure(params)
        rs = [pl.plan(base40, seed=s) for s in range(10)]
        return np.mean([r.path.length for r in rs]), np.mean([r.info["deadlock_rate"] for r in rs])

    src_len, src_dead = run()
    grid_len, grid_dead = run(preset="grid")
    assert grid_len < 0.6 * src_len and grid_dead < src_dead  # measured 62.5 against 138.8 (30 seeds)


def test_tuned_lead_sentences():
    import pandas as pd

    from planbench.report.tables import tuned_leads

    agg = pd.DataFrame({"map": ["A", "A", "B", "B", "C", "C"], "label": ["N", "X"] * 3, "optimum": [10.0] * 6,
                        "mean_length": [10.0, 10.0, 11.0, 12.0, 13.0, 12.5]})
    a, b, c = tuned_leads(agg, "N", "30 trials")
    assert "shares the lead in mean length with X (10.00; optimum 10.00)" in a and "(30 trials)" in a
    assert "still leads in mean length (11.00 against the best other, X, 12.00)" in b
    assert "does not lead in mean length: X is shorter (12.50 against 13.00)" in c
    several = agg.assign(problems=12, gap_to_optimum=[3.0, 1.0, 0.5, 2.0, 1.0, 1.0])
    a, b, c = tuned_leads(several, "N")
    assert "does not lead in mean gap %: X is lower (1.00 against 3.00)" in a
    assert "N still leads in mean gap % (0.50 against the best other, X, 2.00)" in b
    assert "shares the lead in mean gap % with X (1.00 over 12 problems)" in c


def test_paper_spec_applies_reports_tuned_to_its_tuned_experiment(reg):
    import pathlib

    from planbench.harness import load_spec
    from planbench.tune import read_tuned

    reports = pathlib.Path(__file__).resolve().parents[1] / "reports"
    spec = load_spec(reports / "paper.toml", reg)
    ex = {e.name: e for e in spec.experiments}
    tuned = read_tuned(reports / "tuned.toml")
    for pe in ex["tuned"].planners:
        assert pe.params == tuned[pe.label].params and tuned[pe.label].trials == 30  # the same budget for all
        assert reg.planner(pe.name).configure(pe.params).params.iterations == 50
    assert {pe.name for pe in ex["tuned"].planners} == {pe.name for pe in ex["comparison"].planners}
    assert all(reg.planner(pe.name).configure(pe.params).params.iterations == 50 for pe in ex["comparison"].planners)
    assert {t.training_spec for t in tuned.values()} == {"paper-train"}
