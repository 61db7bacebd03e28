"""Smoothers: the C2 B-spline's curvature near a corner, collision safety on random maps, and its edge over Eq. 15."""
from __future__ import annotations

import math

import numpy as np
import pytest

from planbench import GridMap, Path, Problem, check_path, read_map
from planbench.metrics import max_curvature
from planbench_smooth.bspline import clamped_bspline, curve_path

MAPS = __import__("pathlib").Path(__file__).resolve().parents[1] / "maps"


@pytest.mark.parametrize("L", [2.0, 10.0])
def test_corner_curvature_matches_the_closed_form(L):
    # Three control points make a quadratic Bezier; at its middle the curvature is 2 sin(45)/(L cos^2(45)) = sqrt(2)/L.
    pts, span, heads = clamped_bspline(np.array([[0.0, 0.0], [L, 0.0], [L, L]]), 801, with_headings=True)
    assert np.allclose(pts[0], [0, 0]) and np.allclose(pts[-1], [L, L])
    # As a curve claiming its tangent headings (the referee checks them), not as a polyline with kinks.
    curve = curve_path(pts + 0.5, heads)
    assert check_path(curve, Problem(GridMap(np.zeros((int(L) + 3, int(L) + 3), bool)), (0, 0), (int(L), int(L))))
    assert max_curvature(curve) == pytest.approx(math.sqrt(2) / L, rel=1e-3)
    assert max_curvature(Path(pts)) == math.inf
    # With more legs the curve is cubic, C2, and still starts and ends on the path.
    ctrl = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 3.0], [6.0, 3.0], [6.0, 6.0]])
    pts, span = clamped_bspline(ctrl, 50)
    assert np.allclose(pts[[0, -1]], ctrl[[0, -1]]) and span.max() == len(ctrl) - 4


def test_bspline_paths_pass_the_referee_on_random_maps(reg):
    smoother = reg.smoother("bspline")()
    astar = reg.planner("astar")()
    rng = np.random.default_rng(11)
    done = 0
    for _ in range(25):
        occ = rng.random((24, 24)) < 0.3
        occ[0, 0] = occ[-1, -1] = False
        for rule in ("no-cut", "cut"):
            problem = Problem(GridMap(occ, diagonal=rule), (0, 0), (23, 23))
            r = astar.plan(problem)
            if not r.solved:
                continue
            sp = smoother.smooth(r.path, problem)
            verdict = check_path(sp, problem)
            assert verdict.valid, verdict.reason
            assert sp.length <= r.path.length + 1e-9
            done += 1
    assert done >= 20


def test_bspline_is_gentler_than_the_papers_bezier(reg):
    bez, bsp = reg.smoother("bezier")(), reg.smoother("bspline")()
    astar = reg.planner("astar")()
    for name, goal in (("map1", 29), ("map2", 39), ("map3", 49)):
        grid = read_map(MAPS / f"{name}.txt", reg.formats, "no-cut")
        problem = Problem(grid, (0, 0), (goal, goal))
        path = astar.plan(problem).path
        a, b = bez.smooth(path, problem), bsp.smooth(path, problem)
        assert check_path(a, problem).valid and check_path(b, problem).valid
        assert max_curvature(b) < max_curvature(a) / 1.3  # Eq. 15's pieces meet at kinks; the B-spline has none


@pytest.mark.parametrize("map_name", ["map1.txt", "map2.txt", "map3.txt"])
def test_every_smoother_keeps_a_disc_robots_radius(map_name):
    """The head-to-head's disc robot (radius 0.1): every smoother's output of A* and Theta* paths keeps the radius.
    The smoothers used to check their curves for a point only, so 9 of these 18 smoothed paths were rejected
    (Theta* + B-spline on Map-1 and Map-3 scored 0 % success)."""
    from planbench import fits, registry

    reg = registry()
    grid = read_map(MAPS / map_name)
    problem = Problem(grid, (0, 0), (grid.width - 1, grid.height - 1), robot_radius=0.1)
    for planner in ("astar", "thetastar"):
        path = reg.planner(planner).configure({}).plan(problem).path
        assert check_path(path, problem)
        for smoother in ("bspline", "bezier", "shortcut"):
            out = reg.smoother(smoother).configure({}).smooth(path, problem)
            verdict = check_path(out, problem)
            assert verdict, f"{planner} + {smoother}: {verdict.reason}"
            assert fits(out.points, problem)
            assert out.length <= path.length + 1e-9  # smoothing shortens (or keeps) the path


def test_fits_is_the_referees_clearance_rule():
    """`fits` judges a polyline as the referee judges a path: a segment passing 0.05 cells from an obstacle suits a
    point and a robot of radius 0.04, not one of radius 0.1; a segment through an obstacle suits none."""
    from planbench import fits

    grid = GridMap(np.array([[0, 0, 0], [0, 1, 0], [0, 0, 0]], bool))
    near = np.array([[0.5, 0.95], [2.5, 0.95]])  # along the obstacle's top edge (y = 1), 0.05 above it
    through = np.array([[0.5, 0.5], [2.5, 2.5]])
    for r, want in ((0.0, True), (0.04, True), (0.1, False)):
        problem = Problem(grid, (0, 0), (2, 2), robot_radius=r)
        assert fits(near, problem) is want
        assert not fits(through, problem)
    # the same answer as the referee on a whole path along the segment
    problem = Problem(grid, (0, 0), (2, 0), robot_radius=0.1)
    path = Path(np.vstack([[0.5, 0.5], near, [2.5, 0.5]]))
    assert fits(path.points, problem) == bool(check_path(path, problem)) == False


def test_clear_segments_is_fits_per_stretch_in_one_pass():
    """Per-segment clearance in one pass gives, for every stretch of consecutive segments, exactly the referee's
    answer for that stretch alone (same samples, same tolerance): 300 random stretches of random polylines on Map-2
    for radii 0.05-0.45, near misses included; the B-spline's colliding spans are what `fits` says span by span."""
    from planbench import clear_segments, fits
    from planbench.referee import _keeps_radius, _samples
    from planbench_smooth.bspline import BsplineSmoother

    grid = read_map(MAPS / "map2.txt", diagonal="cut")
    rng = np.random.default_rng(3)
    free = np.argwhere(~grid.occupied)[:, ::-1] + 0.5
    agree = 0
    for r in (0.05, 0.2, 0.45):
        problem = Problem(grid, (0, 0), (39, 39), robot_radius=r)
        for _ in range(100):
            poly = free[rng.choice(len(free), 6)] + rng.uniform(-0.5, 0.5, (6, 2))
            ok = clear_segments(poly, problem)
            assert ok.shape == (5,)
            i, j = sorted(rng.choice(6, 2, replace=False))
            assert bool(ok[i:j].all()) == _keeps_radius(_samples(poly[i : j + 1]), problem)
            agree += bool(ok[i:j].all())
        # the spline's spans, both ways
        path = __import__("planbench").registry().planner("thetastar").configure({}).plan(problem).path
        if path is None:
            continue
        pts, span = clamped_bspline(path.points, 24)
        one_pass = BsplineSmoother._colliding_spans(pts, span, problem)
        starts = np.flatnonzero(np.r_[True, span[1:] != span[:-1]])
        ends = np.r_[starts[1:], len(span)]
        by_span = [int(span[a]) for a, b in zip(starts, ends) if not fits(pts[max(a - 1, 0) : b], problem)]
        assert one_pass == by_span
    assert 0 < agree < 300  # both answers occur
