"""Reports: the files a user gets, identical tables from the same store, and a real browser's view of index.html."""
from __future__ import annotations

import filecmp
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from planbench import registry
from planbench.harness import SerialExecutor, load_spec, run_campaign
from planbench.report import build_report

MAPS = Path(__file__).resolve().parents[1] / "maps"


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    d = tmp_path_factory.mktemp("rep")
    spec = d / "spec.toml"
    spec.write_text(f"""
[campaign]
name = "mini"
[[experiments]]
name = "comparison"
paper_table = "6-8"
runs = 4
  [[experiments.maps]]
  file = "{MAPS / 'map1.txt'}"
  name = "Map-1"
  corner = "cut"
  start = [0, 0]
  goal = [29, 29]
  [[experiments.planners]]
  name = "aco"
  label = "Alg.1 ACO"
  params = {{ iterations = 15 }}
  [[experiments.planners]]
  name = "acs"
  label = "ACS"
  params = {{ iterations = 15 }}
  [[experiments.planners]]
  name = "nms-eaco"
  label = "Alg.5 NMS-EACO"
  params = {{ iterations = 15 }}
""")
    reg = registry()
    run_campaign(load_spec(spec, reg), d / "s.sqlite", SerialExecutor(), reg, quiet=True)
    return d / "s.sqlite"


def test_report_files_and_content(store, tmp_path):
    out = build_report(store, tmp_path / "r")
    md = (out / "report.md").read_text()
    assert "Alg.5 NMS-EACO" in md and "Table 6" in md and "Mann-Whitney" in md and "A12" in md
    assert "(paper)" in md and "56.52" in md  # the paper's Alg.1 mean on Map-1, beside ours
    figs = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert figs == ["comparison-map-1-bezier.png", "comparison-map-1-convergence.png",
                    "comparison-map-1-distributions.png", "comparison-map-1-paths.png"]
    tables = {p.name for p in (out / "tables").glob("*.csv")}
    assert {"comparison-map-1-metrics.csv", "comparison-map-1-vs-paper.csv", "comparison-map-1-tests.csv",
            "comparison-map-1-medians.csv"} <= tables
    page = (out / "index.html").read_text()
    assert page.count("data:image/png;base64,") == 4 and "src='figures" not in page  # self-contained


def test_same_store_same_tables(store, tmp_path):
    a = build_report(store, tmp_path / "a")
    b = build_report(store, tmp_path / "b")
    for sub in ("tables", "figures"):
        names = sorted(p.name for p in (a / sub).iterdir())
        match, mismatch, errors = filecmp.cmpfiles(a / sub, b / sub, names, shallow=False)
        assert not mismatch and not errors and len(match) == len(names)
    assert (a / "report.md").read_text() == (b / "report.md").read_text()


def test_tables_follow_the_spec_not_the_finishing_order(store, tmp_path):
    """A pool finishes runs in another order than a serial run; the tables must not notice."""
    import pandas as pd

    from planbench.harness import PoolExecutor
    from planbench.harness.store import Store

    with Store(store, create=False) as st:
        spec_text = st.spec_of("mini")
    spec = tmp_path / "spec.toml"
    spec.write_text(spec_text)
    reg = registry()
    run_campaign(load_spec(spec, reg), tmp_path / "pool.sqlite", PoolExecutor(2), reg, quiet=True)
    a = build_report(store, tmp_path / "a")
    b = build_report(tmp_path / "pool.sqlite", tmp_path / "b")
    names = sorted(p.name for p in (a / "tables").iterdir())
    assert names == sorted(p.name for p in (b / "tables").iterdir())
    for n in names:
        x, y = pd.read_csv(a / "tables" / n), pd.read_csv(b / "tables" / n)
        keep = [c for c in x.columns if "ms" not in c and "time" not in c]
        pd.testing.assert_frame_equal(x[keep], y[keep])
    assert list(pd.read_csv(a / "tables" / "comparison-map-1-metrics.csv")["algorithm"]) == ["Alg.1 ACO", "ACS", "Alg.5 NMS-EACO"]


