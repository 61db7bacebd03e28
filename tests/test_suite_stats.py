"""Across-problems statistics (issue 11, items 4-5): performance profiles, Moving AI buckets, Wilcoxon paired by problem."""
from __future__ import annotations

import shutil

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from planbench.report import buckets, profiles, suite_stats, tables
from planbench.report.figures import FigureStyle
from planbench.report.stats import holm
from tests.test_problems import ROOT, _scen_campaign

NAN = np.nan
# p4 is solved by nobody; C solves only p2.
HAND = pd.DataFrame({"A": [10.0, 10.0, 20.0, NAN], "B": [12.0, 10.0, 18.0, NAN], "C": [NAN, 15.0, NAN, NAN]},
                    index=["p1", "p2", "p3", "p4"])


def _runs(lengths: pd.DataFrame, optimum: pd.Series | None = None, runs: int = 1, seed: int = 0) -> pd.DataFrame:
    """Tidy runs for a problems x labels matrix of lengths (NaN: failed), ``runs`` per cell with a small jitter."""
    rng = np.random.default_rng(seed)
    rows = []
    for i, (pid, row) in enumerate(lengths.iterrows()):
        for label, length in row.items():
            for k in range(runs):
                jitter = rng.uniform(0, 0.5) if runs > 1 else 0.0
                ok = np.isfinite(length)
                rows.append({"experiment": "e", "map": "m", "grid": "m", "corner": "no-cut", "start_x": i, "start_y": 0, "goal_x": 9,
                             "goal_y": 9, "label": label, "seed": k, "valid": bool(ok),
                             "length": length + jitter if ok else NAN,
                             "optimum": float(optimum[pid]) if optimum is not None else NAN,
                             # the headline gap's reference; here the grid's (the bucket rules are what is tested)
                             "continuous_optimum": float(optimum[pid]) if optimum is not None else NAN,
                             "time_s": float(rng.uniform(1e-4, 1e-2))})
    return pd.DataFrame(rows)


def test_profile_equals_a_hand_computation():
    # ratios: p1 A 1, B 1.2; p2 A 1, B 1, C 1.5; p3 A 20/18, B 1; unsolved (and p4 for all) never within
    rho = profiles.performance_profile(HAND, [1.0, 1.15, 1.2, 1.5, 10.0])
    assert rho["A"].tolist() == pytest.approx([0.5, 0.75, 0.75, 0.75, 0.75])
    assert rho["B"].tolist() == pytest.approx([0.5, 0.5, 0.75, 0.75, 0.75])
    assert rho["C"].tolist() == pytest.approx([0.0, 0.0, 0.0, 0.25, 0.25])
    grid = profiles.tau_grid(profiles.performance_ratios(HAND))
    assert grid.tolist() == pytest.approx([1.0, 20 / 18, 1.2, 1.5, 1.5 * profiles.TAU_MARGIN])
    text = profiles.profile_sentence(HAND, HAND * 1e-3, "C")
    assert "A, B have the best length on the most problems (50%)" in text
    assert "C is within 1.05x the best length on 0% of the problems" in text
    # inf (suite_stats.length_matrix's "never solved") is the same as NaN
    assert profiles.performance_profile(HAND.fillna(np.inf), grid).equals(profiles.performance_profile(HAND, grid))


def test_a_planner_best_everywhere_has_rho_one_at_tau_one():
    m = pd.DataFrame({"best": [1.0, 2.0, 3.0], "other": [1.5, 2.5, NAN], "third": [1.0, 4.0, 3.3]})
    rho = profiles.performance_profile(m)
    assert rho["best"].iloc[0] == 1.0 and (rho["best"] == 1.0).all()
    assert rho["other"].iloc[-1] == pytest.approx(2 / 3)  # the right end is the share solved
    assert rho["third"].iloc[0] == pytest.approx(1 / 3)  # a tie with the best counts for both
    assert (np.diff(rho.to_numpy(), axis=0) >= 0).all()  # non-decreasing in tau


