"""Reports: the files a user gets, identical tables from the same store, and a real browser's view of index.html."""
from __future__ import annotations

import filecmp
import json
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
    names = sorted(p.name for p in (a / "tables").glob("*.csv"))
    assert names == sorted(p.name for p in (b / "tables").glob("*.csv"))
    for n in names:
        if n.startswith("what-ran-environment"):  # when and with which executor: the one table that must differ
            continue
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


def test_vector_figures_and_latex_tables(store, tmp_path):
    import re

    import pandas as pd

    from planbench.cli import main

    out = tmp_path / "vec"
    assert main(["report", str(store), "-o", str(out), "--format", "svg,pdf", "--dpi", "72"]) == 0
    figs = sorted(p.name for p in (out / "figures").iterdir() if p.suffix != ".csv")  # each figure's data: its .csv
    assert not any(n.endswith(".png") for n in figs)
    stems = {n.rsplit(".", 1)[0] for n in figs}
    assert figs == sorted([f"{s}.svg" for s in stems] + [f"{s}.pdf" for s in stems]) and len(stems) == 4
    assert all((out / "figures" / f"{s}.csv").is_file() for s in stems)
    for s in stems:
        assert (out / "figures" / f"{s}.pdf").read_bytes().startswith(b"%PDF-")
        svg = (out / "figures" / f"{s}.svg").read_text()
        assert "<svg" in svg and "<path" in svg and "<text" in svg  # vector, text kept as text
    page = (out / "index.html").read_text()
    assert page.count("data:image/svg+xml;base64,") == 4
    csvs = sorted((out / "tables").glob("*.csv"))
    assert csvs and sorted(p.stem for p in (out / "tables").glob("*.tex")) == [p.stem for p in csvs]
    for csv in csvs:
        tex = csv.with_suffix(".tex").read_text()
        body = tex[tex.index(r"\begin{tabular}"):tex.index(r"\end{tabular}")]
        assert tex.count(r"\begin{tabular}") == 1 and r"\begin{table}" in tex and rf"\label{{tab:{csv.stem}}}" in tex
        assert body.index(r"\toprule") < body.index(r"\midrule") < body.index(r"\bottomrule")
        rows = body.split(r"\midrule")[1].split(r"\bottomrule")[0].strip().splitlines()
        df = pd.read_csv(csv)
        assert len(rows) == len(df) and all(r.rstrip().endswith(r"\\") for r in rows)
        assert all(r.count(" & ") == len(df.columns) - 1 for r in rows)  # no unescaped & inside a cell
        assert not re.search(r"(?<!\\)[%_#$]", body)  # every special character escaped
    metrics = (out / "tables" / "comparison-map-1-metrics.tex").read_text()
    assert r"gap \%" in metrics and "Alg.5 NMS-EACO" in metrics
    paper = (out / "tables" / "comparison-map-1-vs-paper.tex").read_text()
    assert "best (paper)" in paper and "56.52" in paper  # the paper's numbers beside ours


def test_latex_escapes_labels_and_formats_numbers():
    import pandas as pd

    from planbench.report.latex import latex_table

    df = pd.DataFrame({"algorithm": ["A & B_1 50% $x$", "C#"], "mean": [42.18349, -1e-9], "p (Holm)": [4.2e-6, 0.0123]})
    tex = latex_table(df, "Caption with 5% & _", "t-1")
    assert r"A \& B\_1 50\% \$x\$ & 42.18 & 4.20e-06 \\" in tex
    assert r"C\# & 0.00 & 0.012 \\" in tex  # no negative zero; p-values keep their magnitude
    assert r"\caption{Caption with 5\% \& \_}" in tex and r"\begin{tabular}{lrr}" in tex


def test_numbers_p_values_units_and_no_negative_zero():
    from planbench.report.numbers import fmt_value

    assert fmt_value(4e-6, "p") == "4.00e-06" and fmt_value(0.0005642, "p (Holm)") == "5.64e-04"
    assert fmt_value(0.0123, "p") == "0.012" and fmt_value(0.0, "p") == "0" and fmt_value(1.0, "p") == "1.000"
    assert fmt_value(-1e-9, "gap %") == "0.00" and fmt_value(-0.0001, "gap %", decimals=3) == "-0.0001"
    assert fmt_value(-0.0000004, "gap %", decimals=3) == "0.000" and fmt_value(float("nan")) == "-"
    assert fmt_value(12.345) == "12.35" and fmt_value(7) == "7"


