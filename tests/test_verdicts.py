"""Verdicts you can quote: directions from signed ranks, two questions apart, power floors, ties, one gap definition."""
from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from planbench.report import suite_stats
from tests.test_suite_stats import _runs

NAN = np.nan


def _exact_but_failing(n: int = 120, failed: int = 54) -> pd.DataFrame:
    """A planner exact where it succeeds but failing on ``failed`` of ``n`` problems against one always 2 cells longer."""
    opt = np.arange(20.0, 20.0 + n)
    exact = opt.copy()
    exact[np.arange(n) % n < failed] = NAN  # the first 45 %
    return pd.DataFrame({"exact": exact, "long": opt + 2.0}, index=[f"p{i}" for i in range(n)])


def test_failure_penalised_and_both_solved_verdicts_answer_two_questions():
    t = suite_stats.wilcoxon_table(_runs(_exact_but_failing()), "exact")
    length = t[t["metric"] == "length"].set_index("question")
    pen, both = length.loc["failures penalised"], length.loc["both solved"]
    # Counts favour "exact" (66 problems lower against 54), the signed ranks do not: the 54 failures are the largest.
    assert (pen["reference lower"], pen["other lower"]) == (66, 54)
    assert (pen["R+"], pen["R-"]) == (66 * 33.5, 54 * 93.5)
    assert pen["p (Holm)"] < 0.05 and pen["p"] == pytest.approx(stats.wilcoxon(np.r_[np.full(66, 2.0), np.full(54, -5.0)]).pvalue)
    assert pen["verdict"].startswith("exact: longer (R+ = 2211, R- = 5049) over all problems")
    assert "(54 unsolved by exact), significant" in pen["verdict"]
    assert (both["problems"], both["R+"], both["R-"], both["Hodges-Lehmann"]) == (66, 2211.0, 0.0, 2.0)
    assert both["p (Holm)"] < 0.05 and both["verdict"].startswith("exact: shorter (R+ = 2211, R- = 0) on the problems both")
    text = suite_stats.wilcoxon_sentence(t, "exact")
    assert "both solved: length on the problems both solved): exact is significantly shorter than long" in text
    assert "failures penalised: length over all problems" in text and "exact is significantly longer than long" in text


def test_direction_comes_from_rank_sums_not_win_counts():
    # ref lower on 6 problems by 0.1, higher on 4 by 5: more wins, but the signed ranks say it is longer.
    base = np.arange(10.0, 20.0)
    d = np.r_[np.full(6, 0.1), np.full(4, -5.0)]
    row = suite_stats.wilcoxon_table(_runs(pd.DataFrame({"ref": base, "o": base + d})), "ref") \
        .set_index(["metric", "question"]).loc[("length", "both solved")]
    assert (row["reference lower"], row["other lower"]) == (6, 4)
    assert (row["R+"], row["R-"]) == (21.0, 34.0)  # ranks 1-6 against 7-10
    assert row["verdict"].startswith("ref: longer (R+ = 21, R- = 34)")
    walsh = [(d[i] + d[j]) / 2 for i in range(10) for j in range(i, 10)]
    assert row["Hodges-Lehmann"] == pytest.approx(np.median(walsh))


def test_power_floor_is_stated_when_no_test_can_reach_alpha():
    # 6 problems, 7 comparisons: the exact test's smallest two-sided p is 2/2^6, times 7 after Holm = 0.219.
    base = np.arange(10.0, 16.0)
    lengths = pd.DataFrame({"ref": base, **{f"o{k}": base + 1.0 + 0.1 * k for k in range(7)}})
    t = suite_stats.wilcoxon_table(_runs(lengths), "ref")
    rows = t[(t["metric"] == "length") & (t["question"] == "both solved")]
    assert rows["min p (Holm)"].tolist() == pytest.approx([7 * 2 / 64] * 7)
    assert (rows["p (Holm)"] >= 0.2).all()
    text = suite_stats.wilcoxon_sentence(t, "ref")
    assert "with at most 6 non-tied problems and 7 Holm-corrected comparisons no p-value can fall below 0.219" in text
    # With 12 problems the floor (7 * 2 / 4096) is below alpha: no note.
    base = np.arange(10.0, 22.0)
    more = pd.DataFrame({"ref": base, **{f"o{k}": base + 1.0 + 0.1 * k for k in range(7)}})
    assert "no p-value can fall below" not in suite_stats.wilcoxon_sentence(suite_stats.wilcoxon_table(_runs(more), "ref"), "ref")


