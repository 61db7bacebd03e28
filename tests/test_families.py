"""Generated map families (issue 11): deterministic maps and problems, their spec entries, `planbench generate`, and
per-problem figures for entries of many problems (Moving AI's random-32-32-20 scenario set included)."""
from __future__ import annotations

import hashlib
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from planbench import registry
from planbench.cli import main
from planbench.generate import Family, bucket_of, generate_family
from planbench.harness import DaskExecutor, PoolExecutor, SerialExecutor, aggregate_table, load_runs, load_spec, run_campaign
from planbench.harness.results import suite_table
from planbench.oracle import optimum
from tests.conftest import shared_map

FAMILIES = [Family("random", "r", 40, 30, 0.25, count=3, problems=4, seed=5),
            Family("random", "rc", 33, 33, 0.3, count=2, problems=5, seed=9, corner="cut"),
            Family("maze", "m", 31, 25, 2, count=2, problems=4, seed=1),
            Family("rooms", "o", 45, 45, 10, count=2, problems=4, seed=2)]


def _digest(fams) -> str:
    h = hashlib.sha256()
    for f in fams:
        for gm in generate_family(f):
            h.update(np.packbits(gm.grid.occupied).tobytes() + repr(gm.problems).encode())
    return h.hexdigest()


def test_families_are_deterministic_within_and_across_processes():
    here = _digest(FAMILIES)
    assert here == _digest(FAMILIES)
    code = ("from planbench.generate import Family; import tests.test_families as t; "
            "print(t._digest(t.FAMILIES))")
    other = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                           cwd=Path(__file__).resolve().parents[1]).stdout.strip()
    assert other == here
    assert _digest([Family("random", "r", 40, 30, 0.25, count=3, problems=4, seed=6)]) != _digest(FAMILIES[:1])


@pytest.mark.parametrize("fam", FAMILIES, ids=lambda f: f"{f.kind}-{f.corner}")
def test_every_problem_is_connected_distinct_and_spread_over_buckets(fam):
    astar = registry().planner("astar")()
    maps = generate_family(fam)
    assert len(maps) == fam.count and [gm.grid.name for gm in maps] == [f"{fam.name}-{i}" for i in range(fam.count)]
    for gm in maps:
        assert gm.grid.diagonal == fam.corner and gm.grid.occupied.shape == (fam.height, fam.width)
        assert len(set(gm.problems)) == fam.problems
        buckets = []
        for start, goal in gm.problems:
            from planbench import Problem, check_path

            p = Problem(gm.grid, start, goal)
            res = astar.plan(p)
            assert res.solved and check_path(res.path, p).valid  # every problem reachable, A* solves it
            buckets.append(bucket_of(res.path.length))
        assert buckets[0] < buckets[-1]  # short problems first, long ones last (quantiles of the bucket range)
    if fam.kind == "random":
        ratio = np.mean([gm.grid.obstacle_ratio for gm in maps])
        assert abs(ratio - fam.shape) < 0.05


def _family_spec(tmp_path: Path, maps: str, planners: str = "", name: str = "fam.toml") -> Path:
    spec = tmp_path / name
    spec.write_text('[campaign]\nname = "fam"\n[[experiments]]\nname = "gen"\n' + maps + planners)
    return spec


MAPS = """[[experiments.maps]]
generate = "random"
name = "random-24"
size = [24, 24]
density = 0.2
count = 2
problems = 3
seed = 5
[[experiments.maps]]
generate = "maze"
name = "maze-19"
size = [19, 19]
corridor = 2
problems = 3
"""
PLANNERS = """[[experiments.planners]]
name = "astar"
[[experiments.planners]]
name = "thetastar"
[[experiments.planners]]
name = "aco"
params = { iterations = 4, ants = 8 }
runs = 2
"""


def _by_key(store: Path) -> dict:
    runs = load_runs(store)
    return {r.key: repr((r.grid, r.problem, r.status, r.length, r.turns, r.path)) for r in runs.itertuples()}  # nan == nan