def test_results_prints_planning_time_in_ms(store, capsys):
    from planbench.cli import main
    from planbench.harness import aggregate_table, load_runs

    assert main(["results", str(store)]) == 0
    lines = capsys.readouterr().out.splitlines()
    head = lines[0].split()
    # ... median ms, cpu ms (CPU beside wall), smoother ms, then peak MB and expanded (issue 26)
    assert head[-9:] == ["median", "ms", "cpu", "ms", "smoother", "ms", "peak", "MB", "expanded"] and "s" not in head
    agg = aggregate_table(load_runs(store))
    printed = [float(ln.split()[-5]) for ln in lines[1:]]
    assert printed == pytest.approx(list(agg["median_time_s"] * 1e3), abs=1e-3)
    smoother = [ln.split()[-3] for ln in lines[1:]]
    from planbench.cli.campaign import _fmt

    assert smoother == [_fmt(v * 1e3) for v in agg["median_smoother_time_s"]]
    assert not any(" -0.000" in ln for ln in lines)


def test_report_keeps_user_files_and_refuses_a_foreign_folder(store, tmp_path):
    import json

    from planbench.cli import main

    out = tmp_path / "mine"
    user = {"notes.txt": "my notes", "figures/mine.png": "not a figure of planbench", "tables/mine.csv": "a,b\n1,2\n"}
    for rel, text in user.items():
        (out / rel).parent.mkdir(parents=True, exist_ok=True)
        (out / rel).write_text(text)
    assert main(["report", str(store), "-o", str(out)]) == 2  # not empty, no manifest: refused, nothing written
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file()) == sorted(user)
    assert main(["report", str(store), "-o", str(out), "--force"]) == 0
    manifest = json.loads((out / ".planbench-report.json").read_text())["files"]
    assert "report.md" in manifest and "figures/comparison-map-1-paths.png" in manifest
    assert not set(user) & set(manifest)
    # A rerun (no --force: the folder now holds our manifest) in other formats replaces only our own files.
    assert main(["report", str(store), "-o", str(out), "--format", "svg"]) == 0
    for rel, text in user.items():
        assert (out / rel).read_text() == text
    assert not (out / "figures" / "comparison-map-1-paths.png").exists() and (out / "figures" / "comparison-map-1-paths.svg").exists()
    # A user's file that collides with a name the report would write is refused, not overwritten.
    (out / "figures" / "comparison-map-1-paths.pdf").write_text("my own pdf")
    assert main(["report", str(store), "-o", str(out), "--format", "svg,pdf"]) == 2
    assert (out / "figures" / "comparison-map-1-paths.pdf").read_text() == "my own pdf"
    for rel, text in user.items():
        assert (out / rel).read_text() == text


def test_report_folder_claims_and_refuses():
    import tempfile

    from planbench.errors import ReportError
    from planbench.report.output import ReportFolder, ReportOptions

    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        (root / "keep.txt").write_text("k")
        with pytest.raises(ReportError, match="holds no earlier planbench report"):
            ReportFolder.open(root)
        f = ReportFolder.open(root, force=True)
        with pytest.raises(ReportError, match="not written by planbench report"):
            ReportFolder(root, force=False).claim("keep.txt")
        f.claim("report.md").write_text("r")
        f.finish()
        g = ReportFolder.open(root)  # our manifest: accepted without --force
        assert g.previous == {"report.md"}
        g.finish()  # wrote nothing this time: our stale report.md goes, the user's file stays
        assert sorted(p.name for p in root.iterdir()) == [".planbench-report.json", "figures", "keep.txt", "tables"]
    with pytest.raises(ReportError, match="not one of png, svg, pdf"):
        ReportOptions(("gif",))
    with pytest.raises(ReportError, match="--dpi"):
        ReportOptions(("png",), 0)