def test_profile_figure_draws_the_profile(tmp_path, monkeypatch):
    from planbench.report import figures

    drawn = {}
    monkeypatch.setattr(figures, "_save", lambda fig, out, style: drawn.setdefault("fig", fig) and [out])
    time = HAND * 1e-3
    profiles.profile_figure(HAND, time, "t", tmp_path / "p", FigureStyle())
    left, right = drawn["fig"].axes[:2]
    for ax, m in ((left, HAND), (right, time)):
        rho = profiles.performance_profile(m)
        for line, label in zip(ax.get_lines(), rho.columns):
            assert np.asarray(line.get_ydata()).tolist() == pytest.approx(rho[label].tolist())
            assert np.asarray(line.get_xdata()).tolist() == pytest.approx(rho.index.tolist())


def test_bucket_rule_matches_moving_ai_scen_files():
    lines = (ROOT / "maps" / "movingai" / "map3.scen").read_text().splitlines()[1:]
    cols = [l.split("\t") for l in lines]
    assert buckets.bucket_of([float(c[8]) for c in cols]).tolist() == [float(c[0]) for c in cols]
    b = buckets.bucket_of([3.99, 4.0, NAN, 0.0, np.inf])
    assert b[:2].tolist() == [0.0, 1.0] and np.isnan(b[2:]).all()


def test_bucket_medians_equal_a_direct_pandas_computation():
    rng = np.random.default_rng(3)
    opt = pd.Series(rng.uniform(8, 40, 14), index=[f"p{i}" for i in range(14)])
    lengths = pd.DataFrame({"X": opt * 1.02, "Y": opt * rng.uniform(1.0, 1.3, 14)})
    lengths.loc["p3", "Y"] = NAN  # never solved: no gap, but its time counts
    runs = _runs(lengths, opt, runs=3)
    got = buckets.bucket_table(runs).set_index(["metric", "bucket", "label"])
    # direct: per-run gap, per (problem, label) mean gap and median time, then median / quartiles per (bucket, label)
    r = runs.assign(gap=100 * (runs["length"] / runs["optimum"] - 1), bucket=np.floor(runs["optimum"] / 4).astype(int))
    pp = r.groupby(["start_x", "label"]).agg(bucket=("bucket", "first"), gap_pct=("gap", "mean"), time_s=("time_s", "median"))
    for metric in ("gap_pct", "time_s"):
        g = pp.dropna(subset=[metric]).groupby(["bucket", "label"])[metric]
        for (b, label), med in g.median().items():
            row = got.loc[(metric, b, label)]
            assert row["median"] == pytest.approx(med)
            assert row["q25"] == pytest.approx(g.quantile(0.25)[(b, label)])
            assert row["q75"] == pytest.approx(g.quantile(0.75)[(b, label)])
            assert row["problems"] == g.size()[(b, label)]
    assert got.xs("time_s")["problems"].sum() == 28 and got.xs("gap_pct")["problems"].sum() == 27


def test_bucket_figure_draws_the_table(tmp_path, monkeypatch):
    from planbench.report import figures

    opt = pd.Series([10.0, 11.0, 21.0, 30.0, 33.0], index=list("abcde"))
    table = buckets.bucket_table(_runs(pd.DataFrame({"X": opt * 1.1, "Y": opt}), opt, runs=2))
    drawn = {}
    monkeypatch.setattr(figures, "_save", lambda fig, out, style: drawn.setdefault("fig", fig) and [out])
    buckets.bucket_figure(table, "t", tmp_path / "b", FigureStyle())
    gap_ax = drawn["fig"].axes[0]
    x = table[(table["metric"] == "gap_pct") & (table["label"] == "X")]
    assert np.asarray(gap_ax.get_lines()[0].get_xdata()).tolist() == x["bucket"].tolist() == [2, 5, 7, 8]
    assert np.asarray(gap_ax.get_lines()[0].get_ydata()).tolist() == pytest.approx(x["median"].tolist())