def _full(rows: list[dict]) -> pd.DataFrame:
    """Tidy runs with every column the aggregate and the report tables read (defaults for the unset ones)."""
    base = {"experiment": "e", "map": "m", "grid": "m", "corner": "no-cut", "start_y": 0, "goal_x": 9, "goal_y": 9,
            "planner": "aco", "seed": 0, "turns": 2.0, "convergence_generation": 3.0, "time_s": 0.01, "smoother": None,
            "smoothed_valid": NAN, "smoothed_length": NAN, "smoothed_max_curvature": NAN, "smoothed_time_s": NAN,
            "history": None, "history_time": None, "info": "{}", "heading_change": 1.0, "min_turn_radius": 0.0,
            "max_curvature": np.inf, "path": None, "smoothed_path": None, "smoothed_turns": NAN,
            "smoothed_min_turn_radius": NAN, "smoothed_heading_change": NAN}
    out = pd.DataFrame([{**base, **r} for r in rows])
    if "continuous_optimum" not in out and "optimum" in out:  # the headline gap's reference (here: the grid's)
        out["continuous_optimum"] = out["optimum"]
    out["problem"] = out["start_x"].map(lambda i: f"m#{i}")
    out["key"] = [f"k{i}" for i in range(len(out))]
    return out


def test_mean_gap_is_problem_weighted_and_best_gap_never_above_it():
    from planbench.harness.results import aggregate_table, suite_table
    from planbench.metrics import gap_summary

    # p0: 4 exact runs; p1: one run 30 % long, three failures. Runs-weighted 6 %, problem-weighted 15 %.
    rows = [{"label": "A", "start_x": 0, "valid": True, "length": 10.0, "optimum": 10.0, "seed": k} for k in range(4)]
    rows += [{"label": "A", "start_x": 1, "valid": k == 0, "length": 13.0 if k == 0 else NAN, "optimum": 10.0, "seed": k}
             for k in range(4)]
    runs = _full(rows)
    agg = aggregate_table(runs).iloc[0]
    assert agg["gap_to_optimum"] == pytest.approx(15.0) and agg["best_gap_pct"] == pytest.approx(15.0)
    assert agg["best_gap_pct"] <= agg["gap_to_optimum"]
    assert suite_table(runs).iloc[0]["mean_gap_pct"] == pytest.approx(15.0)
    s = gap_summary([0, 0, 0, 0, 30, NAN, NAN, NAN], ["p0"] * 4 + ["p1"] * 4)
    assert (s.mean_gap, s.best_gap, s.problems_solved) == (15.0, 15.0, 2)
    s = gap_summary([0, 10, 5, 30], ["p0", "p0", "p1", "p1"])
    assert (s.mean_gap, s.best_gap) == (pytest.approx(11.25), pytest.approx(2.5))


def test_ties_within_tolerance_are_ties_in_sentences():
    from planbench.report import tables

    agg = pd.DataFrame({"map": "Map-1", "label": ["NMS-EACO", "ACS", "A*"], "mean_length": [42.18, 42.18 + 1e-12, 44.0],
                        "mean_turns": [3.0, 4.0, 3.0], "mean_convergence_generation": [5.0, 6.0, 7.0],
                        "std_length": [0.0, 0.0, 0.0]})
    lines = tables.orderings(agg, "NMS-EACO")
    assert lines[0] == "Map-1: NMS-EACO lowest mean length: ties (42.18, equal to ACS)"
    assert lines[1] == "Map-1: NMS-EACO lowest mean turns: ties (3.00, equal to A*)"
    assert lines[2] == "Map-1: NMS-EACO lowest mean convergence generation: holds (5.00 vs best other ACS 6.00)"
    rows = [{"label": l, "planner": p, "start_x": 0, "valid": True, "length": L, "optimum": 10.0, "time_s": t}
            for l, p, L, t in (("A*", "astar", 44.53, 0.001), ("NMS-EACO", "nms-eaco", 44.53 + 1e-12, 0.001),
                               ("B", "aco", 40.0, 0.002))]
    text = tables.summary_sentences(_full(rows))[0]
    assert "shortest final mean length: B (40.00; highest A*, NMS-EACO 44.53)" in text
    assert ("fastest to a final path on this machine (median wall ms, smoother included): A*, NMS-EACO (1.0 ms; highest "
            "B 2.0 ms), beyond the runs' spread") in text


