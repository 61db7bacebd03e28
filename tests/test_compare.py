"""`planbench compare`: a constructed plugin's versions run into two stores and compared per problem.

Version 2 of the `detour` planner walks one cell out and back at the start (+2 on every problem): compare must name it
significantly longer with a shift of +2 (its interval holding 2) and exit 1 with --fail-on-regression; a store
against itself is no change (exit 0); shorter on half the problems and longer on the other half by the same amounts is
no change; failing on 5 more problems regresses on success."""
from __future__ import annotations

import contextlib
import csv
import importlib
import io
import sqlite3
import sys
from pathlib import Path

import pytest

from planbench.cli import main

PLUGIN = '''
from dataclasses import dataclass
import planbench as pb

TRIPS = {trips}  # problem index j (NAME-i#j) -> round trips at the start
FAIL = {fail!r}  # problem names this version fails on


class Detour(pb.Planner):
    """A* that walks out and back from the start a few times first (a constructed change of path length)."""

    name = "detour"
    version = "{version}"

    def plan(self, problem, *, seed=0, budget=None):
        if problem.name in FAIL:
            return pb.PlanResult(None, "failed", info={{"why": "constructed failure"}})
        res = pb.registry().planner("astar")().plan(problem, seed=seed, budget=budget)
        cells = [tuple(map(int, c)) for c in res.path.cells]
        trips = TRIPS(int(problem.name.rsplit("#", 1)[1]))
        x, y = cells[0]
        out = next(c for c in [(x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)]
                   if c in {{tuple(n) for n in problem.map.neighbours(x, y)}})
        cells = [cells[0]] + [out, cells[0]] * trips + cells[1:]
        return pb.PlanResult(pb.Path.from_cells(cells), "solved", history=[pb.Path.from_cells(cells).length], iterations=1)


@pb.hookimpl
def register_planners(register):
    register(Detour)
'''

SPEC = """
[campaign]
name = "ci"
seed = 0
time_limit = 60

[[experiments]]
name = "random"
runs = 1
  [[experiments.maps]]
  generate = "random"
  name = "rnd"
  size = [16, 16]
  density = 0.2
  count = 4
  problems = 10
  seed = 3
  [[experiments.planners]]
  name = "detour"
  label = "Detour"
"""


def _site(root: Path, version: str, trips: str, fail: tuple[str, ...] = ()) -> Path:
    """A distribution holding the detour plugin at one version, installed in a folder of its own (dist-info and all)."""
    site = root / f"site-{version}"
    (site / "detour_plugin").mkdir(parents=True)
    (site / "detour_plugin" / "__init__.py").write_text(PLUGIN.format(trips=trips, fail=fail, version=version))
    dist = site / "detour_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: detour-plugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[planbench]\ndetour = detour_plugin\n")
    return site


@contextlib.contextmanager
def _installed(site: Path):
    """The process's registry with ``site`` on the import path (found through its entry point), then without it."""
    registry = importlib.import_module("planbench.registry").registry
    planners = importlib.import_module("planbench.harness.execute")._planners  # a worker's planners, kept per name
    sys.path.insert(0, str(site))
    importlib.invalidate_caches()
    registry.cache_clear()
    planners.clear()
    try:
        yield registry()
    finally:
        sys.path.remove(str(site))
        sys.modules.pop("detour_plugin", None)
        registry.cache_clear()
        planners.clear()


def _run(root: Path, site: Path, name: str) -> Path:
    """The one spec run with this version of the plugin into its own store (as CI runs base and branch)."""
    from planbench.harness import SerialExecutor, load_spec, run_campaign

    spec = root / "spec.toml"
    spec.write_text(SPEC)
    store = root / f"{name}.sqlite"
    with _installed(site) as reg:
        run_campaign(load_spec(spec, reg), store, SerialExecutor(), reg, quiet=True)
    return store


@pytest.fixture(scope="module")
def stores(tmp_path_factory):
    root = tmp_path_factory.mktemp("compare")
    failing = tuple(f"rnd-{i}#{j}" for i, j in [(0, 1), (1, 3), (2, 5), (3, 7), (3, 8)])
    return {
        "v1": _run(root, _site(root, "1", "lambda j: 1"), "v1"),  # one round trip: +2 over A*
        "v2": _run(root, _site(root, "2", "lambda j: 2"), "v2"),  # two: +2 over v1 everywhere
        "half": _run(root, _site(root, "3", "lambda j: 0 if j % 2 else 2"), "half"),  # -2 on half, +2 on half vs v1
        "fails": _run(root, _site(root, "4", "lambda j: 1", failing), "fails"),  # v1, failing on 5 problems
    }


