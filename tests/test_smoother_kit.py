"""Smoothers get the planner's kit (issue 28): `new-plugin --kind smoother`, check_smoother, the toy's smoother."""
from __future__ import annotations

import json
import math
import random
import subprocess
import sys
import time

import numpy as np
import pytest

import planbench as pb
from planbench.testing import check_smoother, smoother_checks, smoother_inputs
from tests.conftest import pip_install, toy_env

SMOOTHER_CHECKS = ["interface", "unknown-parameter-refused", "endpoints-kept", "refereed-for-the-robot", "deterministic",
                   "budget-kept"]
STAIRS = "00000\n00000\n00000\n"


def _cli(*args, env=None, cwd=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "planbench.cli", *map(str, args)], capture_output=True, text=True,
                          env=env, cwd=cwd, timeout=timeout)


@pytest.fixture(scope="module")
def smoother_dist(tmp_path_factory):
    """`planbench new-plugin kit-smooth --kind smoother`, built and installed unchanged by pip into its own folder."""
    d = tmp_path_factory.mktemp("newsmoother")
    r = _cli("new-plugin", "kit-smooth", "--kind", "smoother", "-o", d / "src")
    assert r.returncode == 0, r.stderr
    return d / "src", pip_install(d / "src", d / "site")


def test_scaffolded_smoother_installs_lists_and_passes_its_checks(smoother_dist, tmp_path):
    src, env = smoother_dist
    files = sorted(str(p.relative_to(src)) for p in src.rglob("*") if p.is_file() and "egg-info" not in str(p)
                   and "build" not in p.parts and "__pycache__" not in p.parts)
    assert files == ["README.md", "planbench_kit_smooth/__init__.py", "pyproject.toml", "tests/test_smoother.py"]
    assert "class KitSmoothSmoother(pb.Smoother):" in (src / "planbench_kit_smooth/__init__.py").read_text()
    r = _cli("plugins", "kit-smooth", env=env)
    assert r.returncode == 0 and r.stdout.startswith("kit-smooth (smoother, from planbench-kit-smooth)"), r.stdout
    assert "lookahead (int) = 0" in r.stdout
    # its own tests, check_smoother included, pass against the installed copy
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(src / "tests")],
                       capture_output=True, text=True, env=env, cwd=tmp_path)
    assert r.returncode == 0 and "3 passed" in r.stdout, r.stdout + r.stderr
    # and it smooths a planner's path in `plan`: A*'s 4 + sqrt(2) staircase becomes the straight sqrt(17)
    (tmp_path / "m.txt").write_text("00000\n00000\n")
    r = _cli("plan", tmp_path / "m.txt", "--start", "0,0", "--goal", "4,1", "--planner", "astar", "--smoother", "kit-smooth",
             "--json", env=env)
    out = json.loads(r.stdout)
    assert r.returncode == 0 and out["smoothed"]["valid"] is True
    assert out["length"] == pytest.approx(3 + math.sqrt(2)) and out["smoothed"]["length"] == pytest.approx(math.sqrt(17))


def test_new_plugin_smoother_refuses_an_installed_smoothers_name(tmp_path, capsys):
    from planbench.cli import main

    assert main(["new-plugin", "bezier", "--kind", "smoother", "-o", str(tmp_path / "b")]) == 2
    assert "a smoother named 'bezier' is already installed" in capsys.readouterr().err
    assert not (tmp_path / "b").exists()


@pytest.mark.parametrize("name", ["bezier", "bspline", "shortcut", "rs-shortcut"])
def test_built_in_smoothers_pass(reg, name):
    report = check_smoother(reg.smoothers[name])
    assert report.passed == SMOOTHER_CHECKS


def test_check_inputs_include_disc_robots():
    inputs = smoother_inputs()
    assert len(inputs) == 5 and sorted(p.robot_radius for p, _ in inputs) == [0, 0, 0, 0.3, 0.7]
    field = next(path for p, path in inputs if p.name == "check-field")
    assert field.length == pytest.approx(7 + 2 * math.sqrt(2))