def test_wilcoxon_equals_scipy_on_the_same_pairs():
    rng = np.random.default_rng(7)
    base = pd.Series(rng.uniform(20, 60, 10), index=[f"p{i}" for i in range(10)])
    lengths = pd.DataFrame({"ref": base, "worse": base + rng.uniform(0.1, 3.0, 10), "mixed": base + rng.normal(0, 1, 10),
                            "same": base})
    runs = _runs(lengths)
    full = suite_stats.wilcoxon_table(runs, "ref")
    t = full[full["question"] == "failures penalised"]  # every problem solved by both: the two questions agree
    length = t[t["metric"] == "length"].set_index("against")
    both = full[(full["question"] == "both solved") & (full["metric"] == "length")].set_index("against")
    assert both[["W", "p", "p (Holm)"]].equals(length[["W", "p", "p (Holm)"]])
    ps = []
    for label in ("worse", "mixed", "same"):
        d = lengths[label].round(9) - lengths["ref"].round(9)
        w, p = (stats.wilcoxon(d).statistic, stats.wilcoxon(d).pvalue) if (d != 0).any() else (0.0, 1.0)  # scipy: 1 too
        assert length.loc[label, "W"] == pytest.approx(w) and length.loc[label, "p"] == pytest.approx(p)
        walsh = [(a + b) / 2 for i, a in enumerate(d) for b in d.iloc[i:]]
        assert both.loc[label, "Hodges-Lehmann"] == pytest.approx(np.median(walsh))
        ps.append(p)
    assert length["p (Holm)"].tolist() == pytest.approx(holm(ps).tolist())
    assert length.loc["worse", "reference lower"] == 10 and length.loc["same", "ties"] == 10
    assert length.loc["worse", "verdict"] == ("ref: shorter (R+ = 55, R- = 0) over all problems, a problem only one of "
                                              "the two solved counting for the solver, significant")
    time = t[t["metric"] == "time"].set_index("against")
    tm = runs.pivot_table(index="start_x", columns="label", values="time_s", aggfunc="median")
    assert time.loc["mixed", "p"] == pytest.approx(stats.wilcoxon(tm["mixed"] - tm["ref"]).pvalue)


def test_wilcoxon_counts_a_problem_only_one_solved_for_the_solver():
    lengths = pd.DataFrame({"ref": [10.0, 11.0, 12.0, 13.0, 14.0, NAN, NAN], "o": [10.5, 10.0, 13.0, NAN, NAN, 9.0, NAN]})
    d = suite_stats.paired_differences(lengths["ref"], lengths["o"])
    big = 2 * 1.0 + 1  # twice the largest difference between two solutions, plus 1
    assert d.tolist() == pytest.approx([0.5, -1.0, 1.0, big, big, -big])  # neither solved the last: left out
    t = suite_stats.wilcoxon_table(_runs(lengths), "ref")
    t = t[t["question"] == "failures penalised"].set_index("metric")
    assert t.loc["length", "p"] == pytest.approx(stats.wilcoxon(d).pvalue)
    assert (t.loc["length", "only reference solved"], t.loc["length", "only other solved"]) == (2, 1)
    assert t.loc["length", "problems"] == 6 and t.loc["length", "solved by both"] == 3


def test_single_run_pairs_point_to_the_test_over_problems():
    lengths = pd.DataFrame({"aco": [20.0], "astar": [19.0]})
    runs = pd.concat([_runs(lengths[["aco"]], runs=8), _runs(lengths[["astar"]])], ignore_index=True)
    runs = runs.assign(turns=3, convergence_generation=1, history_time=None)
    plain = tables.comparisons(runs, "aco")
    assert (plain["verdict"] == "aco: not comparable (too few successful runs)").all()  # single-problem entries: as before
    suite = tables.comparisons(runs, "aco", over_problems=True)
    assert (suite["verdict"] == tables.SINGLE_RUN.format(who="astar")).all()
    # Many runs with fewer than two successes are not a deterministic planner: still "not comparable".
    many = pd.concat([_runs(lengths[["aco"]], runs=8), _runs(lengths[["astar"]], runs=5)], ignore_index=True)
    many = many.assign(turns=3, convergence_generation=1, history_time=None, valid=many["label"] == "aco")
    assert (tables.comparisons(many, "aco", over_problems=True)["verdict"].str.contains("not comparable")).all()