def _compare(capsys, *argv) -> tuple[int, str]:
    code = main(["compare", *map(str, argv)])
    return code, capsys.readouterr().out


def _rows(text: str) -> dict[str, dict]:
    return {r["metric"]: r for r in csv.DictReader(io.StringIO(text))}


def test_stores_hold_40_problems_each(stores):
    with sqlite3.connect(stores["v1"]) as db:
        assert db.execute("SELECT COUNT(DISTINCT problem), COUNT(*), MIN(valid) FROM runs").fetchone() == (40, 40, 1)
    with sqlite3.connect(stores["v2"]) as db:
        assert db.execute("SELECT planner_version FROM runs LIMIT 1").fetchone() == ("2",)


def test_version_2_is_significantly_longer_by_two(stores, capsys):
    code, out = _compare(capsys, stores["v1"], stores["v2"], "--csv")
    assert code == 0
    rows = _rows(out)
    r = rows["final_length"]
    assert r["verdict"] == "regressed" and int(r["problems"]) == 40
    assert float(r["shift"]) == pytest.approx(2.0, abs=1e-9)
    assert float(r["ci_low"]) <= 2.0 <= float(r["ci_high"])
    assert float(r["r_plus"]) == 820 and float(r["r_minus"]) == 0  # every problem longer: 1 + ... + 40
    assert float(r["p_holm"]) < 1e-6
    assert rows["gap"]["verdict"] == "regressed" and rows["success"]["verdict"] == "no significant change"
    assert int(rows["success"]["up"]) == int(rows["success"]["down"]) == 0
    assert len(r["worse"].split("; ")) == 5 and r["better"] == ""  # five largest each way: none got shorter
    code, out = _compare(capsys, stores["v1"], stores["v2"], "--fail-on-regression")
    assert code == 1
    assert out.splitlines()[0].startswith("planbench compare: REGRESSED: Detour final length (+2 [2, 2])")
    assert "planner version 1 -> 2" in out


def test_a_store_against_itself_has_no_change(stores, capsys):
    code, out = _compare(capsys, stores["v1"], stores["v1"], "--fail-on-regression", "--csv")
    assert code == 0
    rows = _rows(out)
    assert {r["verdict"] for r in rows.values()} == {"no significant change"}
    assert float(rows["final_length"]["shift"]) == 0 and float(rows["final_length"]["p_holm"]) == 1
    assert float(rows["cpu_time"]["p"]) == 1  # the same runs: every difference is zero


def test_shorter_on_half_longer_on_half_is_no_change(stores, capsys):
    code, out = _compare(capsys, stores["v1"], stores["half"], "--fail-on-regression", "--csv", "--metric", "final_length,success")
    assert code == 0
    r = _rows(out)["final_length"]
    assert r["verdict"] == "no significant change"
    assert float(r["r_plus"]) == float(r["r_minus"]) == 410 and float(r["p"]) == 1.0 and float(r["shift"]) == 0
    assert len(r["worse"].split("; ")) == len(r["better"].split("; ")) == 5


def test_failing_on_five_more_problems_regresses_on_success(stores, capsys):
    code, out = _compare(capsys, stores["v1"], stores["fails"], "--fail-on-regression", "--csv")
    assert code == 1
    rows = _rows(out)
    s = rows["success"]
    assert (int(s["up"]), int(s["down"]), int(s["problems"])) == (0, 5, 40)
    assert float(s["p"]) == pytest.approx(1 / 32)  # McNemar mid-p: 2 (P(X <= 0) - P(X = 0) / 2), X ~ Bin(5, 1/2)
    assert s["verdict"] == "regressed" and float(s["shift"]) == pytest.approx(-5 / 40)
    assert {pid.split(" [")[0] for pid in (x.split(": -")[0] for x in s["worse"].split("; "))} == {
        "rnd-0#1", "rnd-1#3", "rnd-2#5", "rnd-3#7", "rnd-3#8"}
    assert rows["final_length"]["verdict"] == "no significant change" and int(rows["final_length"]["problems"]) == 35