def test_convergence_within_one_family_and_turns_across_families_by_heading_change():
    from planbench.report import tables

    rows = []
    for label, planner, n in (("NMS", "nms-eaco", 4), ("ACS", "acs", 4), ("A*", "astar", 4)):
        for k in range(n):
            rows.append({"label": label, "planner": planner, "start_x": 0, "valid": True, "length": 10.0 + k,
                         "optimum": 10.0, "seed": k, "turns": float(k), "convergence_generation": float(k + 1),
                         "heading_change": 0.5 * k})
    t = tables.comparisons(_full(rows), "NMS")
    pairs = set(zip(t["metric"], t["against"]))
    assert ("convergence generation", "ACS") in pairs and ("convergence generation", "A*") not in pairs
    assert ("turns", "ACS") in pairs and ("turns", "A*") not in pairs
    assert ("heading change", "A*") in pairs and ("heading change", "ACS") not in pairs
    assert {("length", "ACS"), ("length", "A*")} <= pairs


def test_mann_whitney_verdict_states_success_and_power():
    from planbench.report import tables

    rows = [{"label": "ref", "planner": "nms-eaco", "start_x": 0, "valid": k < 3, "length": 10.0 if k < 3 else NAN,
             "optimum": 10.0, "seed": k} for k in range(12)]
    rows += [{"label": "o", "planner": "aco", "start_x": 0, "valid": True, "length": 12.0 + 0.1 * k, "optimum": 10.0,
              "seed": k} for k in range(12)]
    t = tables.comparisons(_full(rows), "ref").set_index("metric")
    v = t.loc["length", "verdict"]
    assert v.startswith("ref: shorter") and v.endswith("; valid runs only: ref solved 3 of 12, o 12 of 12")
    assert t.loc["length", "min p (Holm)"] == pytest.approx(2 / 455)  # 2 / C(15, 3): complete separation
    few = [{"label": l, "planner": "aco", "start_x": 0, "valid": True, "length": 10.0 + k + (l == "o"), "optimum": 10.0,
            "seed": k} for l in ("ref", "o") for k in range(2)]
    v = tables.comparisons(_full(few), "ref").set_index("metric").loc["length", "verdict"]
    assert "(with 2 and 2 runs no Holm p can fall below 0.333)" in v


def test_final_paths_are_timed_with_their_smoother_and_ranked_when_drivable():
    from planbench.report import tables

    rows = [{"label": "A* + rs", "planner": "astar", "start_x": 0, "valid": True, "length": 12.0, "optimum": 10.0,
             "time_s": 0.0002, "smoother": "rs-shortcut", "smoothed_valid": 1, "smoothed_length": 12.5,
             "smoothed_time_s": 0.0180, "smoothed_min_turn_radius": 2.0, "smoothed_turns": 2.0},
            {"label": "A*", "planner": "astar", "start_x": 0, "valid": True, "length": 12.0, "optimum": 10.0,
             "time_s": 0.0001, "min_turn_radius": 0.0},
            {"label": "hybrid", "planner": "hybrid-astar", "start_x": 0, "valid": True, "length": 13.0, "optimum": 10.0,
             "time_s": 0.0100, "min_turn_radius": 1.6}]
    runs = _full(rows)
    d = tables.drivability(runs, 1.5).set_index("algorithm")
    assert d.loc["A* + rs", "median ms"] == pytest.approx(18.2) and d.loc["A* + rs", "median smoother ms"] == pytest.approx(18.0)
    assert d.loc["A*", "median smoother ms"] == 0.0 and d.loc["A*", "drivable (r = 1.5)"] == 0.0
    text = tables.summary_sentences(runs, 1.5)[0]
    # A* is fastest overall but never drivable: the drivable ranking leaves it out; rs-shortcut's 18 ms count.
    assert ("fastest to a drivable final path on this machine (median wall ms, smoother included): hybrid (10.0 ms; "
            "highest A* + rs 18.2 ms), beyond the runs' spread") in text
    assert "shortest drivable final mean length: A* + rs (12.50; highest hybrid 13.00)" in text
    from planbench.harness.results import aggregate_table

    agg = aggregate_table(runs).set_index("label")
    assert agg.loc["A* + rs", "median_time_s"] == pytest.approx(0.0182)
    assert agg.loc["A* + rs", "median_smoother_time_s"] == pytest.approx(0.018)