def test_report_writes_profile_buckets_and_wilcoxon_from_the_runs(tmp_path):
    from planbench import registry
    from planbench.harness import SerialExecutor, load_runs, load_spec, run_campaign
    from planbench.report import build_report

    spec_path = _scen_campaign(tmp_path)
    spec_path.write_text(spec_path.read_text() + '[[experiments.planners]]\nname = "aco"\nparams = { iterations = 3, ants = 5 }\n')
    reg = registry()
    run_campaign(load_spec(spec_path, reg), tmp_path / "s.sqlite", SerialExecutor(), reg, quiet=True)
    out = build_report(tmp_path / "s.sqlite", tmp_path / "rep")
    for name in ("critical-difference", "performance-profile", "by-bucket"):
        assert (out / "figures" / f"scen-{name}.png").stat().st_size > 5000
    csv = pd.read_csv(out / "tables" / "scen-wilcoxon.csv")
    csv = csv[csv["question"] == "failures penalised"]
    assert set(csv["against"]) == {"dijkstra", "thetastar", "aco"} and (csv["problems"] == 12).all()
    # Directly from the runs: per-problem mean valid length and median time, astar against each, scipy's test.
    runs = load_runs(tmp_path / "s.sqlite")
    key = ["corner", "start_x", "start_y", "goal_x", "goal_y"]
    solved = runs.groupby(key + ["label"])["valid"].any().unstack()
    # time: the final path's CPU seconds (no smoother here: the planner's), wall where a store has no CPU column
    clock = "cpu_s" if runs["cpu_s"].notna().all() else "time_s"
    mats = {"length": runs.assign(l=runs["length"].where(runs["valid"])).groupby(key + ["label"])["l"].mean().unstack().round(9),
            "time": runs.groupby(key + ["label"])[clock].median().unstack().where(solved)}
    for r in csv.itertuples():
        m = mats[r.metric]
        d = (m[r.against] - m["astar"]).to_numpy()
        both = np.isfinite(d)
        big = 2 * np.abs(d[both]).max() + 1 if both.any() else 1.0
        d = np.where(both, d, np.where(m["astar"].notna(), big, -big))  # aco never solves with 5 ants x 3 iterations
        expect = 1.0 if not (d != 0).any() else stats.wilcoxon(d).pvalue
        assert r.p == pytest.approx(expect, rel=1e-5), (r.metric, r.against)
    assert csv.set_index(["metric", "against"]).loc[("length", "aco"), "only reference solved"] == 12
    text = (out / "report.md").read_text()
    assert "scen-performance-profile.png" in text and "scen-by-bucket.png" in text
    assert "failures penalised: length over all problems, a problem only one of the two solved counting for the " \
           "solver): astar is significantly shorter than aco" in text
    assert ("Performance profiles of the final paths: thetastar has the best length on the most problems (100%); astar "
            "has") in text


def test_deterministic_planners_on_single_problem_entries_are_compared_over_problems(tmp_path):
    from planbench import registry
    from planbench.harness import SerialExecutor, load_spec, run_campaign
    from planbench.report import build_report

    shutil.copy(ROOT / "maps" / "movingai" / "map3.map", tmp_path / "map3.map")
    lines = (ROOT / "maps" / "movingai" / "map3.scen").read_text().splitlines()[1:7]
    maps = "".join(f'[[experiments.maps]]\nfile = "map3.map"\nname = "p{i}"\nstart = [{c[4]}, {c[5]}]\ngoal = [{c[6]}, {c[7]}]\n'
                   for i, c in enumerate(l.split("\t") for l in lines))
    spec = tmp_path / "six.toml"
    spec.write_text('[campaign]\nname = "six"\nruns = 3\n[[experiments]]\nname = "six"\n' + maps +
                    '[[experiments.planners]]\nname = "aco"\nparams = { iterations = 15, ants = 20 }\n'
                    '[[experiments.planners]]\nname = "astar"\nruns = 1\n[[experiments.planners]]\nname = "thetastar"\nruns = 1\n')
    reg = registry()
    run_campaign(load_spec(spec, reg), tmp_path / "s.sqlite", SerialExecutor(), reg, quiet=True)
    out = build_report(tmp_path / "s.sqlite", tmp_path / "rep")
    tests = pd.read_csv(out / "tables" / "six-p0-tests.csv")
    assert list(tests["verdict"][:2]) == [tables.SINGLE_RUN.format(who=w) for w in ("astar", "thetastar")]
    assert not tests["verdict"].str.contains("not comparable").any()
    paired = pd.read_csv(out / "tables" / "six-wilcoxon.csv").set_index(["metric", "question", "against"])
    paired = paired.xs("failures penalised", level="question")
    assert paired.loc[("length", "astar"), "problems"] == 6 and paired.loc[("length", "astar"), "other lower"] == 6
    assert paired.loc[("length", "astar"), "p"] == pytest.approx(stats.wilcoxon(np.ones(6)).pvalue)  # 2 / 2^6


