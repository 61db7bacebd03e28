"""The referee rejects what a planner must not get away with, and says why."""
from __future__ import annotations

import math

import numpy as np
import pytest

from planbench import GridMap, Path, Problem, check_path


def _corner_map(rule: str) -> Problem:
    # Obstacles at (1,0) and (0,1) touch at the grid point (1,1): a zero-width gap.
    occ = np.zeros((3, 3), bool)
    occ[0, 1] = True
    occ[1, 0] = True
    return Problem(GridMap(occ, diagonal=rule), (0, 0), (2, 2))


def test_grid_path_through_obstacle_corner_rejected_under_no_cut():
    p = _corner_map("no-cut")
    v = check_path(Path.from_cells([(0, 0), (1, 1), (2, 2)]), p)
    assert not v.valid and "corner" in v.reason


def test_same_grid_path_accepted_under_cut():
    p = _corner_map("cut")
    assert check_path(Path.from_cells([(0, 0), (1, 1), (2, 2)]), p).valid


def test_continuous_squeeze_through_zero_width_gap():
    # A continuous segment from the start centre through the touching corners.
    pts = np.array([[0.5, 0.5], [2.5, 2.5]])
    assert not check_path(Path(pts), _corner_map("no-cut")).valid
    assert check_path(Path(pts), _corner_map("cut")).valid
    # Slightly off the diagonal it enters an obstacle's interior under either rule.
    off = np.array([[0.5, 0.5], [1.0 + 1e-6, 0.999], [2.5, 2.5]])
    assert not check_path(Path(off), _corner_map("cut")).valid


def test_teleport_rejected():
    p = Problem(GridMap(np.zeros((5, 5), bool)), (0, 0), (4, 4))
    v = check_path(Path.from_cells([(0, 0), (2, 2), (3, 3), (4, 4)]), p)
    assert not v.valid and "neighbouring" in v.reason


def test_wrong_endpoints_rejected():
    p = Problem(GridMap(np.zeros((5, 5), bool)), (0, 0), (4, 4))
    v = check_path(Path.from_cells([(0, 0), (1, 1), (2, 2), (3, 3)]), p)
    assert not v.valid and "goal" in v.reason
    v = check_path(Path.from_cells([(1, 0), (2, 1), (3, 2), (4, 3), (4, 4)]), p)
    assert not v.valid and "start" in v.reason


def test_segment_through_obstacle_rejected_and_reason_names_it():
    occ = np.zeros((5, 5), bool)
    occ[2, 2] = True
    p = Problem(GridMap(occ), (0, 0), (4, 4))
    v = check_path(Path(np.array([[0.5, 0.5], [4.5, 4.5]])), p)
    assert not v.valid and "segment 0" in v.reason
    # Around the obstacle, a continuous polyline is fine.
    assert check_path(Path(np.array([[0.5, 0.5], [4.5, 0.5], [4.5, 4.5]])), p).valid


def test_grazing_a_cell_edge_is_touching():
    occ = np.zeros((4, 4), bool)
    occ[1, 1] = True  # square [1,2]x[1,2]
    p_no = Problem(GridMap(occ), (0, 0), (3, 0))
    p_cut = Problem(GridMap(occ, diagonal="cut"), (0, 0), (3, 0))
    # Runs along y = 1, the obstacle's top edge.
    pts = np.array([[0.5, 0.5], [0.5, 1.0], [3.5, 1.0], [3.5, 0.5]])
    assert not check_path(Path(pts), p_no).valid
    assert check_path(Path(pts), p_cut).valid


def test_map_edge_counts_as_obstacle():
    p = Problem(GridMap(np.zeros((3, 3), bool)), (0, 0), (2, 0))
    assert not check_path(Path(np.array([[0.5, 0.5], [1.5, -0.2], [2.5, 0.5]])), p).valid


def test_heading_and_turning_radius_claims():
    p = Problem(GridMap(np.zeros((20, 20), bool)), (2, 10), (12, 10), start_heading=0.0)
    xs = np.linspace(2.5, 12.5, 50)
    straight = Path(np.column_stack([xs, np.full(50, 10.5)]), headings=np.zeros(50), min_turn_radius=1.5)
    assert check_path(straight, p).valid
    # A heading that disagrees with the start heading the problem asks for.
    wrong = Path(straight.points, headings=np.full(50, 0.3), min_turn_radius=1.5)
    assert not check_path(wrong, p).valid
    # A circular arc of radius 1.0 when the planner claims 1.5.
    th = np.linspace(-math.pi / 2, math.pi / 2, 60)
    arc = np.column_stack([5.5 + np.cos(th), 10.5 + np.sin(th)])  # (5.5, 9.5) to (5.5, 11.5)
    p2 = Problem(GridMap(np.zeros((20, 20), bool)), (5, 9), (5, 11))
    v = check_path(Path(arc, headings=th + math.pi / 2, min_turn_radius=1.5), p2)
    assert not v.valid and "radius" in v.reason
    assert check_path(Path(arc, headings=th + math.pi / 2, min_turn_radius=0.9), p2).valid
