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
    p = Path(np.column_stack([5 + 2 * np.cos(t), 5 + 2 * np.sin(t)]))
    assert M.max_curvature(p) == pytest.approx(0.5, rel=1e-3)
    assert M.max_curvature(Path.from_cells([(0, 0), (1, 0), (2, 0)])) == 0.0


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
