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
