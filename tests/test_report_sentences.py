"""Sentences and captions generated from what ran (issue 27; issue 26 item 4's time rules): each finding the issue
lists, reproduced on small frames, with the wording the report now uses."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from planbench.report import paper_numbers as PN
from planbench.report import suite_stats, tables
from planbench.report.build import _deadlock_flags, sentence, short_caption
from planbench.report.numbers import fmt_value
from planbench.report.stats import cluster_median_ci, median_ci
from tests.test_verdicts import _full

NAN = math.nan


def test_friedman_sentence_orders_only_what_nemenyi_separates():
    """'ranked ahead' listed planners whose Nemenyi p was 0.74, 0.89, 1: now they are indistinguishable."""
    rng = np.random.default_rng(3)
    base = rng.uniform(20, 40, 30)
    m = pd.DataFrame({"best": base, "twin": base * (1 + rng.uniform(-1e-3, 1e-3, 30)), "far": base * 1.3,
                      "farther": base * 1.5})
    res = suite_stats.friedman(m)
    text = suite_stats.suite_sentences("e", res, None)[0]
    best = res.mean_ranks.idxmin()
    other = "twin" if best == "best" else "best"
    assert float(res.nemenyi.loc[best, other]) >= 0.05
    assert f"{best} has the best mean rank" in text and f"indistinguishable (Nemenyi p >= 0.05) from {other}" in text
    assert "significantly behind" in text and "far (" in text and "farther (" in text


def test_lead_sentence_calls_an_insignificant_rank_lead_indistinguishable():
    from planbench.report.verdict import lead_sentences

    rng = np.random.default_rng(5)
    base = rng.uniform(20, 40, 30)
    m = pd.DataFrame({"ref": base * (1 + rng.uniform(-0.8e-3, 1.2e-3, 30)), "a": base, "b": base * 1.4, "c": base * 1.6})
    runs = pd.DataFrame({"label": list(m.columns), "valid": [True] * 4})
    res = suite_stats.friedman(m)
    assert float(res.nemenyi.loc["ref", "a"]) >= 0.05 and res.mean_ranks["ref"] > res.mean_ranks["a"]  # 1.57, 1.43
    text = " ".join(lead_sentences(res, runs, "ref", ["a", "b", "c"]))
    assert "No planner is significantly ahead of it" in text and "indistinguishable from it" in text
    assert "ranked ahead of it are" not in text


def test_p_values_print_in_scientific_notation_below_a_thousandth():
    """Friedman p printed 0.00 in markdown and LaTeX while the CSV held 2.83e-06."""
    assert fmt_value(2.83e-6, "Friedman p") == "2.83e-06"
    assert fmt_value(2.83e-6, "Nemenyi p vs reference") == "2.83e-06"
    assert fmt_value(0.236, "p (Holm)") == "0.236"
    assert fmt_value(0.00042, "mean rank") != "0.00"


def test_questions_get_no_extra_full_stop_and_tex_captions_are_short():
    assert sentence("does NMS-EACO's lead hold across problems?") == "does NMS-EACO's lead hold across problems?"
    assert sentence("Two problems") == "Two problems."
    long = ("Final paths, per planner over all problems: gaps to each problem's continuous optimum. Gaps and ranks use "
            "valid runs. A third sentence that belongs in report.md only. And a fourth.")
    assert short_caption(long) == "Final paths, per planner over all problems: gaps to each problem's continuous optimum."
    assert short_caption("Short one. Second sentence here. Third.") == "Short one. Second sentence here."


def test_deadlock_flag_is_worded_from_run_level_success():
    """Tuned NMS-EACO on Map-3 (success 1.00, gap 0.91 %) was told it 'does not work on this map'."""
    agg = pd.DataFrame({"label": ["NMS-EACO", "MMAS"], "deadlock_rate": [0.95, 0.97], "success_rate": [1.0, 0.1]})
    lines = _deadlock_flags("e", agg, {}, paper=False)
    assert lines[0].startswith("NMS-EACO: deadlock rate 0.95") and "yet 100% of its runs returned a path" in lines[0]
    assert "does not work" not in lines[0]
    assert "10% of its runs returned a path: this configuration does not work on this map" in lines[1]


def test_turns_compared_within_a_path_family_heading_change_across():
    """'Fewest turns: NMS-EACO (24.4; highest RRT* 33.5)' ranked grid polylines against OMPL curves."""
    rows = [{"label": "NMS", "planner": "nms-eaco", "start_x": 0, "valid": True, "length": 40.0, "optimum": 40.0,
             "turns": 24.4, "heading_change": 21.05, "seed": k} for k in range(3)]
    rows += [{"label": "A*", "planner": "astar", "start_x": 0, "valid": True, "length": 40.0, "optimum": 40.0,
              "turns": 20.0, "heading_change": 15.0}]
    rows += [{"label": "RRT*", "planner": "ompl-rrtstar", "start_x": 0, "valid": True, "length": 39.0, "optimum": 40.0,
              "turns": 33.5, "heading_change": 7.12, "history_time": "[0.1]", "history": "[39.0]", "seed": k}
             for k in range(3)]
    text = tables.summary_sentences(_full(rows))[0]
    assert "fewest turns of the grid polyline final paths: A* (20.0; highest NMS 24.4)" in text
    assert "RRT* (33.5" not in text  # a curve's turning stretches are not ranked against grid moves
    assert "least heading change of the final paths (across path families): RRT* (7.12 rad; highest NMS 21.05 rad)" in text


def test_gaps_in_sentences_compare_common_problems_and_say_how_many():
    """Random-64's NMS-EACO 'gap 0.00' rested on 1 of 12 problems."""
    rows = []
    for p in range(4):
        rows.append({"label": "A", "planner": "astar", "start_x": p, "valid": True, "length": 10.0, "optimum": 10.0})
        solved = p == 0
        rows.append({"label": "N", "planner": "nms-eaco", "start_x": p, "valid": solved,
                     "length": 10.0 if solved else NAN, "optimum": 10.0})
    rows.append({"label": "A", "planner": "astar", "start_x": 0, "valid": True, "length": 12.0, "optimum": 10.0,
                 "seed": 1})
    text = tables.summary_sentences(_full(rows))[0]
    assert "on the 1 of 4 problems every planner solved" in text
    assert "N (0.00 %; highest A 10.00 %)" in text


