"""Explorer scale: a Moving AI-sized store (36,480 runs, 760 problems, 11 planners) opens in <= 5 s and a problem
view builds in <= 0.5 s, because paths and histories are read per problem, on demand.

The store is built quickly and for real: a campaign of cheap planners on a generated family (A*, Dijkstra, Theta*,
and ACS with 50 iterations, so its histories are as long as the suite's) runs serially, then its rows are copied in
SQL: ACS's runs under eight more labels (the suite's nine ACO entries) and every map and its runs under 18 more
names (760 problems, as the suite's two corner rules over its scenario set). Prints the figures; a second argument
keeps the store (``python benchmarks/explore_scale.py STORE``; an existing STORE is reused).
"""
from __future__ import annotations

import pathlib
import sqlite3
import statistics
import subprocess
import sys
import tempfile
import time

OPEN_TARGET_S, VIEW_TARGET_S = 5.0, 0.5
ACO_COPIES, MAP_COPIES, VIEWS = 8, 18, 30

SPEC = """
[campaign]
name = "explore-scale"
seed = 0
time_limit = 120
[[experiments]]
name = "movingai-like"
runs = 5
  [[experiments.maps]]
  generate = "random"
  name = "random-32"
  size = [32, 32]
  density = 0.2
  count = 4
  problems = 10
  seed = 7
  [[experiments.planners]]
  name = "astar"
  label = "A*"
  runs = 1
  [[experiments.planners]]
  name = "dijkstra"
  label = "Dijkstra"
  runs = 1
  [[experiments.planners]]
  name = "thetastar"
  label = "Theta*"
  runs = 1
  [[experiments.planners]]
  name = "acs"
  label = "ACS"
  params = { ants = 5, iterations = 50 }
"""


def build(store: pathlib.Path) -> None:
    from planbench import registry
    from planbench.harness import SerialExecutor, load_spec, run_campaign

    spec = store.with_suffix(".toml")
    spec.write_text(SPEC)
    reg = registry()
    t = time.perf_counter()
    run_campaign(load_spec(spec, reg), store, SerialExecutor(), reg, quiet=True)
    print(f"campaign of real runs: {time.perf_counter() - t:.1f} s")
    db = sqlite3.connect(store)
    cols = [r[1] for r in db.execute("PRAGMA table_info(runs)")]
    def copy(where: str, **exprs: str) -> None:
        sel = ", ".join(exprs.get(c, c) for c in cols)
        db.execute(f"INSERT INTO runs ({', '.join(cols)}) SELECT {sel} FROM runs WHERE {where}")
    with db:
        for i in range(2, ACO_COPIES + 2):  # the suite's nine ACO entries
            copy("label = 'ACS'", key=f"key || '-aco{i}'", label=f"'ACS-{i}'")
        for i in range(1, MAP_COPIES + 1):  # more problems: every map again under another name
            db.execute(f"INSERT INTO maps SELECT campaign, name || '-c{i}', width, height, corner, occupied FROM maps "
                       "WHERE name NOT LIKE '%-c%'")
            copy("grid NOT LIKE '%-c%'", key=f"key || '-c{i}'", grid=f"grid || '-c{i}'", map=f"map || '-c{i}'",
                 problem=f"replace(problem, '#', '-c{i}#')")
        db.execute("DELETE FROM current")  # every stored run is current (the loaders read all of them then)
    db.execute("VACUUM")
    db.close()


def main() -> int:
    tmp = tempfile.TemporaryDirectory()
    store = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else pathlib.Path(tmp.name) / "explore-scale.sqlite"
    if not store.is_file():
        build(store)
    with sqlite3.connect(store) as db:
        n = db.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
    print(f"store: {n} runs, {store.stat().st_size / 1e6:.1f} MB")

    t = time.perf_counter()
    from planbench.explore.app import build_app
    from planbench.explore.data import open_store
    from planbench.explore.views import problem_view
    imports = time.perf_counter() - t
    t = time.perf_counter()
    data = open_store(store)
    build_app(data)
    opened = time.perf_counter() - t
    problems = sum(map(len, data.problems.values()))
    print(f"open: {opened:.2f} s for {len(data.runs)} runs, {problems} problems (+ {imports:.2f} s importing; "
          f"target <= {OPEN_TARGET_S} s)")

    ex = data.experiments[0]
    refs = data.problems[ex][:: max(1, len(data.problems[ex]) // VIEWS)][:VIEWS]
    problem_view(data, refs[0], None)  # the first view also loads the plugins and compiles the oracle (warmed at start)
    times = []
    for ref in refs:
        t = time.perf_counter()
        problem_view(data, ref, None)
        times.append(time.perf_counter() - t)
    print(f"problem view: median {statistics.median(times):.3f} s, max {max(times):.3f} s over {len(times)} problems "
          f"(target <= {VIEW_TARGET_S} s)")

    from planbench.explore.app import problem_link
    from planbench.explore.views import experiment_view
    t = time.perf_counter()
    experiment_view(data, ex, problem_link)
    print(f"experiment view ({len(data.problems[ex])} problems): {time.perf_counter() - t:.2f} s")

    t = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "planbench.cli", "explore", str(store), "--port", "0"],
                            stdout=subprocess.PIPE, text=True)
    line = ""
    while "serving" not in line:
        line = proc.stdout.readline()
        if not line:
            break
    print(f"`planbench explore` from start to its URL: {time.perf_counter() - t:.2f} s")
    proc.terminate()
    proc.wait(timeout=30)
    ok = opened <= OPEN_TARGET_S and statistics.median(times) <= VIEW_TARGET_S
    print("targets met" if ok else "TARGETS MISSED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