def test_figures_show_a_problem_every_planner_solved_and_name_the_absent(tmp_path, monkeypatch):
    from planbench.errors import ReportError
    from planbench.report import build, figures
    from planbench.core.gridmap import GridMap

    rows = [{"label": l, "start_x": i, "valid": not (l == "B" and i == 2), "length": 10.0 + i, "optimum": 10.0 + i,
             "path": "[[0, 0], [1, 1]]"} for l in ("A", "B") for i in range(3)]
    runs = _full(rows)
    assert build.shown_problem(runs) == ("m#1", "the longest problem every planner solved")
    assert build.shown_problem(runs, "m#2") == ("m#2", "chosen in the spec or with --show")
    with pytest.raises(ReportError, match="no such problem"):
        build.shown_problem(runs, "m#9")
    assert build._pick({"show": {"m": "m#0"}}, "m", ()) == "m#0" and build._pick({}, "m", ("m#2",)) == "m#2"
    drawn = {}
    monkeypatch.setattr(figures, "_save", lambda fig, out, style: drawn.setdefault("fig", fig) and [out])
    shown = runs[runs["problem"] == "m#2"]
    figures.best_paths(shown, GridMap(np.zeros((3, 3), bool)), "t", tmp_path / "p")
    legend = [t.get_text() for t in drawn["fig"].axes[0].get_legend().get_texts()]
    assert "B: no valid path here" in legend and any(t.startswith("A: 12.00") for t in legend)
    assert build._absent_note(shown) == " No valid path on this problem: B."


def test_formats_read_as_they_should():
    from planbench.cli.campaign import _fmt
    from planbench.report import tables
    from planbench.report.build import inline_html

    assert _fmt(float("nan")) == "-" and _fmt(1.23456) == "1.235"
    assert inline_html("corner rule `no-cut` & <b>") == "corner rule <code>no-cut</code> &amp; &lt;b&gt;"
    suite = pd.DataFrame({"experiment": "e", "label": ["A"], "problems": [3], "runs": [3], "success_rate": [1.0],
                          "mean_gap_pct": [1.0], "median_gap_pct": [1.0], "mean_rank": [1.0], "median_time_s": [0.002]})
    t = tables.suite_rows(suite)
    assert list(t.columns) == ["algorithm", "problems", "runs", "success", "problems solved", "mean gap %",
                               "median gap %", "gap on common problems %", "grid gap %", "mean rank", "median ms"]
    assert t["median ms"].tolist() == [2.0]


NUMBER = re.compile(r"(?<![\w.#+\-])(-?\d+(?:\.\d+)?(?:e[-+]?\d+)?)(\s?%)?(?![\w#])")


def _table_values(folder) -> list[float]:
    """Every number of the report's CSV tables (numeric cells and cells that parse as one)."""
    values = []
    for csv in (folder / "tables").glob("*.csv"):
        for col in pd.read_csv(csv).items():
            for v in col[1]:
                try:
                    f = float(v)
                except (TypeError, ValueError):
                    continue
                if np.isfinite(f):
                    values.append(f)
    return values


def _matches(token: str, percent: bool, values: list[float]) -> bool:
    """Whether a quoted number is some table value as printed (fixed decimals, %g, or a share as a percentage)."""
    decimals = len(token.split(".")[1].split("e")[0]) if "." in token else 0
    sci = "e" in token
    for v in values:
        for x in ((v, 100.0 * v) if percent else (v,)):
            shown = f"{x:.2g}" if sci else f"{x:.{decimals}f}"
            if shown == token or (sci and float(shown) == float(token)):
                return True
    return False


def test_every_number_in_the_report_sentences_is_in_its_own_tables(tmp_path):
    from planbench import registry
    from planbench.harness import SerialExecutor, load_spec, run_campaign
    from planbench.report import build_report
    from planbench.report.stats import ALPHA
    from tests.test_problems import ROOT, _scen_campaign

    spec_path = _scen_campaign(tmp_path)
    spec_path.write_text(spec_path.read_text()
                         + '[[experiments.planners]]\nname = "aco"\nruns = 2\nparams = { iterations = 4, ants = 6 }\n'
                         + '[[experiments]]\nname = "single"\nsummary = true\nruns = 3\n'
                         + f'[[experiments.maps]]\nfile = "{ROOT / "maps" / "map1.txt"}"\nstart = [0, 0]\ngoal = [29, 29]\n'
                         + '[[experiments.planners]]\nname = "astar"\nruns = 1\n'
                         + '[[experiments.planners]]\nname = "thetastar"\nruns = 1\nsmoother = "bspline"\n'
                         + '[[experiments.planners]]\nname = "aco"\nparams = { iterations = 5, ants = 10 }\n')
    reg = registry()
    run_campaign(load_spec(spec_path, reg), tmp_path / "s.sqlite", SerialExecutor(), reg, quiet=True)
    out = build_report(tmp_path / "s.sqlite", tmp_path / "rep")
    md = (out / "report.md").read_text()
    sentences = [line[2:] for line in md.splitlines() if line.startswith("- ")]
    assert len(sentences) >= 6
    values = _table_values(out)
    planners = 4  # counts of planners ("1st of 3") are counts, not measurements
    checked, missing = 0, []
    for s in sentences:
        for m in NUMBER.finditer(s):
            token, percent = m.group(1), bool(m.group(2))
            if not percent and "." not in token and "e" not in token and 0 <= int(token) <= planners:
                continue
            if float(token) == ALPHA:
                continue
            checked += 1
            if not _matches(token, percent, values):
                missing.append((token, s[:120]))
    assert checked >= 20 and missing == []
    # A multi-problem entry is compared paired by problem, never by a run-pooled Mann-Whitney test.
    entry_tests = pd.read_csv(out / "tables" / "scen-map3-tests.csv")
    assert "U" not in entry_tests and set(entry_tests["question"]) == {"both solved", "failures penalised"}
    assert "U" in pd.read_csv(out / "tables" / "single-map1-tests.csv")  # one problem: runs compared directly
    # Captions of a user's own report carry no paper references (no paper_table in this spec).
    assert "the paper's Fig" not in md and "Figs. 5" not in md
    assert "<code>no-cut</code>" in (out / "index.html").read_text()