class _Base(pb.Smoother):
    name = "base"

    def smooth(self, path, problem):
        return pb.Path(path.points.copy())


class MovesTheGoal(_Base):
    def smooth(self, path, problem):
        pts = path.points.copy()
        pts[-1] += 0.25
        return pb.Path(pts)


class PointShortcut(_Base):
    """Line of sight for a point: collision-free, but blind to the robot's radius."""

    def smooth(self, path, problem):
        pts, keep, i = path.points, [0], 0
        while i < len(pts) - 1:
            j = len(pts) - 1
            while j > i + 1 and not problem.map.segment_free(pts[i], pts[j]):
                j -= 1
            keep.append(j)
            i = j
        return pb.Path(pts[keep])


class Jitters(_Base):
    """Nudges inner points by the global generator."""

    def smooth(self, path, problem):
        pts = path.points.copy()
        pts[1:-1] += np.random.uniform(-1e-3, 1e-3, pts[1:-1].shape) * random.random()
        return pb.Path(pts)


class ReturnsNone(_Base):
    def smooth(self, path, problem):
        return None


class EditsItsInput(_Base):
    def smooth(self, path, problem):
        path.points[1:-1] = path.points[1:-1].round(0)
        return pb.Path(path.points)


class Spins(_Base):
    def smooth(self, path, problem):
        t0 = time.process_time()
        while time.process_time() - t0 < 0.3:
            pass
        return super().smooth(path, problem)


@pytest.mark.parametrize("cls, check, needle", [
    (MovesTheGoal, "endpoints-kept", "keep the first and last points"),
    (PointShortcut, "refereed-for-the-robot", "for a robot of radius 0.7: the robot (radius 0.7) does not fit"),
    (Jitters, "deterministic", "the same input gave two different smoothed paths"),
    (ReturnsNone, "endpoints-kept", "returned NoneType, not a planbench.Path"),
    (EditsItsInput, "endpoints-kept", "changed its input path's points"),
])
def test_check_smoother_refuses_each_fault_saying_what_to_fix(cls, check, needle):
    report = check_smoother(cls, raise_on_failure=False)
    assert check in report.failures and needle in report.failures[check], report.summary()
    assert report.summary().startswith("smoother 'base':")
    if cls is PointShortcut:  # a point robot's paths are fine: only the disc problems refuse it
        assert list(report.failures) == ["refereed-for-the-robot"] and "planbench.fits" in report.failures[check]


def test_check_smoother_budget_in_cpu_seconds():
    check = dict(smoother_checks(Spins, budget=0.05, budget_slack=0.05))["budget-kept"]
    with pytest.raises(pb.PlannerCheckError, match=r"spent 0\.[3-9]\d CPU s .* more than the budget 0.05 s plus 0.05 s"):
        check([])
    dict(smoother_checks(_Base, budget=0.05, budget_slack=0.05))["budget-kept"]([])


def test_toy_smoother_installed_smooths_and_passes(toy_site, tmp_path):
    env = toy_env(toy_site)
    r = subprocess.run([sys.executable, "-c", "from planbench.testing import check_smoother; import planbench as pb; "
                        "print(check_smoother(pb.registry().smoother('toy-chaikin')).passed)"],
                       capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300)
    assert r.returncode == 0 and r.stdout.strip() == str(SMOOTHER_CHECKS), r.stdout + r.stderr
    (tmp_path / "m.txt").write_text(STAIRS)
    r = _cli("plan", tmp_path / "m.txt", "--start", "0,0", "--goal", "4,2", "--planner", "toy-bfs", "--smoother",
             "toy-chaikin", "--json", env=env)
    out = json.loads(r.stdout)
    assert r.returncode == 0 and out["smoothed"]["valid"] is True and out["smoothed"]["length"] < out["length"]