def test_time_within_the_runs_spread_is_not_a_win_and_says_this_machine():
    rows = [{"label": "A", "planner": "astar", "start_x": 0, "valid": True, "length": 10.0, "optimum": 10.0,
             "time_s": t, "seed": k} for k, t in enumerate([0.010, 0.012, 0.030, 0.031])]
    rows += [{"label": "B", "planner": "aco", "start_x": 0, "valid": True, "length": 10.0, "optimum": 10.0,
              "time_s": t, "seed": k} for k, t in enumerate([0.011, 0.028, 0.029, 0.040])]
    text = tables.summary_sentences(_full(rows))[0]
    assert "on this machine" in text and "no clear fastest: A (21.0), B (28.5)" in text
    rows = [{**r, "time_s": r["time_s"] * (10 if r["label"] == "B" else 1)} for r in rows]
    text = tables.summary_sentences(_full(rows))[0]
    assert "A (21.0 ms; highest B 285.0 ms), beyond the runs' spread" in text


def test_orderings_say_not_significantly_different():
    """Map-1 'lowest mean turns: does not hold (6.53 vs IQACO 6.17)' although Holm p was 0.168."""
    rows = [{"label": "NMS", "planner": "nms-eaco", "map": "Map-1", "start_x": 0, "valid": True, "length": 44.0,
             "optimum": 44.0, "turns": t, "seed": k} for k, t in enumerate([6, 7, 6, 7, 6, 7])]
    rows += [{"label": "IQ", "planner": "aco", "map": "Map-1", "start_x": 0, "valid": True, "length": 44.0,
              "optimum": 44.0, "turns": t, "seed": k} for k, t in enumerate([6, 6, 7, 6, 6, 6])]
    runs = _full(rows)
    agg = pd.DataFrame({"map": "Map-1", "label": ["NMS", "IQ"], "mean_length": [44.0, 44.1],
                        "mean_turns": [6.5, 6.17], "mean_convergence_generation": [5.0, 6.0], "std_length": [0.0, 0.1]})
    lines = tables.orderings(agg, "NMS", runs)
    turns = next(l for l in lines if "mean turns" in l)
    assert turns.startswith("Map-1: NMS lowest mean turns: not significantly different (6.50 vs best other IQ 6.17, "
                            "Holm p = ")


def test_table9_is_checked_against_the_papers_own_tables_6_to_8():
    mine = PN.table9_from_tables_6_8()
    assert mine[0] == pytest.approx((0.0 + 0.0 + 0.59) / 3)  # Table 8's 73.98 - 73.39: 0.197, not 0.02
    assert mine[1:] == pytest.approx((1.5233, 5.61, 5.2567, 0.7033), abs=1e-3)
    assert (73.98 - PN.TABLE8_ALG5_BEST_IN_TEXT) / 3 == pytest.approx(0.03)  # the text's 73.89: about Table 9's 0.02
    agg = pd.DataFrame([{"map": m, "label": a, **dict(zip(PN.TABLES_6_8_COLUMNS, v))}
                        for m, rows in PN.TABLES_6_8.items() for a, v in rows.items()])
    t = tables.table9(agg, "Alg.5").set_index("other algorithm")
    assert t.loc["Alg.4", "best"] == pytest.approx(mine[0]) and t.loc["paper's Tables 6-8: Alg.4 - Alg.5", "mean"] == \
        pytest.approx(mine[1])