def test_readings_table_comes_from_the_planners_declarations():
    import dataclasses

    from planbench import readings_of, registry
    from planbench.report.provenance import readings_table

    reg = registry()

    def record(planner, **overrides):
        params = dataclasses.asdict(reg.planner(planner).configure(overrides).params)
        return {"planner": planner, "params": params}

    records = {("e", "NMS-EACO"): record("nms-eaco"), ("e", "NMS-EACO (right-angle)"): record("nms-eaco", max_turn="right-angle"),
               ("e", "ACO"): record("aco"), ("e", "ACS"): record("acs"), ("e", "A*"): record("astar")}
    t = readings_table(records).set_index("reading")
    assert t.loc["turn limit of Eq. 12", "entries"] == ("max_turn = strict: NMS-EACO; max_turn = right-angle (another reading than "
                                                         "ours): NMS-EACO (right-angle)")
    assert t.loc["u of Eq. 6", "entries"] == "u_mode = exponent: NMS-EACO, NMS-EACO (right-angle)"  # not ACO: no Eq. 6 there
    assert t.loc["pheromone exponent alpha (Eq. 1)", "entries"] == "alpha = 1.0: NMS-EACO, NMS-EACO (right-angle), ACO"
    assert t.loc["epsilon of Eq. 5", "entries"] == "epsilon = 0.3: NMS-EACO, NMS-EACO (right-angle)"
    assert "ACS" not in " ".join(t["entries"]) and "A*" not in " ".join(t["entries"])
    # Every declared reading names a real parameter (and switch) of its planner: code and report cannot drift.
    for name in ("aco", "nms-eaco"):
        fields = {f.name for f in dataclasses.fields(reg.planner(name).Params)}
        for r in readings_of(reg.planner(name)):
            assert r.param in fields and (r.when is None or r.when in fields)
    assert len(readings_of(reg.planner("nms-eaco"))) == 11 and readings_of(reg.planner("acs")) == ()


def test_entries_that_deadlock_are_flagged_with_what_ran():
    from planbench.report.build import _deadlock_flags

    agg = pd.DataFrame({"label": ["MMAS", "NMS-EACO", "A*"], "deadlock_rate": [0.96, 0.4, NAN]})
    records = {("e", "MMAS"): {"params": {"preset": "source"}}, ("e", "NMS-EACO"): {"params": {}}}
    lines = _deadlock_flags("e", agg, records, paper=True)
    assert len(lines) == 1 and lines[0].startswith("MMAS: deadlock rate 0.96 (at least 0.9 of its launched ants got stuck): "
                                                   "this configuration does not work on this map")
    assert "the paper's comparison publishes no settings for it" in lines[0] and '`preset = "grid"`' in lines[0]
    assert _deadlock_flags("e", agg.assign(deadlock_rate=[0.89, 0.4, NAN]), records, paper=True) == []


def test_pairwise_tests_of_a_head_to_head_compare_final_paths():
    from planbench.report import tables

    rows = [{"label": "A* + B-spline", "planner": "astar", "start_x": 0, "valid": True, "length": 12.0, "optimum": 10.0,
             "seed": k, "time_s": 0.0002, "smoother": "bspline", "smoothed_valid": int(k != 3), "smoothed_length": 11.0,
             "smoothed_time_s": 0.015, "smoothed_turns": 1.0, "smoothed_heading_change": 0.8} for k in range(4)]
    final = tables.as_final(_full(rows))
    assert final["length"].tolist()[:3] == [11.0] * 3 and final["valid"].tolist() == [True, True, True, False]
    assert final["time_s"].tolist() == pytest.approx([0.0152] * 4) and final["turns"].tolist()[0] == 1.0