def test_markdown_is_one_table_with_the_verdict_first(stores, capsys):
    code, out = _compare(capsys, stores["v1"], stores["v2"], "--markdown", "--metric", "final_length,success")
    assert code == 0
    lines = out.strip().splitlines()
    assert lines[0].startswith("**planbench compare: REGRESSED: Detour final length")
    table = [l for l in lines if l.startswith("|")]
    assert len(table) == 2 + 2 and sum(1 for l in lines if l.startswith("|---")) == 1


def test_two_entries_of_one_store(stores, tmp_path, capsys):
    """--a/--b compares entries of one store: A* against itself under another label is no change."""
    spec = tmp_path / "two.toml"
    spec.write_text(SPEC.replace('name = "detour"\n  label = "Detour"',
                                 'name = "astar"\n  label = "A"\n  [[experiments.planners]]\n  name = "dijkstra"\n  label = "D"'))
    store = tmp_path / "two.sqlite"
    assert main(["run", str(spec), "--store", str(store), "--workers", "1", "--quiet"]) == 0
    capsys.readouterr()
    code, out = _compare(capsys, store, "--a", "A", "--b", "D", "--csv", "--metric", "final_length,success")
    assert code == 0
    r = _rows(out)["final_length"]
    assert int(r["problems"]) == 40 and float(r["shift"]) == 0 and r["verdict"] == "no significant change"


def test_what_is_on_one_side_only_is_listed(stores, tmp_path, capsys):
    """A problem whose map changed is not matched, and a problem or entry on one side only is named."""
    changed = tmp_path / "changed.sqlite"
    changed.write_bytes(stores["v2"].read_bytes())
    with sqlite3.connect(changed) as db:
        row = db.execute("SELECT occupied FROM maps WHERE name = 'rnd-0'").fetchone()
        db.execute("UPDATE maps SET occupied = ? WHERE name = 'rnd-0'", (bytes(len(row[0])),))  # rnd-0 emptied
        db.execute("DELETE FROM runs WHERE problem = 'rnd-1#0'")
        db.execute("DELETE FROM current WHERE key NOT IN (SELECT key FROM runs)")
        db.execute("UPDATE runs SET label = 'Renamed', planner = 'other' WHERE problem = 'rnd-3#9'")
    code, out = _compare(capsys, stores["v1"], changed)
    assert code == 0
    assert "not matched: random Detour: 10 problem(s) share a name but not the map" in out
    assert "are not matched: rnd-0#0, rnd-0#1, rnd-0#2, rnd-0#3, rnd-0#4 and 5 more" in out
    assert "2 problem(s) only in base: rnd-1#0, rnd-3#9" in out  # deleted, and renamed to an entry of its own
    assert "entry 'Renamed' only in new" in out
    r = next(l for l in out.splitlines() if l.startswith("random") and "final_length" in l)
    assert r.split()[3] == "28"  # 40 - 10 changed - 1 deleted - 1 renamed


@pytest.mark.parametrize("argv, words", [
    (["A.sqlite"], "one store with both --a LABEL and --b LABEL"),
    (["A.sqlite", "B.sqlite", "--a", "x"], "give two stores"),
    (["V1", "V2", "--metric", "colour"], "--metric 'colour' is not one of"),
    (["V1", "V2", "--metric", "expanded"], "--metric 'expanded': the stores do not record it"),
    (["V1", "V2", "--experiment", "nope"], "--experiment 'nope': the base store has no such experiment"),
    (["V1", "V2", "--planner", "nope"], "--planner 'nope'"),
    (["V1", "missing.sqlite"], "no such result store"),
    (["V1", "MOVED"], "no problem is in both stores"),
    (["V1", "V2", "--alpha", "2"], "--alpha"),
])
def test_bad_input_is_one_line_and_exit_2(stores, tmp_path, capsys, argv, words):
    if "MOVED" in argv:  # every map changed: nothing can be paired
        moved = tmp_path / "moved.sqlite"
        moved.write_bytes(stores["v2"].read_bytes())
        with sqlite3.connect(moved) as db:
            db.execute("UPDATE maps SET occupied = zeroblob(length(occupied))")
        argv = [str(stores["v1"]), str(moved)]
    argv = [str(stores["v1"]) if a == "V1" else str(stores["v2"]) if a == "V2" else
            str(tmp_path / a) if a.endswith(".sqlite") else a for a in argv]
    try:
        code = main(["compare", *argv])
    except SystemExit as e:  # argparse's own errors (a bad --alpha) exit 2 too
        code = e.code
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and words in err[0], err