def test_family_campaign_gives_the_same_runs_serial_pool_and_dask(tmp_path, dask_cluster):
    reg = registry()
    spec = load_spec(_family_spec(tmp_path, MAPS, PLANNERS), reg)
    out = {}
    for name, ex in (("serial", SerialExecutor()), ("pool", PoolExecutor(2)), ("dask", DaskExecutor(dask_cluster))):
        s = run_campaign(spec, tmp_path / f"{name}.sqlite", ex, reg, quiet=True)
        assert s.total == 9 * 4
        out[name] = _by_key(tmp_path / f"{name}.sqlite")
    assert out["serial"] == out["pool"] == out["dask"]
    runs = load_runs(tmp_path / "serial.sqlite")
    assert set(runs["grid"]) == {"random-24-0", "random-24-1", "maze-19-0"} and set(runs["map"]) == {"random-24", "maze-19"}
    a = runs[runs["label"] == "astar"]
    assert a["valid"].all() and np.allclose(a["length"], a["optimum"], atol=1e-9)
    agg = aggregate_table(runs).set_index(["map", "label"])
    assert agg.loc[("random-24", "astar"), "problems"] == 6 and agg.loc[("maze-19", "aco"), "runs"] == 6
    # Lengths of different problems are never pooled: no best/mean/std length or single optimum for such an entry.
    assert agg[["best_length", "mean_length", "std_length", "optimum"]].isna().all().all()
    assert abs(agg.loc[("random-24", "astar"), "grid_best_gap_pct"]) < 1e-6  # grid gaps: to the 8-connected optimum
    assert agg.loc[("random-24", "thetastar"), "grid_gap_pct"] <= 1e-9
    with_store = tmp_path / "serial.sqlite"
    from planbench.harness import Store

    with Store(with_store, create=False) as st:  # every generated map is kept, as the campaign drew it
        for gm in generate_family(spec.experiments[0].maps[0].family):
            assert np.array_equal(st.load_map("fam", gm.grid.name).occupied, gm.grid.occupied)


def test_generate_writes_moving_ai_files_that_rerun_as_the_same_problems(tmp_path, capsys):
    assert main(["generate", "random", "--size", "24", "24", "--density", "0.2", "--count", "2", "--problems", "3",
                 "--seed", "5", "--name", "random-24", "-o", str(tmp_path / "out")]) == 0
    files = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert files == ["random-24-0.map", "random-24-0.scen", "random-24-1.map", "random-24-1.scen", "random-24.family.toml"]
    reg = registry()
    from planbench.formats import format_for, read_map

    fam = Family("random", "random-24", 24, 24, 0.2, count=2, problems=3, seed=5)
    import tomllib

    keys = tomllib.loads((tmp_path / "out" / "random-24.family.toml").read_text())  # the keys regenerate the files
    again = Family(keys["generate"], keys["name"], *keys["size"], keys["density"], keys["count"], keys["problems"],
                   keys["seed"], keys["corner"])
    assert again == fam and _digest([again]) == _digest([fam])
    for gm in generate_family(fam):
        scen = tmp_path / "out" / f"{gm.grid.name}.scen"
        assert np.array_equal(read_map(scen, reg.formats).occupied, gm.grid.occupied)
        lines = format_for(scen, reg.formats).scenarios(scen)
        assert [(s.start, s.goal) for s in lines] == list(gm.problems)
        for s in lines:
            from planbench import Problem

            best = optimum(Problem(gm.grid, s.start, s.goal))
            assert abs(s.optimum - best) < 1e-7 and s.bucket == bucket_of(best)
    # The same family from the files, through a spec, gives the same optimum for every problem as the generated entry.
    entries = "".join(f'[[experiments.maps]]\nscen = "out/random-24-{i}.scen"\nname = "f{i}"\n' for i in range(2))
    astar = '[[experiments.planners]]\nname = "astar"\n'
    gen = MAPS.split("[[experiments.maps]]\ngenerate = \"maze\"")[0]
    for name, maps in (("files.toml", entries), ("gen.toml", gen)):
        spec = _family_spec(tmp_path, maps, astar, name)
        run_campaign(load_spec(spec, reg), tmp_path / f"{name}.sqlite", SerialExecutor(), reg, quiet=True)
    a, b = (load_runs(tmp_path / f"{n}.sqlite") for n in ("files.toml", "gen.toml"))
    assert a["optimum"].round(9).tolist() == b["optimum"].round(9).tolist() and len(a) == 6
    assert main(["generate", "random", "--size", "24", "24", "-o", str(tmp_path / "out"), "--name", "random-24",
                 "--count", "2"]) == 2
    assert "already exists" in capsys.readouterr().err  # never overwritten without --force


