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