def test_figures_share_one_palette_and_mark_single_runs(tmp_path):
    import matplotlib.colors as mcolors
    import pandas as pd

    from planbench.core.gridmap import GridMap
    from planbench.report import figures

    labels = ["multi", "det", "twin"]
    style = figures.FigureStyle(("svg",), 72, figures.make_palette(labels))
    rows = []
    for seed in range(3):
        rows += [{"key": f"m{seed}", "label": "multi", "iteration": i + 1, "best": b, "time_s": 0.1 * (i + 1)}
                 for i, b in enumerate([12.0 - seed, 10.0, 9.0])]
    rows.append({"key": "d0", "label": "det", "iteration": 1, "best": 8.0, "time_s": 0.01})
    hist = pd.DataFrame(rows).assign(experiment="e", map="m", seed=0)
    svg = figures.convergence(hist, "c", tmp_path / "conv", style)[0].read_text()
    assert "det (1 run)" in svg and "multi (1 run)" not in svg
    hexes = {label: mcolors.to_hex(style.color(label)) for label in labels}
    assert hexes["multi"] in svg and hexes["det"] in svg
    grid = GridMap(np.zeros((6, 6), bool))
    cells = [[0, 0], [1, 1], [2, 2], [3, 3], [4, 4], [5, 5]]
    runs = pd.DataFrame({"label": ["det", "twin"], "valid": [True, True], "length": [7.07, 7.07],
                         "path": [json.dumps(cells)] * 2, "start_x": 0, "start_y": 0, "goal_x": 5, "goal_y": 5})
    svg = figures.best_paths(runs, grid, "p", tmp_path / "paths", style=style)[0].read_text()
    assert "twin: 7.07 (same path as det)" in svg and hexes["det"] in svg and hexes["twin"] in svg
    assert "x (cells)" in svg and "y (cells)" in svg


def test_offset_polyline_shifts_sideways():
    from planbench.plot import offset_polyline

    line = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])
    shifted = offset_polyline(line, 0.1)
    np.testing.assert_allclose(shifted[0], [0.0, 0.1])
    np.testing.assert_allclose(shifted[-1], [1.9, 2.0])
    np.testing.assert_allclose(shifted[1], [1.9, 0.1])  # the mitred corner keeps both legs 0.1 away


@pytest.mark.parametrize("name", ["paper", "head-to-head"])
def test_committed_reports_carry_their_manifest(name):
    """`make report` rewrites reports/NAME/: the manifest there lets it replace its own files without --force."""
    from planbench.report.output import read_manifest

    root = Path(__file__).resolve().parents[1] / "reports" / name
    files = read_manifest(root)
    present = sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.is_file() and p.name != ".planbench-report.json")
    assert files is not None and sorted(files) == present and "report.md" in files


_FORKED_FIGURES = r"""
import filecmp, os, sys
from pathlib import Path
from planbench.plot import _pyplot
from planbench.report import build_report, figures, render

store, tmp = Path(sys.argv[1]), Path(sys.argv[2])
assert render._can_fork()  # a process of its own: nothing else's threads keep it from forking
forks = []
real_fork = os.fork
def counted_fork():
    pid = real_fork()
    if pid:
        forks.append(pid)
    return pid
os.fork = counted_fork
forked = build_report(store, tmp / "forked")
assert len(forks) == 4, forks  # every figure of the report was written by a child
os.environ[render.SERIAL_VAR] = "1"
serial = build_report(store, tmp / "serial")
assert len(forks) == 4
del os.environ[render.SERIAL_VAR]
names = sorted(p.name for p in (serial / "figures").iterdir())
match, mismatch, errors = filecmp.cmpfiles(forked / "figures", serial / "figures", names, shallow=False)
assert len(names) == 8 and len(match) == 8 and not mismatch and not errors  # 4 figures and their data (.csv)
assert (forked / "index.html").read_text() == (serial / "index.html").read_text()

plt = _pyplot()
try:
    with render.parallel_figures(plt.close):
        fig, ax = plt.subplots()
        ax.plot([0, 1], [0, 1])
        figures._save(fig, tmp / "no-such-folder" / "f", figures.FigureStyle())
        fig2, ax2 = plt.subplots()
        ax2.plot([1, 0])
        (tmp / "ok").mkdir()
        assert figures._save(fig2, tmp / "ok" / "g", figures.FigureStyle()) == [tmp / "ok" / "g.png"]
except FileNotFoundError as exc:
    assert "no-such-folder" in str(exc)
else:
    raise AssertionError("the failed save was not raised")
assert len(forks) == 6  # both saves went to children; the failed one was redone here and raised
assert (tmp / "ok" / "g.png").read_bytes().startswith(b"\x89PNG")
assert not plt.get_fignums()  # every figure closed, the failed one too
print("ok")
"""


def test_figures_written_by_forked_children_are_the_inline_bytes_and_failures_are_real(store, tmp_path):
    """A report's figures are rasterised in forked children (report.render); the files equal a serial report's
    byte for byte, and a save that fails in a child is redone here, so the user sees the real error. In a process
    of its own, as a user's `planbench report` (threads other tests leave behind would make every save inline)."""
    r = subprocess.run([sys.executable, "-c", _FORKED_FIGURES, str(store), str(tmp_path)], capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr[-3000:]
