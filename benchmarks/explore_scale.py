"""Explorer scale: a Moving AI-sized store (36,480 runs, 760 problems, 11 planners) opens in <= 5 s and a problem
view builds in <= 0.5 s, because paths and histories are read per problem, on demand.

The store is built quickly and for real: a campaign of cheap planners on a generated family (A*, Dijkstra, Theta*,
and ACS with 50 iterations, so its histories are as long as the suite's) runs serially, then its rows are copied in
SQL: ACS's runs under eight more labels (the suite's nine ACO entries) and every map and its runs under 18 more
names (760 problems, as the suite's two corner rules over its scenario set). Prints the figures; a second argument
keeps the store (``python benchmarks/explore_scale.py STORE``; an existing STORE is reused).

City scale (``--city``, also run by default after the above): a 512x512 and a 1024x1024 city-like map
(benchmarks/suite_scale.city_map), 10 problems each, A*, Theta* + shortcut and ACS runs (110 per store, as the
NewYork_1_512 store of issue 30); prints each view's payload (the bytes the page callback sends) and server time,
the map PNG served once per map, and the ``--export`` pages' sizes. Targets: a problem view of a 512x512 map at
most 300 KB and 0.5 s, of a 1024x1024 map at most 600 KB; an exported problem page at most 300 KB plus one image
per map.
"""
from __future__ import annotations

import json
import pathlib
import shutil
import sqlite3
import statistics
import subprocess
import sys
import tempfile
import time

OPEN_TARGET_S, VIEW_TARGET_S = 5.0, 0.5
CITY_TARGET_KB = {512: 300, 1024: 600}
EXPORT_PAGE_KB = 300
CITY_PROBLEMS, ACS_RUNS, THETA_COPIES = 10, 5, 4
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


CITY_SPEC = """
[campaign]
name = "city-{size}"
seed = 0
time_limit = 300
[[experiments]]
name = "city"
runs = 1
  [[experiments.maps]]
  scen = "city.scen"
  name = "city-{size}"
  [[experiments.planners]]
  name = "astar"
  label = "A*"
  [[experiments.planners]]
  name = "thetastar"
  label = "Theta*"
  smoother = "shortcut"
  [[experiments.planners]]
  name = "acs"
  label = "ACS"
  runs = {acs_runs}
  params = {{ ants = 4, iterations = 3 }}
"""


def build_city(folder: pathlib.Path, size: int) -> pathlib.Path:
    """A city store: CITY_PROBLEMS city-crossing problems on one size x size map, real runs of three planners, plus
    Theta*'s runs copied under THETA_COPIES more labels (11 runs a problem, as the NewYork_1_512 store)."""
    import numpy as np

    from planbench import registry
    from planbench.harness import SerialExecutor, load_spec, run_campaign
    from suite_scale import city_map

    occ = city_map(size)
    rows = ["".join("@" if c else "." for c in row) for row in occ]
    (folder / "city.map").write_text(f"type octile\nheight {size}\nwidth {size}\nmap\n" + "\n".join(rows) + "\n")
    rng = np.random.default_rng(size)
    free = np.argwhere(~occ)
    pairs = []
    while len(pairs) < CITY_PROBLEMS:  # start and goal apart by at least a third of the map, any corner of it
        s, g = free[rng.integers(len(free))], free[rng.integers(len(free))]
        if np.hypot(*(s - g)) >= size / 3:
            pairs.append(((int(s[1]), int(s[0])), (int(g[1]), int(g[0]))))
    lines = ["version 1"] + [f"0\tcity.map\t{size}\t{size}\t{s[0]}\t{s[1]}\t{g[0]}\t{g[1]}\t0" for s, g in pairs]
    (folder / "city.scen").write_text("\n".join(lines) + "\n")
    spec = folder / "city.toml"
    spec.write_text(CITY_SPEC.format(size=size, acs_runs=ACS_RUNS))
    store = folder / f"city-{size}.sqlite"
    reg = registry()
    t = time.perf_counter()
    run_campaign(load_spec(spec, reg), store, SerialExecutor(), reg, quiet=True)
    db = sqlite3.connect(store)
    cols = [r[1] for r in db.execute("PRAGMA table_info(runs)")]
    with db:
        for i in range(1, THETA_COPIES + 1):
            sel = ", ".join({"key": f"key || '-t{i}'", "label": f"'Theta* {i}'"}.get(c, c) for c in cols)
            db.execute(f"INSERT INTO runs ({', '.join(cols)}) SELECT {sel} FROM runs WHERE label = 'Theta*'")
        db.execute("DELETE FROM current")
    db.close()
    print(f"city {size}x{size}: {CITY_PROBLEMS} problems, campaign {time.perf_counter() - t:.1f} s")
    return store


