"""The explorer at city scale: a 512x512 map goes out as one small PNG (not a z-matrix), a problem view zooms to its
start, goal and paths (a button shows the whole map), the legend and the URL say the same, long reasons wrap, the
attribute picker draws the runs' own numbers, and an open explorer says when a campaign added runs to its store."""
from __future__ import annotations

import base64
import io
import json
import re
import shutil
import sqlite3
from pathlib import Path

import numpy as np
import pytest

from planbench.explore.data import open_store
from planbench.explore.state import ViewState, parse

SIZE = 512
SPEC = """
[campaign]
name = "city"
seed = 0
time_limit = 120
[[experiments]]
name = "city"
runs = 1
  [[experiments.maps]]
  scen = "city.scen"
  name = "city"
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
  runs = 3
  params = { ants = 4, iterations = 3 }
"""
PROBLEMS = [((6, 8), (40, 31)), ((300, 420), (330, 470))]  # both in a small part of the map


def _city() -> np.ndarray:
    occ = np.zeros((SIZE, SIZE), dtype=bool)
    occ[::16, :] = True  # a street grid: walls every 16 rows and columns, with a gap in each block side
    occ[:, ::16] = True
    occ[8::16, :] = False
    occ[:, 8::16] = False
    return occ


@pytest.fixture(scope="module")
def city(tmp_path_factory):
    from planbench import registry
    from planbench.harness import SerialExecutor, load_spec, run_campaign

    d = tmp_path_factory.mktemp("city")
    occ = _city()
    rows = ["".join("@" if c else "." for c in row) for row in occ]
    (d / "city.map").write_text(f"type octile\nheight {SIZE}\nwidth {SIZE}\nmap\n" + "\n".join(rows) + "\n")
    lines = ["version 1"] + [f"0\tcity.map\t{SIZE}\t{SIZE}\t{s[0]}\t{s[1]}\t{g[0]}\t{g[1]}\t0" for s, g in PROBLEMS]
    (d / "city.scen").write_text("\n".join(lines) + "\n")
    (d / "spec.toml").write_text(SPEC)
    reg = registry()
    run_campaign(load_spec(d / "spec.toml", reg), d / "s.sqlite", SerialExecutor(), reg, quiet=True)
    return d / "s.sqlite"


@pytest.fixture(scope="module")
def app_of(city):
    from planbench.explore.app import build_app

    data = open_store(city)
    return data, build_app(data)


def _png_cells(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("L")) < 128


def test_problem_view_sends_the_map_as_one_png_within_300_kb(app_of):
    from planbench.explore.app import map_url, view_payload

    data, app = app_of
    ref = data.problems["city"][0]
    body = view_payload(app, ViewState("problem", "city", ref.slug).query())
    assert len(body) <= 300_000
    figures = []

    def walk(o):
        if isinstance(o, dict):
            if "figure" in o and isinstance(o["figure"], dict):
                figures.append(o["figure"])
            for v in o.values():
                walk(v)
        elif isinstance(o, list):
            for v in o:
                walk(v)

    walk(json.loads(body))
    assert len(figures) == 3 and not any("z" in t for f in figures for t in f["data"])  # no matrix of cells
    images = [i["source"] for f in figures for i in f["layout"].get("images", [])]
    assert images == [map_url(ref)]  # a URL the browser caches, the same for every problem of the map
    r = app.server.test_client().get(map_url(ref))
    assert r.status_code == 200 and r.mimetype == "image/png" and "max-age" in r.headers["Cache-Control"]
    assert len(r.data) < 20_000 and np.array_equal(_png_cells(r.data), _city())
    assert app.server.test_client().get("/_planbench/maps/0123456789abcdef.png").status_code == 404


