"""The explorer: a read-only store opened quickly, views whose numbers are the report's, a URL that is the view,
bad input as one line, and the app and its offline export driven in a real headless Chromium."""
from __future__ import annotations

import hashlib
import os
import re
import shutil
import signal
import socket
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from planbench.cli import main
from planbench.explore.data import open_store
from planbench.explore.state import ViewState, parse

MAPS = Path(__file__).resolve().parents[1] / "maps"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
DRIVER = shutil.which("chromedriver")
LABELS = ["A*", "Theta*", "ACS", "ACS (1 ant)"]
MAP_ENTRIES = ["rnd", "maze", "Map-1"]

SPEC = """
[campaign]
name = "mini"
seed = 0
time_limit = 60

[[experiments]]
name = "families"
reference = "ACS"
runs = 2
  [[experiments.maps]]
  generate = "random"
  name = "rnd"
  size = [20, 20]
  density = 0.2
  count = 2
  problems = 2
  seed = 4
  [[experiments.maps]]
  generate = "maze"
  name = "maze"
  size = [21, 21]
  corridor = 1
  count = 1
  problems = 2
  seed = 2
  [[experiments.planners]]
  name = "astar"
  label = "A*"
  runs = 1
  [[experiments.planners]]
  name = "thetastar"
  label = "Theta*"
  runs = 1
  smoother = "shortcut"
  [[experiments.planners]]
  name = "acs"
  label = "ACS"
  params = { ants = 8, iterations = 6 }
  smoother = "bezier"
  [[experiments.planners]]
  name = "acs"
  label = "ACS (1 ant)"
  params = { ants = 1, iterations = 1 }

[[experiments]]
name = "single"
runs = 2
  [[experiments.maps]]
  file = "MAP1"
  name = "Map-1"
  corner = "cut"
  start = [0, 0]
  goal = [29, 29]
  [[experiments.planners]]
  name = "astar"
  label = "A*"
  runs = 1
  [[experiments.planners]]
  name = "acs"
  label = "ACS"
  params = { ants = 8, iterations = 6 }
"""


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    from planbench import registry
    from planbench.harness import SerialExecutor, load_spec, run_campaign

    d = tmp_path_factory.mktemp("explore")
    spec = d / "spec.toml"
    spec.write_text(SPEC.replace("MAP1", str(MAPS / "map1.txt")))
    reg = registry()
    run_campaign(load_spec(spec, reg), d / "s.sqlite", SerialExecutor(), reg, quiet=True)
    return d / "s.sqlite"


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _failed_in_store(path: Path) -> int:
    with sqlite3.connect(path) as db:
        return db.execute("SELECT COUNT(*) FROM runs WHERE valid IS NOT 1").fetchone()[0]


# ---------------------------------------------------------------- data, state and tables (no browser)

def test_store_opens_read_only_with_every_run_and_problem(store):
    before = _digest(store)
    data = open_store(store)
    with sqlite3.connect(store) as db:
        n = db.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
    assert len(data.runs) == n == 6 * 6 + 3  # 6 problems x (1 + 1 + 2 + 2) runs, and Map-1 with 1 + 2
    assert data.experiments == ["families", "single"]
    assert [p.slug for p in data.problems["families"]] == ["rnd-0#0", "rnd-0#1", "rnd-1#0", "rnd-1#1", "maze-0#0", "maze-0#1"]
    assert "path" not in data.runs and "history" not in data.runs  # paths are read per problem, on demand
    ref = data.problem("families", "maze-0#1")
    runs = data.problem_runs(ref)
    assert list(runs["label"]) == ["A*", "Theta*", "ACS", "ACS", "ACS (1 ant)", "ACS (1 ant)"]
    assert runs.loc[runs["valid"], "path"].notna().all()
    from planbench.explore import views

    views.problem_view(data, ref, None)
    views.experiment_view(data, "families", lambda r: r.slug)
    assert _digest(store) == before  # nothing written, not even a journal mode change


def test_tables_are_the_report_functions_numbers(store):
    from planbench.explore import tables
    from planbench.harness import load_runs
    from planbench.harness.results import suite_table

    data = open_store(store)
    ours = tables.planners_table(data)
    theirs = suite_table(load_runs(store))
    assert list(ours["planner"]) == list(theirs["label"])
    np.testing.assert_allclose(ours["mean rank"], theirs["mean_rank"].round(3))
    np.testing.assert_allclose(ours["success %"], (100 * theirs["success_rate"]).round(2))
    ex = tables.experiments_table(data)
    assert list(ex["runs"]) == [36, 3] and list(ex["problems"]) == [6, 1]
    fails, refs = tables.failures_table(data)
    assert len(fails) == int(ex["failed runs"].sum()) == _failed_in_store(store) > 0
    assert all(r.experiment == e for r, e in zip(refs, fails["experiment"]))
    assert set(fails["planner"]) <= {"ACS", "ACS (1 ant)"}  # A* and Theta* are exact: never fail here