@pytest.mark.parametrize("body, message", [
    ('generate = "hex"\nname = "x"\nsize = [20, 20]\n', "generate must be one of random, maze, rooms"),
    ('generate = "maze"\nname = "x"\nsize = [20, 20]\ndensity = 0.2\n', "'density' shapes another family; maze maps take 'corridor'"),
    ('generate = "random"\nsize = [20, 20]\n', "a generated family needs a 'name'"),
    ('generate = "random"\nname = "x"\nsize = [20]\n', "size must be [width, height]"),
    ('generate = "random"\nname = "x"\n', "a generated family needs size = [width, height]"),
    ('generate = "random"\nname = "x"\nsize = [16, 16]\ndensity = 0.9\nproblems = 1000\n',
     "experiment 'gen': family 'x': map 0 could not hold 1000 distinct connected problems in 100 draws; lower the density"),
    ('generate = "random"\nname = "x"\nsize = [20, 20]\ndensity = 0.95\n', "density must be between 0 and 0.9"),
    ('generate = "random"\nname = "x"\nsize = [20, 20]\nstart = [0, 0]\n', "'start' does not apply to a generated family"),
    ('generate = "random"\nname = "x"\nsize = [20, 20]\nfile = "a.txt"\n', "give one of 'file', 'scen' or 'generate'"),
    ('file = "a.txt"\nname = "x"\ncount = 3\nstart = [0, 0]\ngoal = [1, 1]\n', "count belongs to a generated family"),
    ('generate = "maze"\nname = "x"\nsize = [6, 6]\ncorridor = 5\n', "needs a map of at least 7 cells a side"),
    ('generate = "random"\nname = "a/b"\nsize = [20, 20]\n', "family name 'a/b' must be ASCII letters, digits and . _ + -"),
    ('generate = "random"\nname = ""\nsize = [20, 20]\n', "family name '' must be"),
    ('generate = "random"\nname = "x"\nsize = [20, 20]\ncount = 1000\nproblems = 1000\n', "more than 100000 problems"),
])
def test_bad_family_entries_are_one_line_before_any_run(tmp_path, capsys, body, message):
    (tmp_path / "a.txt").write_text("00\n00\n")
    spec = _family_spec(tmp_path, "[[experiments.maps]]\n" + body, '[[experiments.planners]]\nname = "astar"\n')
    assert main(["run", str(spec), "--serial", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "fam.sqlite").exists()


def test_the_same_problem_twice_in_an_experiment_is_refused(tmp_path, capsys):
    """Two entries holding one problem share its run keys: the second entry's rows would silently stay empty."""
    one = MAPS.split("[[experiments.maps]]\ngenerate = \"maze\"")[0]
    twice = one + one.replace('name = "random-24"', 'name = "again"')
    spec = _family_spec(tmp_path, twice, '[[experiments.planners]]\nname = "astar"\n')
    assert main(["run", str(spec), "--serial", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "again-0#0 and random-24-0#0 are the same problem" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "fam.sqlite").exists()


def test_both_corner_rules_of_a_family_draw_the_same_maps():
    cut, nocut = (generate_family(Family("random", "r", 30, 30, 0.3, count=3, problems=2, seed=4, corner=c))
                  for c in ("cut", "no-cut"))
    for a, b in zip(cut, nocut):
        assert np.array_equal(a.grid.occupied, b.grid.occupied) and a.grid.diagonal != b.grid.diagonal


def test_generate_refuses_a_name_that_is_not_a_file_name(tmp_path, capsys):
    assert main(["generate", "random", "--name", "a/b", "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "family name 'a/b' must be ASCII letters" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_one_map_name_for_two_different_maps_is_refused(tmp_path, capsys):
    one = MAPS.split("[[experiments.maps]]\ngenerate = \"maze\"")[0]
    spec = tmp_path / "two.toml"
    spec.write_text('[campaign]\nname = "two"\n'
                    + "".join(f'[[experiments]]\nname = "e{i}"\n' + one.replace("seed = 5", f"seed = {5 + i}")
                              + '[[experiments.planners]]\nname = "astar"\n' for i in range(2)))
    assert main(["run", str(spec), "--serial", "--quiet"]) == 2
    assert ("map name 'random-24-0' names two different maps (experiment 'e0' entry 'random-24', experiment 'e1' entry "
            "'random-24')") in capsys.readouterr().err


def test_random_32_32_20_scenarios_gaps_per_problem(tmp_path, capsys):
    """The issue's must-show: on every random-32-32-20 scenario line A* and Dijkstra have gap 0, Theta* <= 0, an ACO > 0."""
    scen = shared_map("movingai/random-32-32-20-random-1.scen")
    lines = len(scen.read_text().splitlines()) - 1
    spec = tmp_path / "mai.toml"
    spec.write_text(f'[campaign]\nname = "mai"\n[[experiments]]\nname = "movingai"\n[[experiments.maps]]\nscen = "{scen}"\n'
                    'name = "random-32-32-20"\n[[experiments.planners]]\nname = "astar"\n[[experiments.planners]]\n'
                    'name = "dijkstra"\n[[experiments.planners]]\nname = "thetastar"\n[[experiments.planners]]\nname = "aco"\n'
                    'params = { iterations = 3, ants = 6 }\n')
    reg = registry()
    run_campaign(load_spec(spec, reg), tmp_path / "mai.sqlite", SerialExecutor(), reg, quiet=True)
    runs = load_runs(tmp_path / "mai.sqlite")
    ours = runs[runs["label"] == "astar"].set_index("problem")["optimum"]
    from planbench.formats import format_for

    given = [s.optimum for s in format_for(scen, reg.formats).scenarios(scen)]
    assert np.allclose(ours.to_numpy(), given, atol=1e-6)  # our oracle agrees with Moving AI's optimum on every line
    for table, gap in ((aggregate_table(runs), "grid_gap_pct"), (suite_table(runs), "grid_mean_gap_pct")):
        t = table.set_index("label")
        assert (t["problems"] == lines).all()
        assert abs(t.loc["astar", gap]) < 1e-6 and abs(t.loc["dijkstra", gap]) < 1e-6
        assert t.loc["thetastar", gap] <= 1e-9 and t.loc["aco", gap] > 0
    assert main(["results", str(tmp_path / "mai.sqlite"), "--csv"]) == 0
    import io

    import pandas as pd

    csv = pd.read_csv(io.StringIO(capsys.readouterr().out)).set_index("label")
    assert abs(csv.loc["astar", "grid_gap_pct"]) < 1e-6 and csv.loc["aco", "problems"] == lines
    assert math.isnan(csv.loc["astar", "optimum"]) and math.isnan(csv.loc["astar", "best_length"])


def test_a_store_from_before_families_reads_with_one_map_per_entry(tmp_path):
    import sqlite3

    from planbench.harness import Store

    reg = registry()
    spec = load_spec(_family_spec(tmp_path, MAPS, '[[experiments.planners]]\nname = "astar"\n'), reg)
    store = tmp_path / "old.sqlite"
    run_campaign(spec, store, SerialExecutor(), reg, quiet=True)
    db = sqlite3.connect(store)
    db.execute("ALTER TABLE runs DROP COLUMN grid")  # as written before the column existed
    db.commit()
    db.close()
    old = load_runs(store)
    assert (old["grid"] == old["map"]).all() and len(old) == 9  # read-only: not migrated, the entry's name stands in
    Store(store).close()  # a writable open adds the column
    assert "grid" in {r[1] for r in sqlite3.connect(store).execute("PRAGMA table_info(runs)")}


def test_a_family_entry_exports_one_planner_arena_experiment_per_problem(tmp_path):
    import sqlite3

    from planbench.export_ompl import write_ompl_logs

    reg = registry()
    spec = load_spec(_family_spec(tmp_path, MAPS, PLANNERS), reg)
    run_campaign(spec, tmp_path / "f.sqlite", SerialExecutor(), reg, quiet=True)
    logs = write_ompl_logs(tmp_path / "f.sqlite", tmp_path / "f.log")
    per_map: dict[str, list[int]] = {}
    for e in logs:
        per_map.setdefault(e.map, []).append(e.runs)
    assert per_map == {"random-24": [4] * 6, "maze-19": [4] * 3}  # A* and Theta* once, ACO twice, on every problem
    assert len({e.path for e in logs}) == 9
    db = tmp_path / "arena.db"
    s = subprocess.run([str(Path(sys.executable).parent / "ompl_benchmark_statistics"), "-d", str(db),
                        *(str(e.path) for e in logs)], capture_output=True, text=True)
    assert s.returncode == 0, s.stderr + s.stdout
    con = sqlite3.connect(db)
    got = con.execute("SELECT COUNT(*), COUNT(DISTINCT name) FROM experiments").fetchone()
    runs = con.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
    con.close()
    assert got == (9, 9) and runs == 36


def test_a_family_report_draws_its_maps_and_never_pools_lengths(tmp_path):
    import pandas as pd

    from planbench.report import build_report

    reg = registry()
    spec = load_spec(_family_spec(tmp_path, MAPS, PLANNERS), reg)
    run_campaign(spec, tmp_path / "f.sqlite", SerialExecutor(), reg, quiet=True)
    out = build_report(tmp_path / "f.sqlite", tmp_path / "rep")
    for name in ("gen-random-24-maps", "gen-random-24-paths", "gen-critical-difference", "gen-performance-profile",
                 "gen-by-bucket"):
        assert (out / "figures" / f"{name}.png").stat().st_size > 5000, name
    assert not (out / "figures" / "gen-maze-19-maps.png").exists()  # one map: nothing to lay out
    metrics = pd.read_csv(out / "tables" / "gen-random-24-metrics.csv").set_index("algorithm")
    assert {"best gap %", "gap %", "gap std", "grid gap %", "problems"} <= set(metrics.columns)
    assert not {"best", "mean", "std"} & set(metrics.columns)
    assert metrics.loc["astar", "problems"] == 6 and abs(metrics.loc["astar", "grid gap %"]) < 1e-6
    runs = load_runs(tmp_path / "f.sqlite")
    r = runs[runs["map"] == "random-24"]
    from planbench.report.build import shown_problem

    shown, why = shown_problem(r)  # the longest problem every planner solved, else the longest
    text = (out / "report.md").read_text()
    assert f"the figures show {why}, {shown}" in text and "6 problems on 2 maps" in text
    assert "exact A* optimum" not in text.split("### gen: random-24")[1].split("###")[0]
    suite = pd.read_csv(out / "tables" / "gen-suite.csv")
    assert (suite["problems"] == 9).all() and list(suite["algorithm"]) == ["astar", "thetastar", "aco"]


def test_generate_output_problems_are_one_line_and_force_leaves_no_stale_maps(tmp_path, capsys):
    (tmp_path / "file.txt").write_text("x")
    assert main(["generate", "maze", "-o", str(tmp_path / "file.txt" / "sub")]) == 2
    err = capsys.readouterr().err
    assert "cannot write the family there" in err and len(err.strip().splitlines()) == 1
    out = tmp_path / "fam"
    assert main(["generate", "random", "--count", "3", "--problems", "2", "-o", str(out)]) == 0
    assert main(["generate", "random", "--count", "1", "--problems", "2", "-o", str(out), "--force"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["random-32x32-0.map", "random-32x32-0.scen", "random-32x32.family.toml"]
    assert "1 random map with 2 problems each" in capsys.readouterr().out


def test_rooms_fill_the_map_and_mazes_keep_their_corridor_width():
    rooms = generate_family(Family("rooms", "o", 33, 33, 8, problems=3, seed=2))[0].grid.occupied
    assert not rooms[1:-1, -2].all() and not rooms[-2, 1:-1].all()  # no blocked band by the far edges
    maze = generate_family(Family("maze", "m", 31, 31, 2, problems=3, seed=1))[0].grid.occupied
    n, step = 10, 3  # (31 - 1) // (2 + 1) chambers a side, each 2 cells wide plus a 1-cell wall
    assert maze[0].all() and maze[:, 0].all() and maze[::step, ::step].all()  # outer walls and every wall corner
    assert all(not maze[1 + step * j:3 + step * j, 1 + step * i:3 + step * i].any() for i in range(n) for j in range(n))
    east = sum(not maze[1 + step * j:3 + step * j, step * (i + 1)].any() for i in range(n - 1) for j in range(n))
    south = sum(not maze[step * (j + 1), 1 + step * i:3 + step * i].any() for i in range(n) for j in range(n - 1))
    assert east + south == n * n - 1  # a perfect maze: the open walls form a spanning tree of the chambers


@pytest.mark.parametrize("rivals, message", [
    ('["astar"]', "without the reference itself"), ("[]", "rivals must name each planner"),
    ('["thetastar", "thetastar"]', "once"), ('["nobody"]', "'nobody' is not one"),
])
def test_bad_rivals_are_refused(tmp_path, capsys, rivals, message):
    spec = _family_spec(tmp_path, f"rivals = {rivals}\n" + MAPS, PLANNERS)
    assert main(["run", str(spec), "--serial", "--quiet"]) == 2
    assert message in capsys.readouterr().err