def test_problem_view_zooms_to_start_goal_and_paths_with_a_whole_map_button(app_of):
    from planbench.explore import views

    data, _ = app_of
    for ref in data.problems["city"]:
        fig = views.problem_view(data, ref, None).figures[0][1]
        xr, yr = fig["layout"]["xaxis"]["range"], fig["layout"]["yaxis"]["range"]
        xs = [x for t in fig["data"] for x in t["x"] if x is not None]
        ys = [y for t in fig["data"] for y in t["y"] if y is not None]
        assert xr[0] <= min(xs) and max(xs) <= xr[1] and yr[1] <= min(ys) and max(ys) <= yr[0]  # y points down
        span = max(max(xs) - min(xs), max(ys) - min(ys))
        assert xr[1] - xr[0] <= 1.15 * span + 1e-6 and yr[0] - yr[1] <= 1.15 * span + 1e-6
        assert xr[1] - xr[0] < SIZE / 4  # a problem in one corner is not a speck
        buttons = {b["label"]: b["args"][0] for b in fig["layout"]["updatemenus"][0]["buttons"]}
        assert buttons["whole map"] == {"xaxis.range": [0, SIZE], "yaxis.range": [SIZE, 0]}
        assert buttons["paths"] == {"xaxis.range": xr, "yaxis.range": yr}


def test_paths_are_drawn_with_their_straight_runs_merged(app_of):
    from planbench.explore import views
    from planbench.explore.data import path_points

    data, _ = app_of
    ref = data.problems["city"][0]
    runs = data.problem_runs(ref)
    astar = runs[runs["label"] == "A*"].iloc[0]
    full = path_points(astar["path"])
    fig = views.problem_view(data, ref, None).figures[0][1]
    t = next(t for t in fig["data"] if t["meta"] == ["A*", "best"])
    drawn = np.column_stack([t["x"], t["y"]])
    assert len(drawn) < len(full)
    assert np.sum(np.hypot(*np.diff(drawn, axis=0).T)) == pytest.approx(astar["length"], abs=1e-9)  # the same polyline


def test_attribute_picker_draws_the_runs_numbers(app_of, city, tmp_path):
    from planbench.explore import views
    from planbench.explore.attributes import ATTRIBUTES
    from planbench.harness.results import problem_ids

    data, _ = app_of
    ref = data.problems["city"][0]
    fig = views.problem_view(data, ref, None).figures[2][1]
    names = [b["label"] for b in fig["layout"]["updatemenus"][0]["buttons"]]
    recorded = {c for c in ("cpu_s", "peak_rss_mb") if data.runs[c].notna().any()}  # stores from before i26b: none
    assert names == ["length", "final length", "time", *(["CPU time"] if "cpu_s" in recorded else []),
                     *(["memory"] if "peak_rss_mb" in recorded else []), "turns", "gap"]
    kinds = [b["args"][0]["type"] for b in fig["layout"]["updatemenus"][1]["buttons"]]
    assert kinds == ["box", "violin"]
    runs = data.problem_runs(ref)
    traces = {tuple(t["meta"]): t for t in fig["data"]}
    acs = runs[runs["label"] == "ACS"]
    assert sorted(traces[("ACS", "length")]["y"]) == sorted(acs.loc[acs["valid"], "length"].tolist())
    theta = runs[runs["label"] == "Theta*"].iloc[0]
    assert traces[("Theta*", "final length")]["y"] == [theta["smoothed_length"]] and theta["smoothed_valid"]
    assert traces[("Theta*", "time")]["y"] == [pytest.approx(theta["time_s"] + theta["smoothed_time_s"], abs=1e-12)]
    astar = runs[runs["label"] == "A*"].iloc[0]  # the gap is to the true (continuous) shortest path, as every table's
    want = 100.0 * (astar["length"] / astar["continuous_optimum"] - 1.0)
    assert traces[("A*", "gap")]["y"] == [pytest.approx(want, abs=1e-9)] and want > 0  # 8-connected A* is longer
    vis = [t["visible"] for t in fig["data"]]
    assert vis == [t["meta"][1] == "length" for t in fig["data"]]  # the first attribute shown
    # across the experiment's problems: one point per problem, the planner's median there, lengths over the optimum
    across = views.experiment_view(data, "city", lambda r: r.slug)
    fig = dict(across.figures)["attribute-graph"]
    traces = {tuple(t["meta"]): t for t in fig["data"]}
    allruns = data.runs_of("city")
    acs = allruns[(allruns["label"] == "ACS") & allruns["valid"]]
    want = (acs["length"] / acs["optimum"]).groupby(problem_ids(acs), sort=False).median()
    assert sorted(traces[("ACS", "length")]["y"]) == pytest.approx(sorted(want), abs=1e-12)
    assert len(traces[("A*", "length")]["y"]) == len(data.problems["city"]) == 2
    # a store with the CPU-time and memory columns offers them
    store = tmp_path / "cpu.sqlite"
    shutil.copy(city, store)
    with sqlite3.connect(store) as db:
        have = {r[1] for r in db.execute("PRAGMA table_info(runs)")}
        for c in ("cpu_s", "smooth_cpu_s", "peak_rss_mb"):
            if c not in have:
                db.execute(f"ALTER TABLE runs ADD COLUMN {c} REAL")
        db.execute("UPDATE runs SET cpu_s = 0.25, smooth_cpu_s = CASE WHEN smoother != '' THEN 0.5 END, peak_rss_mb = 80")
    d2 = open_store(store)
    fig = views.problem_view(d2, d2.problems["city"][0], None).figures[2][1]
    assert [b["label"] for b in fig["layout"]["updatemenus"][0]["buttons"]] == [a.name for a in ATTRIBUTES]
    traces = {tuple(t["meta"]): t for t in fig["data"]}
    assert traces[("Theta*", "CPU time")]["y"] == [0.75] and traces[("A*", "CPU time")]["y"] == [0.25]
    assert traces[("ACS", "memory")]["y"] == [80.0] * 3