def test_machine_caveat_names_both_stores_sessions(stores, tmp_path, capsys):
    other = tmp_path / "other.sqlite"
    other.write_bytes(stores["v2"].read_bytes())
    with sqlite3.connect(other) as db:
        db.execute("UPDATE provenance SET environment = json_set(environment, '$.processor', 'Another CPU 9000')")
    code, out = _compare(capsys, stores["v1"], other, "--metric", "cpu_time")
    assert code in (0, 1)
    lines = out.splitlines()
    assert any(l.startswith("base v1.sqlite [ci]") for l in lines) and any("Another CPU 9000" in l for l in lines)
    assert any(l.startswith("WARNING: the stores were measured on different machines") for l in lines)
    code, out = _compare(capsys, stores["v1"], stores["v2"], "--metric", "cpu_time")
    assert "WARNING" not in out and "base v1.sqlite [ci]" in out


def test_report_with_a_base_has_a_since_base_section(stores, tmp_path, capsys):
    out = tmp_path / "report"
    assert main(["report", str(stores["v2"]), "--base", str(stores["v1"]), "-o", str(out)]) == 0
    md = (out / "report.md").read_text()
    section = md.split("## Since base", 1)[1].split("\n## ", 1)[0]
    assert "planbench compare: REGRESSED: Detour final length (+2 [2, 2])" in section
    table = list(csv.DictReader((out / "tables" / "since-base.csv").open()))
    length = next(r for r in table if r["metric"] == "final_length")
    assert length["verdict"] == "regressed" and length["shift [CI]"] == "+2 [2, 2]" and length["problems"] == "40"
    assert "Since base" in (out / "index.html").read_text()
    assert md.index("## Since base") < md.index("## What ran")


def test_compare_help_imports_no_heavy_library():
    from tests.test_lazy import HEAVY, _tops, loaded_after

    mods, r = loaded_after(["compare", "--help"])
    assert r.returncode == 0 and "--fail-on-regression" in r.stdout
    assert _tops(mods) & set(HEAVY) == set()


def _with_columns(src: Path, dst: Path, cpu: float, rss: float, expanded: int) -> Path:
    """A copy of a store with the columns newer stores record (CPU seconds, peak memory, expansions, continuous optimum)."""
    dst.write_bytes(src.read_bytes())
    with sqlite3.connect(dst) as db:
        have = {r[1] for r in db.execute("PRAGMA table_info(runs)")}  # stores written since record some already
        for col in ("cpu_s REAL", "smooth_cpu_s REAL", "peak_rss_mb REAL", "expanded INTEGER", "continuous_optimum REAL"):
            if col.split()[0] not in have:
                db.execute(f"ALTER TABLE runs ADD COLUMN {col}")
        db.execute("UPDATE runs SET cpu_s = ?, smooth_cpu_s = 5.0, peak_rss_mb = ? + start_x, expanded = ? + goal_x, "
                   "continuous_optimum = optimum * 0.9", (cpu, rss, expanded))
    return dst


def test_newer_columns_are_used_when_both_stores_have_them(stores, tmp_path, capsys):
    base = _with_columns(stores["v1"], tmp_path / "b.sqlite", 0.010, 100.0, 50)
    new = _with_columns(stores["v2"], tmp_path / "n.sqlite", 0.013, 100.0, 57)
    code, out = _compare(capsys, base, new, "--csv")
    rows = _rows(out)
    assert set(rows) == {"final_length", "gap", "success", "turns", "expanded", "cpu_time", "memory"}
    # CPU of the final path: cpu_s (+ smooth_cpu_s only where a smoother ran: none here), in ms
    assert float(rows["cpu_time"]["shift"]) == pytest.approx(3.0) and float(rows["cpu_time"]["base_median"]) == 10
    assert float(rows["expanded"]["shift"]) == 7 and rows["expanded"]["verdict"] == "regressed"
    assert float(rows["memory"]["shift"]) == 0 and rows["memory"]["verdict"] == "no significant change"
    code, out = _compare(capsys, base, new)
    assert "gap to the continuous optimum" in out and "the final path's CPU time in ms" in out
    # one side without them: they are left out, and the gap falls back to the grid optimum
    older = tmp_path / "older.sqlite"
    older.write_bytes(stores["v2"].read_bytes())
    with sqlite3.connect(older) as db:
        have = {r[1] for r in db.execute("PRAGMA table_info(runs)")}
        cols = [c for c in ("cpu_s", "smooth_cpu_s", "peak_rss_mb", "expanded", "continuous_optimum") if c in have]
        db.execute("UPDATE runs SET " + ", ".join(f"{c} = NULL" for c in cols))
    code, out = _compare(capsys, base, older, "--csv")
    assert set(_rows(out)) == {"final_length", "gap", "success", "turns", "cpu_time"}


