"""Kinematic planning: Reeds-Shepp/Dubins curves against OMPL, hybrid A*, rs-shortcut, OMPL in R2 and on RS."""
from __future__ import annotations

import math
import tomllib
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from planbench import GridMap, Path, PluginError, Problem, check_path, read_map
from planbench import metrics as M
from planbench.evaluate import smooth_and_measure
from planbench_kinematic.curves import curve, shortest_length, workspace
from tests.conftest import ROOT

R = 1.5
MAPS = {"Map-1": ("map1.txt", 29), "Map-2": ("map2.txt", 39), "Map-3": ("map3.txt", 49)}


def _problem(reg, name: str) -> Problem:
    file, g = MAPS[name]
    return Problem(read_map(ROOT / "maps" / file, reg.formats, "no-cut"), (0, 0), (g, g))


@pytest.mark.parametrize("reverse", [True, False])
def test_curve_lengths_equal_ompls_state_spaces(reverse):
    from ompl import base as ob

    space = ob.ReedsSheppStateSpace(R) if reverse else ob.DubinsStateSpace(R)
    a, b = space.allocState(), space.allocState()
    rng = np.random.default_rng(3)
    ws = workspace()
    for _ in range(400):
        s, g = rng.uniform(-6, 6, 3), rng.uniform(-6, 6, 3)
        s[2], g[2] = rng.uniform(-math.pi, math.pi, 2)
        a.setX(s[0]), a.setY(s[1]), a.setYaw(s[2]), b.setX(g[0]), b.setY(g[1]), b.setYaw(g[2])
        assert shortest_length(*s, *g, R, reverse, *ws) == pytest.approx(space.distance(a, b), abs=1e-6)


def test_sampled_curve_ends_on_the_goal_pose_at_the_radius():
    pts, length = curve((0.0, 0.0, 0.0), (0.0, 0.0, math.pi), R)  # turn around: needs a manoeuvre
    assert np.allclose(pts[-1, :2], 0.0, atol=1e-6) and abs(M.wrap_angle(pts[-1, 2] - math.pi)) < 1e-6
    p = Path(pts[:, :2] + 5, headings=pts[:, 2], min_turn_radius=R)
    assert M.min_turn_radius(p) >= R / 1.02 and p.length == pytest.approx(length, rel=1e-3)


@pytest.mark.parametrize("name", list(MAPS))
def test_hybrid_astar_solves_the_maps_without_corner_cutting(reg, name):
    prob = _problem(reg, name)
    res = reg.planner("hybrid-astar").configure({"turning_radius": R}).plan(prob)
    assert res.solved
    p = res.path
    assert p.headings is not None and p.min_turn_radius == R  # claims the referee checks
    v = check_path(p, prob)
    assert v, v.reason
    assert M.min_turn_radius(p) >= R / 1.02 and M.drivable(M.min_turn_radius(p), R)
    lengths = {"Map-1": 44.46, "Map-2": 60.61, "Map-3": 72.95}  # deterministic
    assert p.length == pytest.approx(lengths[name], abs=0.01)
    assert M.turns(p) < 30


def test_hybrid_astar_forward_only_never_reverses(reg):
    prob = _problem(reg, "Map-1")
    res = reg.planner("hybrid-astar").configure({"reverse": False}).plan(prob)
    assert res.solved and check_path(res.path, prob)
    seg = np.diff(res.path.points, axis=0)
    mid = res.path.headings[:-1] + M.wrap_angle(np.diff(res.path.headings)) / 2
    assert np.all(seg[:, 0] * np.cos(mid) + seg[:, 1] * np.sin(mid) > 0)


def test_hybrid_astar_reports_an_unreachable_goal():
    occ = np.zeros((6, 6), bool)
    occ[:, 3] = True
    prob = Problem(GridMap(occ), (0, 0), (5, 5))
    from planbench_kinematic import HybridAStar

    res = HybridAStar().plan(prob)
    assert res.status == "failed" and res.path is None


def test_nms_eaco_plus_rs_shortcut_is_drivable_on_map_1(reg):
    sm = reg.smoother("rs-shortcut").configure({"turning_radius": R})
    pl = reg.planner("nms-eaco").configure({"max_turn": "right-angle"})
    shares = {}
    for name in MAPS:
        prob = _problem(reg, name)
        good = 0
        for seed in range(10):
            out = smooth_and_measure(sm, pl.plan(prob, seed=seed).path, prob, reg.metrics)
            r = out["min_turn_radius"]
            good += bool(out["valid"] and M.drivable(r, R))
        shares[name] = good
    print("NMS-EACO + rs-shortcut drivable and valid, of 10 seeds:", shares)
    assert shares["Map-1"] >= 9
    assert shares["Map-2"] >= 5 and shares["Map-3"] >= 5  # measured 10 and 10


def test_rs_shortcut_dubins_drives_forward_and_astar_paths_become_drivable(reg):
    prob = _problem(reg, "Map-2")
    grid_path = reg.planner("astar")().plan(prob).path
    for space in ("reeds-shepp", "dubins"):
        sp = reg.smoother("rs-shortcut").configure({"space": space}).smooth(grid_path, prob)
        assert check_path(sp, prob) and M.drivable(M.min_turn_radius(sp), R)
        assert M.turns(sp) < M.turns(grid_path)
    seg = np.diff(sp.points, axis=0)
    mid = sp.headings[:-1] + M.wrap_angle(np.diff(sp.headings)) / 2
    assert np.all(seg[:, 0] * np.cos(mid) + seg[:, 1] * np.sin(mid) > 0)