def test_an_open_explorer_says_when_a_campaign_added_runs(city, tmp_path):
    from planbench.explore.app import Live, stale_notice

    store = tmp_path / "growing.sqlite"
    shutil.copy(city, store)
    data = open_store(store)
    n = len(data.runs)
    assert data.stored == n and stale_notice(data, data.stored_now()) == ""
    with sqlite3.connect(store) as db:  # a campaign still writing: two more runs
        cols = [r[1] for r in db.execute("PRAGMA table_info(runs)")]
        sel = ", ".join("key || '-new'" if c == "key" else c for c in cols)
        db.execute(f"INSERT INTO runs ({', '.join(cols)}) SELECT {sel} FROM runs WHERE label = 'A*'")
        db.execute("DELETE FROM current")
    assert data.stored_now() == n + 2
    note = stale_notice(data, data.stored_now())
    assert f"now holds {n + 2} runs, 2 more than when the explorer read it ({n})" in note and "Reload" in note
    live = Live(data)
    assert len(live.refresh().runs) == n + 2 and live.data.stored == n + 2  # a reload reads them
    assert stale_notice(live.data, live.data.stored_now()) == ""


def test_legend_state_and_url_agree():
    from planbench.explore.app import planners_after_legend

    fig = {"data": [{"meta": ["A*", "best"]}, {"meta": ["A*", "median"]}, {"meta": ["A*", "smoothed"]},
                    {"meta": ["A*", "all"]}, {"meta": ["B", "best"]}, {"meta": ["", "start"]}]}
    st = ViewState("problem", "e", "p")
    # a click on any of A*'s paths hides its group (Plotly's togglegroup): A* leaves the URL, and nothing of it stays drawn
    new = planners_after_legend([{"visible": ["legendonly"] * 3}, [0, 1, 2]], fig, st, ["A*", "B"])
    assert new.planners == ("B",) and new.runs == ()
    # the every-run trace is its own legend item: showing it puts runs=A* in the URL
    new = planners_after_legend([{"visible": [True]}, [3]], fig, st, ["A*", "B"])
    assert new.planners is None and new.runs == ("A*",)
    assert parse(new.query()) == new and "runs=A%2A" in new.query()
    # the convergence figure's legend (per iteration and per second) changes the same planners
    conv = {"data": [{"meta": ["B", "iteration"]}, {"meta": ["B", "second"]}]}
    assert planners_after_legend([{"visible": "legendonly"}, [0, 1]], conv, st, ["A*", "B"]).planners == ("A*",)


