"""Metric definitions pinned with hand-computed numbers."""
from __future__ import annotations

import math

import numpy as np
import pytest

from planbench import GridMap, Path, Problem, aggregate, convergence_generation
from planbench import metrics as M


def test_turns_counts_heading_changes_only():
    p = Path.from_cells([(0, 0), (1, 0), (2, 0), (3, 1), (4, 2), (4, 3), (4, 4)])
    assert M.turns(p) == 2  # east -> south-east -> south
    assert M.turns(Path.from_cells([(0, 0), (1, 1), (2, 2)])) == 0
    # A repeated waypoint (zero-length segment) is not a turn.
    assert M.turns(Path(np.array([[0.5, 0.5], [1.5, 0.5], [1.5, 0.5], [2.5, 0.5]]))) == 0


def test_convergence_generation_first_reach_of_final_best():
    assert convergence_generation([np.nan, np.nan, 70.0, 65.0, 65.0, 65.0]) == 4
    assert convergence_generation([60.0] * 5) == 1
    assert math.isnan(convergence_generation([np.nan, np.nan]))
    # An iteration-best history that worsens again still counts the best so far.
    assert convergence_generation([70.0, 64.0, 66.0, 64.0]) == 2


def test_max_curvature_of_a_sampled_circle():
    t = np.linspace(0, math.pi, 200)
    pts = np.column_stack([5 + 2 * np.cos(t), 5 + 2 * np.sin(t)])
    # A verified curve (headings and a radius claimed): the arc's own curvature.
    p = Path(pts, headings=t + math.pi / 2, min_turn_radius=2.0)
    assert M.max_curvature(p) == pytest.approx(0.5, rel=1e-3)
    assert M.min_turn_radius(p) == pytest.approx(2.0, rel=1e-3)
    assert M.turns(p) == 1  # one turning stretch, not 198 samples
    assert M.heading_change(p) == pytest.approx(math.pi)
    assert M.angle_over_length(p) == pytest.approx(math.pi / p.length)
    # The same samples without claims are a polyline: every vertex is a kink of radius 0.
    assert M.max_curvature(Path(pts)) == math.inf and M.min_turn_radius(Path(pts)) == 0.0
    assert M.turns(Path(pts)) == 1  # vertices 0.03 apart merge into one stretch
    assert M.max_curvature(Path.from_cells([(0, 0), (1, 0), (2, 0)])) == 0.0
    assert M.min_turn_radius(Path.from_cells([(0, 0), (1, 0), (2, 0)])) is None


def test_one_45_degree_kink_is_radius_zero_and_never_drivable():
    p = Path(np.array([[0.5, 0.5], [5.5, 0.5], [9.5, 4.5]]))
    assert M.min_turn_radius(p) == 0.0 and M.max_curvature(p) == math.inf
    assert M.turns(p) == 1 and M.heading_change(p) == pytest.approx(math.pi / 4)
    for r in (1e-3, 0.5, 1.5, 10.0):
        assert not M.drivable(M.min_turn_radius(p), r)
    assert M.drivable(None, 1.5)  # straight
    assert M.drivable(1.48, 1.5) and not M.drivable(1.46, 1.5)  # 2 % slack


def test_grid_polyline_turns_stay_one_per_turning_vertex():
    # A zigzag of unit moves: every turning vertex is its own turn (the paper's turn times).
    p = Path.from_cells([(0, 0), (1, 0), (2, 1), (3, 1), (4, 2), (5, 2)])
    assert M.turns(p) == 4
    # Left then right on a verified curve: two stretches.
    t = np.linspace(0, 1, 21)
    a = np.column_stack([np.sin(t), 1 - np.cos(t)])
    end, h_end = a[-1], 1.0
    c = end + np.array([-math.sin(h_end), math.cos(h_end)])  # centre of the right turn (screen: y down)
    b = np.column_stack([c[0] + np.sin(h_end - t[1:]), c[1] - np.cos(h_end - t[1:])])
    pts = np.vstack([a, b]) + 5
    h = np.concatenate([t, h_end - t[1:]])
    assert M.turns(Path(pts, headings=h, min_turn_radius=1.0)) == 2


def test_min_clearance_exact():
    occ = np.zeros((5, 5), bool)
    occ[2, 2] = True
    prob = Problem(GridMap(occ), (0, 0), (4, 0))
    p = Path.from_cells([(0, 0), (1, 0), (2, 0), (3, 0), (4, 0)])
    assert M.min_clearance(p, prob) == pytest.approx(0.5)  # to the map's top edge
    p2 = Path(np.array([[0.5, 1.5], [4.5, 1.5]]))
    prob2 = Problem(GridMap(occ), (0, 1), (4, 1))
    assert M.min_clearance(p2, prob2) == pytest.approx(0.5)
    p3 = Path(np.array([[1.5, 1.5], [1.5, 1.5]]))
    prob3 = Problem(GridMap(occ), (1, 1), (1, 1))
    assert M.min_clearance(p3, prob3) == pytest.approx(math.sqrt(0.5))


def test_aggregate_sample_std_and_gap():
    a = aggregate([60.0, 62.0, 64.0], [10, 12, 14], [5.0, 7.0, 9.0], runs=4, optimum=58.0)
    assert a.best_length == 60.0 and a.mean_length == 62.0
    assert a.std_length == pytest.approx(2.0)  # ddof = 1
    assert a.mean_turns == 12 and a.mean_convergence_generation == 7
    assert a.success_rate == 0.75
    assert a.gap_to_optimum == pytest.approx(100 * 4 / 58)
    empty = aggregate([], [], [], runs=3)
    assert empty.success_rate == 0 and math.isnan(empty.mean_length)