def test_drivability_counts_runs_within_the_turning_radius():
    import pandas as pd

    from planbench.report.tables import drivability

    runs = pd.DataFrame({
        "label": ["grid", "grid", "car", "car"], "valid": [True, True, True, False], "smoother": ["bezier", "bezier", None, None],
        "smoothed_valid": [1, 1, None, None], "smoothed_length": [10.0, 12.0, None, None], "smoothed_max_curvature": [0.5, 3.0, None, None],
        "smoothed_min_turn_radius": [2.0, 0.0, None, None], "smoothed_turns": [3, 4, None, None],
        "length": [11.0, 13.0, 14.0, None], "max_curvature": [9.0, 9.0, 0.66, None], "min_turn_radius": [0.0, 0.0, 1.5, None],
        "turns": [9, 9, 5, None], "path": ["[]"] * 4, "smoothed_path": ["[]"] * 4,
        "time_s": [0.001, 0.003, 1.0, 2.0], "history": ["[5.0, 4.0]", "[null, 6.0]", "[null, null, 3.0, 2.0]", "[null]"],
        "history_time": [None, None, "[0.1, 0.2, 0.4, 1.0]", None],
    })
    t = drivability(runs, 1.5).set_index("algorithm")
    assert t.loc["grid", "drivable (r = 1.5)"] == 0.5  # radius 2.0 >= 1.5, 0 (a kink) is not
    assert t.loc["grid", "mean length"] == 11.0 and t.loc["grid", "final path"] == "smoothed"
    assert t.loc["car", "success"] == 0.5 and t.loc["car", "drivable (r = 1.5)"] == 0.5
    assert t.loc["car", "median min turn radius"] == 1.5 and t.loc["grid", "mean turns"] == 3.5
    assert t.loc["car", "median ms"] == 1500.0
    assert t.loc["car", "median first solution ms"] == pytest.approx(400.0)  # its clock at the first finite cost
    assert t.loc["grid", "median first solution ms"] == pytest.approx((0.0005 + 0.003) / 2 * 1e3)  # spread evenly


def test_report_cli_errors(tmp_path):
    r = subprocess.run([sys.executable, "-m", "planbench.cli", "report", str(tmp_path / "none.sqlite"), "-o", str(tmp_path)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "no such result store" in r.stderr


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (.ci/run installs Debian's chromium)")
def test_html_report_in_headless_chromium(store, tmp_path):
    out = build_report(store, tmp_path / "r")
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           f"--user-data-dir={tmp_path / 'profile'}", "--enable-logging=stderr", "--v=0", "--virtual-time-budget=5000",
           "--dump-dom", (out / "index.html").as_uri()]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert 'data-images="4/4"' in r.stdout  # every figure decoded (the page's own check)
    console = [ln for ln in r.stderr.splitlines() if ":CONSOLE" in ln]
    assert console == []


def test_best_over_time_steps_and_spreads_generations():
    import pandas as pd

    from planbench.harness.results import load_histories
    from planbench.report.figures import best_over_time

    runs = pd.DataFrame({
        "key": ["k1", "k2"], "experiment": "e", "map": "m", "seed": [0, 0],
        "label": ["ompl", "aco"], "time_s": [1.0, 0.4],
        "history": ["[null, 9.0, 7.0, 7.0]", "[8.0, 6.0]"],
        "history_time": ["[0.1, 0.2, 0.5, 1.0]", None],
    })
    hist = load_histories(runs)
    assert list(hist["time_s"]) == [0.1, 0.2, 0.5, 1.0, 0.2, 0.4]  # the recorded clock, else spread over the run
    grid, curves = best_over_time(hist, points=50)
    assert grid[0] == pytest.approx(0.1) and grid[-1] == pytest.approx(1.0)
    o, a = curves["ompl"][0], curves["aco"][0]
    at = lambda t: int(np.searchsorted(grid, t, side="right") - 1)  # noqa: E731
    assert np.isinf(o[at(0.15)]) and o[at(0.3)] == 9.0 and o[-1] == 7.0
    # ACO's two generations are placed at 0.2 s and 0.4 s (its run time spread evenly).
    assert np.isinf(a[at(0.15)]) and a[at(0.3)] == 8.0 and a[at(0.45)] == 6.0