def test_map_visibility_follows_the_url(app_of):
    from planbench.explore import views

    data, _ = app_of
    ref = data.problems["city"][0]
    fig = views.problem_view(data, ref, {"A*"}, {"ACS"}).figures[0][1]
    vis = {tuple(t["meta"]): t.get("visible", True) for t in fig["data"]}
    assert vis[("A*", "best")] is True and vis[("Theta*", "best")] == vis[("Theta*", "smoothed")] == "legendonly"
    assert vis[("ACS", "best")] == vis[("ACS", "median")] == "legendonly" and vis[("ACS", "all")] is True
    assert fig["layout"]["legend"]["groupclick"] == "togglegroup"
    groups = {tuple(t["meta"]): t["legendgroup"] for t in fig["data"] if t["meta"][0]}
    assert groups[("ACS", "best")] == groups[("ACS", "median")] == "ACS" != groups[("ACS", "all")]


def test_export_writes_one_image_per_map_and_small_pages(city, tmp_path):
    from planbench.cli import main

    out = tmp_path / "site"
    assert main(["explore", str(city), "--export", str(out)]) == 0
    images = sorted((out / "maps").glob("*.png"))
    assert len(images) == 1 and np.array_equal(_png_cells(images[0].read_bytes()), _city())
    pages = sorted(out.glob("problem-*.html"))
    assert len(pages) == 2
    for p in pages:
        text = p.read_text()
        assert p.stat().st_size <= 300_000 and f"maps\\u002f{images[0].name}" in text  # Plotly's JSON escapes '/' 
    manifest = json.loads((out / ".planbench-explore.json").read_text())
    assert manifest["kind"] == "planbench-explore" and f"maps/{images[0].name}" in manifest["files"]


# ---------------------------------------------------------------- in Chromium

from test_explore import _click_legend, _wait, browser  # noqa: E402,F401  (the one headless Chromium fixture)