def city(folder: pathlib.Path) -> bool:
    """Payload and server time of every view of the 512 and 1024 city stores, and their export's sizes."""
    from planbench.explore.app import build_app, map_url, view_payload
    from planbench.explore.data import open_store
    from planbench.explore.export import export_site
    from planbench.explore.state import ViewState

    ok = True
    for size in (512, 1024):
        sub = folder / f"city-{size}"
        sub.mkdir(exist_ok=True)
        store = sub / f"city-{size}.sqlite"
        if not store.is_file():
            store = build_city(sub, size)
        data = open_store(store)
        app = build_app(data)
        ex = data.experiments[0]
        view_payload(app, ViewState("problem", ex, data.problems[ex][0].slug).query())  # warm: plugins, oracle
        sizes, times = [], []
        for ref in data.problems[ex]:
            t = time.perf_counter()
            body = view_payload(app, ViewState("problem", ex, ref.slug).query())
            times.append(time.perf_counter() - t)
            sizes.append(len(body))
        png = app.server.test_client().get(map_url(data.problems[ex][0])).data
        kb = max(sizes) / 1e3
        print(f"  problem view {size}x{size}: payload median {statistics.median(sizes) / 1e3:.1f} KB, max {kb:.1f} KB "
              f"(target <= {CITY_TARGET_KB[size]} KB); server time median {statistics.median(times):.3f} s, "
              f"max {max(times):.3f} s (target <= {VIEW_TARGET_S} s); map PNG {len(png) / 1e3:.1f} KB once per map")
        ok &= kb <= CITY_TARGET_KB[size] and (size != 512 or statistics.median(times) <= VIEW_TARGET_S)
        for name, st in (("overview", ViewState()), ("experiment", ViewState("experiment", ex)),
                         ("failures", ViewState("failures"))):
            t = time.perf_counter()
            body = view_payload(app, st.query())
            print(f"  {name} view: payload {len(body) / 1e3:.1f} KB, server time {time.perf_counter() - t:.3f} s")
        site = sub / "site"
        shutil.rmtree(site, ignore_errors=True)
        t = time.perf_counter()
        export_site(data, site)
        took = time.perf_counter() - t
        pages = sorted(site.glob("problem-*.html"), key=lambda p: p.stat().st_size)
        images = list((site / "maps").glob("*.png"))
        total = sum(p.stat().st_size for p in site.rglob("*") if p.is_file())
        big = pages[-1].stat().st_size / 1e3
        print(f"  --export: {took:.1f} s, {total / 1e6:.1f} MB in all (plotly.min.js "
              f"{(site / 'plotly.min.js').stat().st_size / 1e6:.1f} MB), problem pages median "
              f"{pages[len(pages) // 2].stat().st_size / 1e3:.1f} KB, max {big:.1f} KB (target <= {EXPORT_PAGE_KB} KB), "
              f"{len(images)} map image(s) of {sum(p.stat().st_size for p in images) / 1e3:.1f} KB")
        ok &= big <= EXPORT_PAGE_KB and len(images) == 1
    return ok


def main() -> int:
    tmp = tempfile.TemporaryDirectory()
    args = [a for a in sys.argv[1:] if a != "--city"]
    if "--city" in sys.argv:
        ok = city(pathlib.Path(args[0]) if args else pathlib.Path(tmp.name))
        print("targets met" if ok else "TARGETS MISSED")
        return 0 if ok else 1
    store = pathlib.Path(args[0]) if args else pathlib.Path(tmp.name) / "explore-scale.sqlite"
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
    print("city scale:")
    ok &= city(store.parent)
    print("targets met" if ok else "TARGETS MISSED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