def test_ablation_table_has_the_aco5_row_and_orderings_are_compared():
    agg = pd.DataFrame({"label": ["ACO", "ACO1", "ACO5 (NMS-EACO)"], "best_length": [70.0, 60.0, 58.0],
                        "mean_length": [80.0, 64.0, 60.0], "mean_turns": [40.0, 30.0, 10.0],
                        "mean_convergence_generation": [30.0, 25.0, 20.0]})
    side = tables.beside_paper(agg, "ablation", "3")
    assert side["algorithm"].tolist() == ["ACO", "ACO1", "ACO5 (NMS-EACO)"]
    assert math.isnan(side.set_index("algorithm").loc["ACO5 (NMS-EACO)", "best (paper)"])
    lines = tables.paper_orderings(side)
    assert lines[0] == "best: paper ACO1 < ACO; ours ACO1 < ACO: the orders agree on 1 of 1 pairs (Kendall tau 1.00) (same order)."


def test_cluster_bootstrap_resamples_problems_not_runs():
    """Runs of one problem are not independent: the medians' CI over several problems resamples problems."""
    x = np.concatenate([np.full(20, 1.0), np.full(20, 5.0), np.full(20, 9.0)])
    problems = np.repeat(["a", "b", "c"], 20)
    m, lo, hi = cluster_median_ci(x, problems)
    _, lo_runs, hi_runs = median_ci(x)
    assert m == 5.0 and (lo, hi) == (1.0, 9.0)  # three problems: the median can be any problem's value
    assert (lo_runs, hi_runs) == (5.0, 5.0)  # pooled runs: a falsely certain interval


def test_readings_say_when_an_entry_ran_another_reading_or_no_bezier():
    import dataclasses

    from planbench import registry
    from planbench.report.provenance import readings_table

    reg = registry()
    params = dataclasses.asdict(reg.planner("nms-eaco").configure({"max_turn": "right-angle"}).params)
    t = readings_table({("e", "NMS-EACO"): {"planner": "nms-eaco", "params": params, "smoother": ""}}).set_index("reading")
    assert t.loc["turn limit of Eq. 12", "entries"] == "max_turn = right-angle (another reading than ours): NMS-EACO"
    assert t.loc["Bezier smoothing (Eq. 15)", "entries"] == "bezier = True (not run: smoother none): NMS-EACO"


def test_parameters_table_shows_the_budget_and_robot_that_applied():
    from planbench.report.provenance import _applied

    got = _applied({"time_limit": 2.0, "robot_radius": 0.1, "space": "r2"}, budget=0.4, robot=0.6)
    assert got["time_limit"] == "0.4 (the run's budget; own 2.0)"
    assert got["robot_radius"] == "0.6 (the experiment's robot; own 0.1)" and got["space"] == "r2"


def test_descriptions_of_what_ran_come_from_the_parameters():
    """The suite said "every ACO variant at Table 1 settings" of entries that ran other parameters."""
    import dataclasses

    from planbench import registry
    from planbench.report.build import _parameters_sentence

    reg = registry()

    def params(name, **kw):
        return json_safe(dataclasses.asdict(reg.planner(name).configure(kw).params))

    records = {("e", "A*"): {"planner": "astar", "params": params("astar")},
               ("e", "NMS"): {"planner": "nms-eaco", "params": params("nms-eaco", max_turn="right-angle")}}
    runs = pd.DataFrame({"label": ["A*", "NMS"]})
    assert _parameters_sentence("e", runs, records) == (
        "At their planner's default parameters: A*; with other values than their planner's defaults: NMS (max_turn = "
        "right-angle) (all values: the parameters table under What ran).")


def json_safe(d: dict) -> dict:
    import json

    return json.loads(json.dumps(d, default=str))


def test_tuned_leads_compare_gaps_on_common_problems():
    from planbench.harness.results import aggregate_table

    rows = []
    for p, (n, x) in enumerate([(10.0, 10.0), (NAN, 11.0), (NAN, 11.0)]):
        rows.append({"label": "N", "planner": "nms-eaco", "start_x": p, "valid": n == n, "length": n, "optimum": 10.0})
        rows.append({"label": "X", "planner": "aco", "start_x": p, "valid": True, "length": x, "optimum": 10.0})
    runs = _full(rows)
    agg = aggregate_table(runs)
    pooled = tables.tuned_leads(agg, "N")[0]
    assert "N still leads in mean gap % (0.00 against the best other, X, 6.67)" in pooled  # 1 problem against 3
    common = tables.tuned_leads(agg, "N", runs=runs)[0]
    assert "shares the lead in mean gap % on the 1 problems every planner solved with X" in common