@pytest.fixture(scope="module")
def server(city, tmp_path_factory):
    """The explorer over a copy of the city store whose failed runs carry a 3,000-character reason."""
    import os
    import signal
    import subprocess
    import sys

    store = tmp_path_factory.mktemp("srv") / "long.sqlite"
    shutil.copy(city, store)
    with sqlite3.connect(store) as db:
        db.execute("UPDATE runs SET valid = 0, status = 'error', reason = ? WHERE rowid = (SELECT max(rowid) FROM runs)",
                   ["x" * 3000])
        db.execute("DELETE FROM current")
    proc = subprocess.Popen([sys.executable, "-m", "planbench.cli", "explore", str(store), "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))
    url = None
    for _ in range(5):
        m = re.search(r"serving (http://\S+)", proc.stdout.readline())
        if m:
            url = m.group(1)
            break
    assert url, "no URL printed"
    yield url, store
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=30)


JS_VIS = """const g = document.querySelector('#%s .js-plotly-plot') || document.getElementById('%s');
return g && g.data ? g.data.map(t => [t.meta ? t.meta[0] : '', t.meta ? t.meta[1] : '', t.visible === undefined ? true : t.visible, t.type]) : null;"""


def _vis(drv, gid="map-graph"):
    return {(l, k): v for l, k, v, _ in drv.execute_script(JS_VIS % (gid, gid)) or []}


@pytest.mark.slow  # a dozen page loads in Chromium: 50-100 s on a loaded 2-core machine
def test_browser_legend_click_hides_the_whole_planner_in_both_figures_and_the_url(server, browser):
    url, _ = server
    browser.get(f"{url}?view=problem&experiment=city&problem=city%230")
    _wait(browser, lambda: _vis(browser).get(("ACS", "best")) is True and _vis(browser, "convergence-graph"), what="the map")
    _click_legend(browser, "ACS", "best")
    _wait(browser, lambda: "planner=" in browser.current_url, what="the URL to change")
    st = parse("?" + browser.current_url.split("?", 1)[1])
    assert st.planners == ("A*", "Theta*")
    vis = _wait(browser, lambda: (v := _vis(browser)) and v[("ACS", "median")] == "legendonly" and v, what="ACS hidden")
    assert vis[("ACS", "best")] == "legendonly" and vis[("A*", "best")] is True
    conv = _wait(browser, lambda: (v := _vis(browser, "convergence-graph")) and v[("ACS", "iteration")] == "legendonly" and v,
                 what="ACS hidden in the convergence figure")
    assert conv[("A*", "iteration")] is True
    _click_legend(browser, "ACS", "all")
    _wait(browser, lambda: "runs=ACS" in browser.current_url, what="runs=ACS in the URL")
    assert _wait(browser, lambda: _vis(browser)[("ACS", "all")] is True, what="every ACS run drawn")
    browser.get(browser.current_url)  # the link reopens exactly this
    vis = _wait(browser, lambda: (v := _vis(browser)) and ("ACS", "all") in v and v, what="the reopened map")
    assert vis[("ACS", "all")] is True and vis[("ACS", "best")] == "legendonly" and vis[("Theta*", "best")] is True


def test_browser_map_image_loads_and_the_whole_map_button_zooms_out(server, browser):
    from selenium.webdriver.common.by import By

    url, _ = server
    browser.get(f"{url}?view=problem&experiment=city&problem=city%231")
    _wait(browser, lambda: _vis(browser).get(("A*", "best")) is True, what="the map")
    rng = "const l = document.querySelector('#map-graph .js-plotly-plot')._fullLayout; return [l.xaxis.range, l.yaxis.range];"
    xr, yr = browser.execute_script(rng)
    assert xr[1] - xr[0] < SIZE / 4
    ok = _wait(browser, lambda: browser.execute_script(
        "const i = document.querySelector('#map-graph .imagelayer image'); if (!i) return null;"
        "const im = new Image(); im.src = i.getAttribute('xlink:href') || i.getAttribute('href');"
        "return im.decode().then(() => im.naturalWidth);"),
        what="the map image")
    assert ok == SIZE
    button = next(b for b in browser.find_elements(By.CSS_SELECTOR, "#map-graph .updatemenu-button") if "whole map" in b.text)
    button.click()
    assert _wait(browser, lambda: browser.execute_script(rng)[0] == [0, SIZE] and browser.execute_script(rng),
                 what="the whole map") == [[0, SIZE], [SIZE, 0]]


def test_browser_failure_reasons_wrap(server, browser):
    url, _ = server
    browser.get(f"{url}?view=failures")
    width = _wait(browser, lambda: browser.execute_script(
        "const c = [...document.querySelectorAll('#failures-table td')].find(td => td.innerText.startsWith('xxxx'));"
        "return c ? [c.getBoundingClientRect().width, c.getBoundingClientRect().height] : null;"), what="the reason")
    assert width[0] <= 600 and width[1] > 100  # wrapped onto many lines, not one line behind a scroll bar


def test_browser_attribute_picker_switches_attribute_and_kind(server, browser):
    from selenium.webdriver.common.by import By

    url, _ = server
    browser.get(f"{url}?view=problem&experiment=city&problem=city%230")
    js = JS_VIS.replace("t.visible]", "t.visible, t.type]")
    _wait(browser, lambda: browser.execute_script(js % ("attribute-graph", "attribute-graph")), what="the attribute plot")
    rows = browser.execute_script(js % ("attribute-graph", "attribute-graph"))
    assert {k for _, k, v, _ in rows if v is True} == {"length"} and {t for *_, t in rows} == {"box"}
    next(b for b in browser.find_elements(By.CSS_SELECTOR, "#attribute-graph .updatemenu-button")
         if b.text.strip() == "violin").click()
    _wait(browser, lambda: {r[3] for r in browser.execute_script(js % ("attribute-graph", "attribute-graph"))} == {"violin"},
          what="violins")
    browser.find_element(By.CSS_SELECTOR, "#attribute-graph .updatemenu-header-group").click()
    next(b for b in browser.find_elements(By.CSS_SELECTOR, "#attribute-graph .updatemenu-dropdown-button")
         if b.text.strip() == "time").click()
    _wait(browser, lambda: {r[1] for r in browser.execute_script(js % ("attribute-graph", "attribute-graph")) if r[2] is True}
          == {"time"}, what="time shown")
