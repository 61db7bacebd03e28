"""`planbench plugins` (one plugin, one kind, JSON) and `planbench new-plugin` (a distribution that installs and passes)."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tests.conftest import pip_install


def _cli(*args, env=None, cwd=None):
    return subprocess.run([sys.executable, "-m", "planbench.cli", *map(str, args)], capture_output=True, text=True,
                          env=env, cwd=cwd)


@pytest.fixture
def cli(capsys):
    """The CLI in this process (no interpreter start-up per call): returns (exit status, stdout, stderr)."""
    from types import SimpleNamespace

    from planbench.cli import main

    def run(*args):
        code = main([str(a) for a in args])
        out = capsys.readouterr()
        return SimpleNamespace(returncode=code, stdout=out.out, stderr=out.err)

    return run


def test_plugins_one_planner_only(cli):
    r = cli("plugins", "nms-eaco")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == "nms-eaco (planner, from planbench)"
    assert "  iterations (int) = 50" in lines and "  beta (float) = 1.5" in lines
    others = ("aco1", "acs", "astar", "ompl-rrtstar", "bezier", "movingai")
    assert not any(ln.split(" ")[0] in others for ln in lines)


def test_plugins_json_and_kind(reg, cli):
    r = cli("plugins", "nms-eaco", "--json")
    doc = json.loads(r.stdout)
    assert doc["name"] == "nms-eaco" and doc["kind"] == "planners"
    params = {p["name"]: p for p in doc["params"]}
    assert params["ants"]["default"] == 50 and params["ants"]["type"] == "int" and "Table 1" in params["ants"]["doc"]
    r = cli("plugins", "--kind", "formats", "--json")
    formats = json.loads(r.stdout)
    assert {f["name"] for f in formats} == set(reg.formats) and all(f["kind"] == "formats" for f in formats)
    full = json.loads(cli("plugins", "--json").stdout)
    assert len(full) == len(reg.planners) + len(reg.smoothers) + len(reg.formats) + len(reg.metrics)


def test_plugins_compact_list_is_aligned_and_one_line_each(reg, cli):
    r = cli("plugins", "--kind", "planners")
    rows = [ln for ln in r.stdout.splitlines() if ln.startswith("  ")]
    assert len(rows) == len(reg.planners)
    # the doc column starts at the same place for every name, long or short
    starts = {len(ln) - len(ln[2:].split(" ", 1)[1].lstrip()) for ln in rows}
    assert len(starts) == 1
    assert "smoothers:" not in r.stdout and "(int)" not in r.stdout


def test_plugins_unknown_name_is_one_line_exit_2(cli):
    r = cli("plugins", "no-such-planner")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "no plugin named 'no-such-planner'" in r.stderr
    r = cli("plugins", "bezier", "--kind", "planners")
    assert r.returncode == 2 and "no planners named 'bezier'" in r.stderr


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    """`planbench new-plugin` output, built and installed by pip into a folder of its own."""
    d = tmp_path_factory.mktemp("newplugin")
    r = _cli("new-plugin", "kit-demo", "-o", d / "src")
    assert r.returncode == 0, r.stderr
    return d / "src", pip_install(d / "src", d / "site")


def test_new_plugin_writes_a_distribution(generated):
    src, _ = generated
    files = sorted(str(p.relative_to(src)) for p in src.rglob("*") if p.is_file() and "egg-info" not in str(p)
                   and "build" not in p.parts and "__pycache__" not in p.parts)
    assert files == ["README.md", "planbench_kit_demo/__init__.py", "pyproject.toml", "tests/test_planner.py"]
    py = (src / "pyproject.toml").read_text()
    assert "[project.entry-points.planbench]" in py and 'planbench_kit_demo = "planbench_kit_demo"' in py
    pkg = (src / "planbench_kit_demo/__init__.py").read_text()
    assert "@dataclass(frozen=True)\nclass Params:" in pkg and "class KitDemoPlanner(pb.Planner):" in pkg
    assert "check_planner(KitDemoPlanner)" in (src / "tests/test_planner.py").read_text()


def test_new_plugin_installed_is_listed_and_its_test_passes(generated, tmp_path):
    src, env = generated
    r = _cli("plugins", "kit-demo", env=env)
    assert r.returncode == 0 and r.stdout.startswith("kit-demo (planner, from planbench-kit-demo)")
    assert "weight (float) = 1.0" in r.stdout
    r = _cli("plugins", env=env)
    assert "kit-demo" in r.stdout
    # its own test suite (check_planner included) passes against the installed copy
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(src / "tests")],
                       capture_output=True, text=True, env=env, cwd=tmp_path)
    assert r.returncode == 0 and "3 passed" in r.stdout, r.stdout + r.stderr
    f = tmp_path / "m.txt"
    f.write_text("0000\n0110\n0000\n")
    r = _cli("plan", f, "--start", "0,0", "--goal", "3,2", "--planner", "kit-demo", "--param", "weight=0.5", env=env)
    assert r.returncode == 2 and "weight must be a finite number >= 1" in r.stderr
    r = _cli("plan", f, "--start", "0,0", "--goal", "3,2", "--planner", "kit-demo", "--json", env=env)
    assert r.returncode == 0 and json.loads(r.stdout)["valid"] is True


def test_new_plugin_refuses_bad_names_and_used_folders(tmp_path, cli):
    r = cli("new-plugin", "My_Planner", "-o", tmp_path / "a")
    assert r.returncode == 2 and "lower-case words joined by '-'" in r.stderr
    r = cli("new-plugin", "nms-eaco", "-o", tmp_path / "b")
    assert r.returncode == 2 and "already installed" in r.stderr
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "mine.txt").write_text("keep")
    r = cli("new-plugin", "fresh-one", "-o", tmp_path / "c")
    assert r.returncode == 2 and "not an empty folder" in r.stderr
    assert [p.name for p in (tmp_path / "c").iterdir()] == ["mine.txt"]


@pytest.mark.slow
def test_new_plugin_pip_installs_into_this_environment(tmp_path):
    """The README's route: pip install into the environment that has planbench (uninstalled afterwards)."""
    r = _cli("new-plugin", "kit-venv", "-o", tmp_path / "src")
    assert r.returncode == 0, r.stderr
    pip = [sys.executable, "-m", "pip"]
    r = subprocess.run([*pip, "install", "--quiet", "--no-deps", "--no-build-isolation", str(tmp_path / "src")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    try:
        assert _cli("plugins", "kit-venv").returncode == 0
        r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(tmp_path / "src" / "tests")],
                           capture_output=True, text=True, cwd=tmp_path)
        assert r.returncode == 0, r.stdout
    finally:
        subprocess.run([*pip, "uninstall", "--yes", "--quiet", "planbench-kit-venv"], capture_output=True)
    assert "kit-venv" not in _cli("plugins").stdout