def test_rs_shortcut_fails_honestly_where_no_curve_fits():
    # A one-cell corridor with a hairpin: no radius-3 curve turns around inside it.
    occ = np.ones((5, 7), bool)
    occ[1, 1:6] = False
    occ[3, 1:6] = False
    occ[2, 5] = False
    prob = Problem(GridMap(occ), (1, 1), (1, 3))
    cells = [(x, 1) for x in range(1, 6)] + [(5, 2)] + [(x, 3) for x in range(5, 0, -1)]
    sm_cls = __import__("planbench_kinematic").RsShortcut
    with pytest.raises(PluginError, match="no collision-free reeds-shepp curve of radius 3 continues"):
        sm_cls.configure({"turning_radius": 3.0}).smooth(Path.from_cells(cells), prob)
    out = smooth_and_measure(sm_cls.configure({"turning_radius": 3.0}), Path.from_cells(cells), prob, {})
    assert out["valid"] is False and "no collision-free" in out["reason"]


def test_ompl_reeds_shepp_path_keeps_its_radius_and_few_turns(reg):
    prob = _problem(reg, "Map-1")
    pl = reg.planner("ompl-rrtstar").configure({"turning_radius": R, "max_iterations": 3000, "time_limit": 60})
    with ThreadPoolExecutor(2) as pool:
        results = list(pool.map(lambda s: pl.plan(prob, seed=s), range(2)))
    for res in results:
        assert res.solved and check_path(res.path, prob)
        assert M.min_turn_radius(res.path) >= 1.47
        assert M.turns(res.path) <= 32  # measured 23-30 over seeds 0-3 (the old count: hundreds)


def test_ompl_rrtstar_in_r2_matches_thetastar_on_map_1(reg):
    prob = _problem(reg, "Map-1")
    theta = reg.planner("thetastar")().plan(prob).path.length
    pl = reg.planner("ompl-rrtstar").configure({"space": "r2", "max_iterations": 5000, "time_limit": 60})
    with ThreadPoolExecutor(2) as pool:
        results = list(pool.map(lambda s: pl.plan(prob, seed=s), range(8)))
    assert all(r.solved for r in results)
    for r in results:
        v = check_path(r.path, prob)
        assert v, v.reason
        assert r.path.headings is None and M.min_turn_radius(r.path) == 0.0  # polyline kinks: not drivable
    mean = float(np.mean([r.path.length for r in results]))
    print(f"RRT* (R2, 5000 iterations) mean length {mean:.3f}, Theta* {theta:.3f}")
    assert abs(mean - theta) / theta <= 0.05


def test_head_to_head_spec_has_three_experiments_with_equal_budgets(reg):
    from planbench.harness import load_spec

    spec = load_spec(ROOT / "reports" / "head-to-head.toml", reg)
    exps = {e.name: e for e in spec.experiments}
    assert set(exps) == {"geometric", "kinematic", "anytime"}
    for e in exps.values():
        assert e.budget is not None and e.budget > 0
        assert e.runs == 20
    doc = tomllib.loads((ROOT / "reports" / "head-to-head.toml").read_text())
    kin = next(e for e in doc["experiments"] if e["name"] == "kinematic")
    assert kin["turning_radius"] == 1.5
    assert {"hybrid-astar", "ompl-rrtstar", "ompl-bitstar"} <= {p["name"] for p in kin["planners"]}
    geo = next(e for e in doc["experiments"] if e["name"] == "geometric")
    assert all(p.get("params", {}).get("space") == "r2" for p in geo["planners"] if p["name"].startswith("ompl-"))


def test_a_store_from_before_the_kinematic_metrics_gains_their_columns(tmp_path):
    import sqlite3

    from planbench.harness.store import KINEMATIC_COLUMNS, SCHEMA, Store

    old = SCHEMA
    for col in KINEMATIC_COLUMNS:
        old = old.replace(f" {col} REAL,", "")
    path = tmp_path / "old.sqlite"
    db = sqlite3.connect(path)
    db.executescript(old)
    db.close()
    assert not {c[1] for c in sqlite3.connect(path).execute("PRAGMA table_info(runs)")} & set(KINEMATIC_COLUMNS)
    with Store(path):
        pass
    assert set(KINEMATIC_COLUMNS) <= {c[1] for c in sqlite3.connect(path).execute("PRAGMA table_info(runs)")}


def test_the_harness_rates_a_kinked_any_angle_path_undrivable(reg):
    from planbench import run_once

    prob = _problem(reg, "Map-1")
    out = run_once(reg.planner("thetastar")(), prob, reg.metrics)
    m = out.metrics
    assert out.valid and m["min_turn_radius"] == 0.0 and m["max_curvature"] == math.inf
    assert not M.drivable(m["min_turn_radius"], R)
    assert m["turns"] == M.turns(out.to_path()) and m["heading_change"] > 0
    assert m["aol"] == pytest.approx(m["heading_change"] / m["length"])
    kin = run_once(reg.planner("hybrid-astar")(), prob, reg.metrics)
    assert kin.valid and kin.metrics["min_turn_radius"] >= R / 1.02 and kin.metrics["max_curvature"] <= 1.02 / R
