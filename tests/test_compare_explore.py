"""The explorer's compare view (`planbench explore BASE NEW`): the scatter of base against new per problem with the
diagonal, coloured by which side did better, each point opening both runs' paths on one map; tested on the
figures and in a real headless Chromium, as the one-store views are."""
from __future__ import annotations

import re
import signal
import subprocess
import sys

import numpy as np
import pytest

from planbench.cli import main
from planbench.explore.compare import CompareState, open_compare, pair_figure, parse_state, scatter_figure
from tests.test_compare import _run, _site
from tests.test_explore import CHROMIUM, DRIVER, _traces, _wait, browser  # noqa: F401 (the browser fixture)

needs_browser = pytest.mark.skipif(CHROMIUM is None or DRIVER is None,
                                   reason="Chromium and chromedriver are not installed (.ci/run installs them)")


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    root = tmp_path_factory.mktemp("compare-explore")
    return _run(root, _site(root, "1", "lambda j: 1"), "v1"), _run(root, _site(root, "2", "lambda j: 0 if j == 4 else 2"), "v2")


def _length(trace: dict) -> float:
    return float(np.sum(np.hypot(np.diff(trace["x"]), np.diff(trace["y"]))))


def test_scatter_has_the_diagonal_and_colours_each_problem(pair):
    data = open_compare(*pair)
    fig = scatter_figure(data, CompareState(0, "final_length"))
    by = {t["meta"][1]: t for t in fig["data"]}
    assert by["diagonal"]["x"] == by["diagonal"]["y"]  # the line of no change
    assert len(by["worse"]["x"]) == 36 and len(by["better"]["x"]) == 4 and by["same"]["x"] == []  # j = 4 of 4 maps
    assert np.allclose(np.subtract(by["worse"]["y"], by["worse"]["x"]), 2)
    assert np.allclose(np.subtract(by["better"]["y"], by["better"]["x"]), -2)
    assert sorted(by["better"]["text"]) == [f"rnd-{i}#4" for i in range(4)]
    link = by["better"]["customdata"][0]
    assert parse_state(link, data) == CompareState(0, "final_length", by["better"]["text"][0])


def test_a_point_opens_both_paths_on_one_map(pair):
    data = open_compare(*pair)
    fig, note = pair_figure(data, CompareState(0, "final_length", "rnd-2#4"))
    assert note == ""
    paths = {t["meta"][0]: t for t in fig["data"] if t["meta"][1] == "path"}
    assert _length(paths["new"]) == pytest.approx(_length(paths["base"]) - 2)  # v2 skips v1's round trip here
    row = data.matching.pairs[0].problems.set_index("problem").loc["rnd-2#4"]
    assert _length(paths["base"]) == pytest.approx(row["base_final_length"])
    start = next(t for t in fig["data"] if t["meta"][1] == "start")
    assert (start["x"][0], start["y"][0]) == (row["start_x"] + 0.5, row["start_y"] + 0.5)
    assert np.asarray(fig["data"][0]["z"]).shape == (16, 16)
    _, note = pair_figure(data, CompareState(0, "final_length", "nope"))
    assert "no matched problem 'nope'" in note
    assert parse_state("?entry=9&metric=colour", data) == CompareState(0, data.metrics[0], None)


def test_compare_export_is_refused_in_one_line(pair, tmp_path, capsys):
    assert main(["explore", str(pair[0]), str(pair[1]), "--export", str(tmp_path / "site")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--export" in err[0]


@pytest.fixture(scope="module")
def server(pair):
    proc = subprocess.Popen([sys.executable, "-m", "planbench.cli", "explore", str(pair[0]), str(pair[1]), "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    url = None
    for _ in range(5):
        m = re.search(r"serving (http://\S+)", proc.stdout.readline())
        if m:
            url = m.group(1)
            break
    if url is None:
        proc.kill()
        raise AssertionError("the compare explorer printed no URL")
    yield url
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=30)


@needs_browser
def test_compare_view_in_chromium_click_opens_the_pair(server, browser):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    browser.get(f"{server}?entry=0&metric=final_length")
    _wait(browser, lambda: _traces(browser, "scatter-graph"), what="the scatter")
    kinds = {k: v for _, k, v in _traces(browser, "scatter-graph")}
    assert {"diagonal", "better", "worse", "same"} <= set(kinds)
    text = browser.execute_script("return document.body.innerText")
    assert "REGRESSED: Detour final length" in text  # the verdict line, as `planbench compare` says it
    better = browser.execute_script(
        "const g = document.querySelector('#scatter-graph .js-plotly-plot'); "
        "const i = g.data.findIndex(t => t.meta && t.meta[1] === 'better'); return i;")
    point = browser.find_elements(By.CSS_SELECTOR, "#scatter-graph g.trace.scatter")[better].find_element(
        By.CSS_SELECTOR, "path.point")
    ActionChains(browser).move_to_element(point).click().perform()
    _wait(browser, lambda: "problem=" in browser.current_url, what="the URL to name the problem")
    assert re.search(r"problem=rnd-\d%234", browser.current_url)  # a problem where new is shorter
    _wait(browser, lambda: _traces(browser, "pair-graph"), what="the pair's map")
    tags = [(l, k) for l, k, _ in _traces(browser, "pair-graph")]
    assert ("base", "path") in tags and ("new", "path") in tags and ("", "map") in tags
    browser.get(browser.current_url)  # the link reopens the same pair
    _wait(browser, lambda: _traces(browser, "pair-graph"), what="the pair after reload")