def test_problem_map_draws_every_planner_start_goal_and_optimum(store):
    from planbench.explore import views

    data = open_store(store)
    ref = data.problem("families", "rnd-1#0")
    fig = views.problem_view(data, ref, {"A*", "ACS"}).figures[0][1]
    traces = {tuple(t["meta"]): t for t in fig["data"]}
    assert ("A*", "best") in traces and ("Theta*", "smoothed") in traces and ("ACS", "median") in traces
    assert ("", "start") in traces and ("", "goal") in traces and ("", "optimum") in traces
    vis = {k: t.get("visible", True) for k, t in traces.items()}
    assert vis[("A*", "best")] is True and vis[("Theta*", "best")] == "legendonly"  # planners not shown start hidden
    assert vis[("ACS", "all")] == "legendonly"
    start = traces[("", "start")]
    assert (start["x"][0], start["y"][0]) == (ref.start[0] + 0.5, ref.start[1] + 0.5)
    opt = traces[("", "optimum")]
    assert np.sum(np.hypot(np.diff(opt["x"]), np.diff(opt["y"]))) == pytest.approx(ref.optimum, abs=1e-9)
    astar = traces[("A*", "best")]
    assert np.sum(np.hypot(np.diff(astar["x"]), np.diff(astar["y"]))) == pytest.approx(ref.optimum, abs=1e-9)
    import base64
    import io

    from PIL import Image

    image = fig["layout"]["images"][0]  # the map is one PNG, a pixel per cell, under the paths
    png = Image.open(io.BytesIO(base64.b64decode(image["source"].split(",", 1)[1])))
    occ = np.asarray(png.convert("L")) < 128
    assert (image["sizex"], image["sizey"]) == (20, 20)
    assert np.array_equal(occ, data.grid(ref).occupied)


def test_url_state_round_trips_and_legend_clicks_update_it():
    from planbench.explore.app import planners_after_legend

    for st in [ViewState(), ViewState("failures"), ViewState("experiment", "families"),
               ViewState("problem", "e 1", "rnd-0#1", ("A*", "B,C")), ViewState("problem", "e", "p", ())]:
        assert parse(st.query()) == st
    assert parse("?problem=x&experiment=e") == ViewState("problem", "e", "x", None)
    assert parse("?view=nonsense") == ViewState()
    fig = {"data": [{"meta": ["", "map"]}, {"meta": ["A*", "best"]}, {"meta": ["A*", "median"]}, {"meta": ["B", "best"]}]}
    st = ViewState("problem", "e", "p")
    after = lambda r, s=st: planners_after_legend(r, fig, s, ["A*", "B"]).planners  # noqa: E731
    assert after([{"visible": ["legendonly"]}, [1]]) == ("B",)
    assert after([{"visible": ["legendonly", "legendonly"]}, [1, 2]]) == ("B",)  # a planner's group toggles as one
    assert after([{"visible": [True]}, [1]], st.with_(planners=("B",))) is None
    assert after([{"visible": ["legendonly", "legendonly"]}, [1, 3]]) == ()