def test_lead_sentences_say_whether_the_reference_leads_its_rivals():
    from planbench.report.suite_stats import friedman
    from planbench.report.verdict import lead_sentences

    rng = np.random.default_rng(3)
    base = rng.uniform(20, 40, 30)
    runs = pd.DataFrame({"label": ["ref", "a", "b", "exact"], "valid": [True, True, True, True]})
    clear = pd.DataFrame({"ref": base * 1.01, "a": base * 1.2, "b": base * 1.3, "exact": base})
    text = " ".join(lead_sentences(friedman(clear), runs, "ref", ["a", "b"]))
    assert "mean rank 2.00: 1st of 3 among itself and its rivals (a, b)" in text
    assert "Its lead holds across the suite" in text and "Outside its rivals: exact (1.00) significantly ahead of it." in text
    behind = pd.DataFrame({"ref": base * 1.2, "a": base * 1.01, "b": base * 1.3, "exact": base})
    text = " ".join(lead_sentences(friedman(behind), runs, "ref", ["a", "b"]))
    assert "2nd of 3" in text and "Its lead does not hold across the suite: significantly ahead of it (Nemenyi) are a (2.00" in text
    noise = pd.DataFrame({c: base * rng.uniform(0.9, 1.1, 30) for c in ("ref", "a", "b", "exact")})
    res = friedman(noise)
    assert res.p_value >= 0.05
    assert "finds no difference among the planners" in " ".join(lead_sentences(res, runs, "ref", None))


def test_wilcoxon_says_when_a_planner_is_behind_only_through_its_failures():
    # ref is shorter on the 6 problems both solve and fails the other 12: two questions, two answers.
    lengths = pd.DataFrame({"ref": [10.0] * 6 + [NAN] * 12, "o": [11.0] * 6 + [12.0] * 12})
    table = suite_stats.wilcoxon_table(_runs(lengths), "ref").set_index(["metric", "question", "against"])
    pen = table.loc[("length", "failures penalised", "o")]
    assert (pen["reference lower"], pen["other lower"], pen["only other solved"]) == (6, 12, 12)
    assert (pen["R+"], pen["R-"]) == (21.0, 150.0)
    assert pen["verdict"].startswith("ref: longer (R+ = 21, R- = 150) over all problems")
    assert "(12 unsolved by ref), significant" in pen["verdict"]
    both = table.loc[("length", "both solved", "o")]
    assert (both["problems"], both["Hodges-Lehmann"], both["p"]) == (6, 1.0, pytest.approx(2 / 64))
    assert both["verdict"].startswith("ref: shorter (R+ = 21, R- = 0) on the problems both solved")
    text = suite_stats.wilcoxon_sentence(table.reset_index(), "ref")
    assert "both solved: length on the problems both solved): ref is significantly shorter than o (Holm p = 0.031" in text
    assert "counting for the solver): ref is significantly longer than o" in text


def test_wilcoxon_by_signed_rank_pattern_is_scipys_answer_exactly():
    """W and p equal scipy's to the bit, ties and zeros included: on its exact permutation path (n <= 13 with ties
    or zeros, which the subset-sum count replaces), its exact path (no ties) and its normal approximation."""
    from planbench.report import suite_stats
    from planbench.report.suite_stats import wilcoxon

    suite_stats._wilcoxon_of_pattern.cache_clear()
    rng = np.random.default_rng(0)
    sizes = [int(n) for n in rng.integers(1, 11, size=36)] + [13] + [int(n) for n in rng.integers(14, 40, size=12)]
    checked = 0
    for i, n in enumerate(sizes):
        d = np.round(rng.normal(size=n) * rng.choice([1, 3]), int(rng.integers(0, 2)))
        if i % 3 == 0:
            d[: n // 3] = 0
        if not (d != 0).any():
            continue
        r = stats.wilcoxon(d)
        assert wilcoxon(d) == (float(r.statistic), float(r.pvalue)), d
        checked += 1
    assert checked >= 44
    # the count itself: ranks 1, 2.5, 2.5, 4 and R+ = 4; 7 of the 16 sign patterns give R+ <= 4 ({}, {1}, {2.5} twice,
    # {1, 2.5} twice, {4}) and 10 give R+ >= 4, so p = 2 x 7/16
    assert suite_stats._exact_signed_rank_p(np.array([1.0, 2.5, 2.5, 4.0]), 4.0) == 0.875