def test_final_path_is_the_smoothed_one_where_accepted():
    import pandas as pd

    from planbench.compare.matching import final_view

    runs = pd.DataFrame({"valid": [1, 1, 1, 0], "smoother": ["bspline", "bspline", None, "bspline"],
                         "smoothed_valid": [1, 0, None, 1], "length": [10.0, 10.0, 10.0, None],
                         "smoothed_length": [9.0, 8.0, None, 7.0], "turns": [4, 4, 4, None],
                         "smoothed_turns": [2, 1, None, 1], "optimum": [8.0] * 4, "time_s": [0.1] * 4,
                         "smoothed_time_s": [0.02, 0.02, None, 0.02]})
    v, reference, clock = final_view(runs)
    assert list(v["final_length"].fillna(-1)) == [9.0, 10.0, 10.0, -1]  # a rejected smoothing keeps the planner's
    assert list(v["turns"].fillna(-1)) == [2, 4, 4, -1] and list(v["success"]) == [1, 1, 1, 0]
    assert list(v["cpu_time"].round(9).fillna(-1)) == [120.0, 120.0, 100.0, -1]  # planner + smoother, in ms
    assert v["gap"].iloc[0] == pytest.approx(12.5) and reference == "grid optimum" and clock.startswith("time as")


def test_sessions_show_their_load_and_cpu_per_wall(tmp_path):
    from types import SimpleNamespace

    from planbench.compare.matching import Side
    from planbench.compare.output import provenance_lines

    env = {"processor": "AMD EPYC", "cores": 2, "os": "Linux", "executor": "pool (2 workers)", "planbench": "0.1"}
    busy = SimpleNamespace(recorded=0.0, environment=env, load={"load_start": 3.5, "load_end": 7.25, "cpu_per_wall": 0.41})
    calm = SimpleNamespace(recorded=0.0, environment={**env, "processor": "Intel Xeon"}, load={})
    lines = provenance_lines(Side(tmp_path / "b.sqlite", None, [("c", busy)]), Side(tmp_path / "n.sqlite", None, [("c", calm)]))
    assert lines[0].endswith("; load 3.5 -> 7.25; CPU/wall 0.41") and "AMD EPYC, 2, Linux; pool (2 workers)" in lines[0]
    assert "load" not in lines[1].split("planbench")[-1] and "Intel Xeon" in lines[1]
    assert lines[2].startswith("WARNING: the stores were measured on different machines")


def test_per_problem_csv_holds_every_paired_value(stores, capsys):
    code, out = _compare(capsys, stores["v1"], stores["v2"], "--per-problem", "--metric", "final_length,success",
                         "--fail-on-regression")
    assert code == 1
    rows = list(csv.DictReader(io.StringIO(out)))
    length = [r for r in rows if r["metric"] == "final_length"]
    assert len(length) == 40 and len({r["problem"] for r in length}) == 40
    assert all(float(r["change"]) == pytest.approx(2.0) and float(r["new"]) > float(r["base"]) for r in length)
    assert all(r["change"] == "0" for r in rows if r["metric"] == "success")


def test_entries_match_by_planner_name_when_labels_differ(stores, tmp_path, capsys):
    relabelled = tmp_path / "relabelled.sqlite"
    relabelled.write_bytes(stores["v2"].read_bytes())
    with sqlite3.connect(relabelled) as db:
        db.execute("UPDATE runs SET label = 'Detour v2'")
    code, out = _compare(capsys, stores["v1"], relabelled, "--csv", "--planner", "detour", "--metric", "final_length")
    r = _rows(out)["final_length"]
    assert r["entry"] == "Detour -> Detour v2" and int(r["problems"]) == 40 and r["verdict"] == "regressed"