@pytest.mark.parametrize("kind", ["missing", "foreign", "empty file", "no runs"])
def test_bad_store_is_one_line_and_exit_2(tmp_path, capsys, kind):
    p = tmp_path / "x.sqlite"
    if kind == "foreign":
        with sqlite3.connect(p) as db:
            db.execute("CREATE TABLE t (x)")
    elif kind == "empty file":
        p.write_bytes(b"")
    elif kind == "no runs":
        from planbench.harness import Store

        Store(p).close()
    assert main(["explore", str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("planbench: error: ") and str(p) in err[0]


def test_busy_port_is_one_line_and_exit_2(store, capsys):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        assert main(["explore", str(store), "--port", str(port)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"127.0.0.1:{port}" in err[0] and "--port" in err[0]


def test_export_refuses_a_foreign_folder(store, tmp_path, capsys):
    (tmp_path / "mine.txt").write_text("keep")
    assert main(["explore", str(store), "--export", str(tmp_path)]) == 2
    assert (tmp_path / "mine.txt").read_text() == "keep"
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


# ---------------------------------------------------------------- the served app

def _serve(store: Path, stderr):
    """`planbench explore STORE --port 0` in its own process; (process, URL) once it printed where it listens."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "planbench.cli", "explore", str(store), "--port", "0"],
                            stdout=subprocess.PIPE, stderr=stderr, text=True, env=env)
    for _ in range(5):
        line = proc.stdout.readline()
        m = re.search(r"serving (http://\S+)", line)
        if m:
            return proc, m.group(1)
    proc.kill()
    raise AssertionError(f"no URL printed: {line!r}")


@pytest.fixture(scope="module")
def server(store):
    proc, url = _serve(store, subprocess.DEVNULL)
    yield url
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=30)


def test_sigterm_stops_the_server_cleanly(store, tmp_path):
    import urllib.request

    err_file = tmp_path / "stderr.txt"
    with err_file.open("w") as err_out:
        proc, url = _serve(store, err_out)
    with urllib.request.urlopen(url, timeout=30) as r:
        assert r.status == 200 and b"planbench explore" in r.read()
    proc.send_signal(signal.SIGTERM)
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 0 and out.strip() == "planbench explore: stopped"
    assert "Traceback" not in err_file.read_text()


needs_browser = pytest.mark.skipif(CHROMIUM is None or DRIVER is None,
                                   reason="Chromium and chromedriver are not installed (.ci/run installs Debian's chromium and chromium-driver)")


@pytest.fixture(scope="module")
def browser():
    """Headless Debian Chromium through Selenium, with every non-local request sent to a dead proxy (no network)."""
    if CHROMIUM is None or DRIVER is None:
        pytest.skip("Chromium and chromedriver are not installed (.ci/run installs them)")
    webdriver = pytest.importorskip("selenium.webdriver")
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    for a in ["--headless=new", "--no-sandbox", "--disable-gpu", "--no-first-run", "--window-size=1400,1600",
              "--proxy-server=127.0.0.1:9", "--allow-file-access-from-files"]:
        opts.add_argument(a)
    opts.binary_location = CHROMIUM
    drv = webdriver.Chrome(service=Service(DRIVER), options=opts)
    drv.set_page_load_timeout(180)  # a loaded CI machine
    yield drv
    drv.quit()


def _wait(drv, cond, timeout=60.0, what="condition"):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            v = cond()
            if v:
                return v
        except Exception:  # the page is still being rendered
            pass
        time.sleep(0.2)
    raise AssertionError(f"timed out waiting for {what}; page says: {drv.execute_script('return document.body.innerText')[:500]}")


JS_TRACES = """const g = document.querySelector('#%s .js-plotly-plot') || document.getElementById('%s');
return g && g.data ? g.data.map(t => [t.meta ? t.meta[0] : '', t.meta ? t.meta[1] : '', t.visible === undefined ? true : t.visible]) : null;"""
JS_TITLE = """const g = document.querySelector('#%s .js-plotly-plot') || document.getElementById('%s');
return g && g.layout && g.layout.title ? g.layout.title.text : null;"""


def _traces(drv, gid="map-graph"):
    return drv.execute_script(JS_TRACES % (gid, gid))


def _map_title(drv):
    return drv.execute_script(JS_TITLE % ("map-graph", "map-graph"))


def _click_legend(drv, label, kind="best", gid="map-graph"):
    """Click the legend item of a planner's trace the way a user does (the toggle area of its legend entry)."""
    from selenium.webdriver.common.by import By

    items = drv.find_elements(By.CSS_SELECTOR, f"#{gid} g.traces")
    for item in items:
        meta = drv.execute_script("const d = arguments[0].__data__; return d && d[0] && d[0].trace ? d[0].trace.meta : null;", item)
        if meta == [label, kind]:
            item.find_element(By.CSS_SELECTOR, "rect.legendtoggle").click()
            return
    raise AssertionError(f"no legend item for {label} {kind}")


def _text(drv):
    return drv.execute_script("return document.body.innerText")


@needs_browser
def test_overview_lists_every_planner_and_map(server, browser):
    browser.get(server)
    text = _wait(browser, lambda: (t := _text(browser)) and "Maps" in t and "Map-1" in t and t, what="the overview")
    cells = {c.strip() for c in re.split(r"[\t\n]", text)}
    assert set(LABELS) <= cells and set(MAP_ENTRIES) <= cells
    assert "families" in cells and "single" in cells


@needs_browser
def test_url_with_a_problem_opens_it_and_legend_click_hides_a_path(server, browser):
    browser.get(f"{server}?view=problem&experiment=families&problem=maze-0%231")
    _wait(browser, lambda: (_map_title(browser) or "").startswith("maze-0#1"), what="the problem's map")
    assert _wait(browser, lambda: _traces(browser))
    shown = {(l, k): v for l, k, v in _traces(browser)}
    assert shown[("A*", "best")] is True and shown[("Theta*", "smoothed")] is True
    assert all(v == "legendonly" for (_, k), v in shown.items() if k == "all")  # every run: one click away
    _click_legend(browser, "A*")
    _wait(browser, lambda: {(l, k): v for l, k, v in _traces(browser)}[("A*", "best")] == "legendonly", what="A* hidden")
    # the URL now holds the planners shown, so the link reopens the view without A*
    _wait(browser, lambda: "planner=" in browser.current_url, what="the URL to hold the planners")
    st = parse("?" + browser.current_url.split("?", 1)[1])
    assert st.problem == "maze-0#1" and st.planners == ("Theta*", "ACS", "ACS (1 ant)")
    browser.get(browser.current_url)
    _wait(browser, lambda: _traces(browser) and {(l, k): v for l, k, v in _traces(browser)}[("A*", "best")] == "legendonly",
          what="A* hidden after reload")
    assert {(l, k): v for l, k, v in _traces(browser)}[("Theta*", "best")] is True


@needs_browser
def test_choosing_a_problem_changes_the_map(server, browser):
    from selenium.webdriver.common.by import By

    browser.get(f"{server}?view=problem&experiment=families&problem=rnd-0%230")
    _wait(browser, lambda: (_map_title(browser) or "").startswith("rnd-0#0"), what="rnd-0#0")
    size = "const l = document.querySelector('#map-graph .js-plotly-plot').layout; return [l.images[0].sizex, l.images[0].sizey];"
    assert browser.execute_script(size) == [20, 20]  # the 20x20 random map
    browser.find_element(By.ID, "problem-select").click()
    option = _wait(browser, lambda: next(o for o in browser.find_elements(By.CSS_SELECTOR, "[role=option]")
                                         if o.find_element(By.TAG_NAME, "input").get_attribute("value") == "maze-0#0"),
                   what="the problem list")
    option.click()
    _wait(browser, lambda: (_map_title(browser) or "").startswith("maze-0#0"), what="the maze's map")
    assert browser.execute_script(size) == [21, 21]  # now the 21x21 maze
    assert "problem=maze-0%230" in browser.current_url


@needs_browser
def test_heat_map_cell_opens_its_problem(server, browser):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    browser.get(f"{server}?view=experiment&experiment=families")
    _wait(browser, lambda: _traces(browser, "heatmap-graph"), what="the heat map")
    assert _traces(browser, "cd-graph") and _traces(browser, "profile-graph") and _traces(browser, "bucket-graph")
    drag = browser.find_element(By.CSS_SELECTOR, "#heatmap-graph .nsewdrag")
    ActionChains(browser).move_to_element(drag).click().perform()  # the middle cell: problem 3 or 4 of 6
    _wait(browser, lambda: "view=problem" in browser.current_url, what="the problem view")
    st = parse("?" + browser.current_url.split("?", 1)[1])
    assert st.experiment == "families" and st.problem in {"rnd-1#0", "rnd-1#1"}
    _wait(browser, lambda: (_map_title(browser) or "").startswith(st.problem), what="its map")


@needs_browser
def test_failures_view_lists_every_failed_run(server, browser, store):
    browser.get(f"{server}?view=failures")
    from selenium.webdriver.common.by import By

    text = _wait(browser, lambda: (t := _text(browser)) and "no ant reached the goal" in t and t, what="the failures table")
    n = _failed_in_store(store)
    assert f"Failures: {n} runs failed" in text
    links = [a.get_attribute("href") for a in browser.find_elements(By.CSS_SELECTOR, "#failures-table a")]
    assert len(links) == n and all("view=problem" in h and "experiment=families" in h for h in links)


@needs_browser
def test_export_works_from_file_with_the_network_off(store, tmp_path, browser):
    out = tmp_path / "site"
    assert main(["explore", str(store), "--export", str(out)]) == 0
    pages = sorted(p.name for p in out.glob("*.html"))
    assert "index.html" in pages and "failures.html" in pages and len([p for p in pages if p.startswith("problem-")]) == 7
    for p in out.glob("*.html"):
        srcs = re.findall(r"<script[^>]*src=['\"]([^'\"]+)", p.read_text())
        assert srcs == ["plotly.min.js"]  # the only script, beside the page; no CDN
        assert "https://cdn" not in p.read_text()
    browser.get((out / "index.html").as_uri())
    text = _wait(browser, lambda: (t := _text(browser)) and "Maps" in t and t, what="the exported overview")
    cells = {c.strip() for c in re.split(r"[\t\n]", text)}
    assert set(LABELS) <= cells and set(MAP_ENTRIES) <= cells
    page = next(out.glob("problem-0-5-*.html"))
    browser.get(page.as_uri())
    _wait(browser, lambda: (_map_title(browser) or "").startswith("maze-0#1"), what="the exported problem page")
    _click_legend(browser, "A*")
    _wait(browser, lambda: {(l, k): v for l, k, v in _traces(browser)}[("A*", "best")] == "legendonly", what="A* hidden")
    # a second run replaces its own pages and keeps nothing stale
    assert main(["explore", str(store), "--export", str(out)]) == 0
    assert sorted(p.name for p in out.glob("*.html")) == pages
