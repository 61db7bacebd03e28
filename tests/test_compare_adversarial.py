"""`planbench compare` against bad input and edge cases, on constructed stores (planbench.compare.synthetic): one line
and exit 2, or a verdict whose direction, shift sign, Holm correction and moved-most order are checked by number."""
from __future__ import annotations

import csv
import io
import re

import numpy as np
import pytest

from planbench.cli import main
from planbench.compare import matching
from planbench.compare.matching import available_metrics, load_side, match
from planbench.compare.output import to_csv
from planbench.compare.stats import hodges_lehmann, walsh_averages
from planbench.compare.synthetic import SynthRun, SynthSpec, build_store
from planbench.compare.verdicts import compare_matching
from planbench.report.stats import holm

LABELS = {"A*": "astar", "Theta*": "thetastar"}


def _compare(capsys, *argv) -> tuple[int, str, str]:
    code = main(["compare", *map(str, argv)])
    out = capsys.readouterr()
    return code, out.out, out.err


def _rows(text: str) -> dict[tuple[str, str], dict]:
    return {(r["entry"], r["metric"]): r for r in csv.DictReader(io.StringIO(text))}


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    root = tmp_path_factory.mktemp("adv")
    return build_store(root / "base.sqlite", SynthSpec(labels=LABELS), lambda l, i, s: SynthRun(10.0 + i, 0.001 * (1 + i)))


def _store(tmp_path, name, outcome, **kw):
    return build_store(tmp_path / f"{name}.sqlite", SynthSpec(**{"labels": LABELS, **kw}), outcome)


def test_an_entry_against_itself_is_refused(base, capsys):
    code, out, err = _compare(capsys, base, "--a", "A*", "--b", "A*")
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and "both name 'A*'" in err


def test_the_same_store_twice_is_no_change_and_said_so(base, capsys):
    code, out, _ = _compare(capsys, base, base, "--fail-on-regression")
    assert code == 0 and out.startswith("planbench compare: no significant change (10 tests, 2 entries)")
    assert f"base and new are the same store ({base}): every difference is zero" in out


def test_different_campaigns_are_matched_by_experiment_and_said_so(base, tmp_path, capsys):
    other = _store(tmp_path, "other", lambda l, i, s: SynthRun(12.0 + i, 0.001 * (1 + i)), campaign="other")
    code, out, _ = _compare(capsys, base, other, "--metric", "final_length")
    assert code == 0
    assert "the stores hold different campaigns (base synth, new other): experiments are matched by name" in out
    code, out, _ = _compare(capsys, base, other, "--metric", "final_length", "--csv")
    r = _rows(out)[("A*", "final_length")]
    assert (r["verdict"], float(r["shift"]), int(r["problems"])) == ("regressed", 2.0, 10)


def test_load_side_skips_paths_and_histories_with_equal_results(tmp_path, monkeypatch):
    spec = SynthSpec(labels=LABELS, problems=30, maps=2, seeds=2, path_points=50)
    b = build_store(tmp_path / "b.sqlite", spec, lambda l, i, s: SynthRun(10.0 + i % 4, 0.001 * (1 + (i * 7 + s) % 5)))
    n = build_store(tmp_path / "n.sqlite", spec, lambda l, i, s: SynthRun(10.0 + i % 4 + (i % 3 == 0), 0.002))
    lean_b, lean_n = load_side(b), load_side(n)
    assert not {"path", "smoothed_path", "history", "history_time", "info"} & set(lean_b.runs.columns)
    from planbench.harness.results import load_runs as full

    monkeypatch.setattr(matching, "load_runs", lambda path, campaign=None: full(path, campaign))
    full_b, full_n = load_side(b), load_side(n)
    assert "path" in full_b.runs.columns
    texts = []
    for sb, sn in ((lean_b, lean_n), (full_b, full_n)):
        m = available_metrics(sb, sn)
        texts.append(to_csv(compare_matching(match(sb, sn, m), m)))
    assert texts[0] == texts[1]
    r = _rows(texts[0])[("A*", "final_length")]
    assert r["verdict"] == "regressed" and int(r["problems"]) == 60 and float(r["r_minus"]) == 0


@pytest.mark.parametrize("seed", range(4))
def test_walsh_order_statistics_equal_the_sorted_walsh_averages(seed):
    from planbench.compare.stats import walsh_order

    rng = np.random.default_rng(seed)
    for d in (rng.normal(size=37), rng.integers(-3, 4, size=41).astype(float), np.r_[np.zeros(20), rng.normal(size=3)]):
        w = walsh_averages(d)
        ks = [0, 5, len(w) // 2, len(w) - 1]
        assert walsh_order(d, ks) == {k: float(w[k]) for k in ks}
        est, lo, hi, _ = hodges_lehmann(d)
        assert est == float(np.median(w)) and lo <= est <= hi


def test_directions_and_shift_signs(base, tmp_path, capsys):
    """Longer is regressed with a positive shift, slower is regressed, lower success is regressed; shorter improved."""
    longer = _store(tmp_path, "longer", lambda l, i, s: SynthRun(10.0 + i + (1.5 if l == "A*" else -1.5),
                                                                 0.001 * (1 + i) + (0.004 if l == "A*" else 0)))
    code, out, _ = _compare(capsys, base, longer, "--csv")
    rows = _rows(out)
    assert (rows[("A*", "final_length")]["verdict"], float(rows[("A*", "final_length")]["shift"])) == ("regressed", 1.5)
    assert (rows[("Theta*", "final_length")]["verdict"], float(rows[("Theta*", "final_length")]["shift"])) == ("improved", -1.5)
    assert rows[("A*", "cpu_time")]["verdict"] == "regressed" and float(rows[("A*", "cpu_time")]["shift"]) == pytest.approx(4.0)
    fails = _store(tmp_path, "fails", lambda l, i, s: SynthRun(None if i < 6 else 10.0 + i, 0.001 * (1 + i)))
    code, out, _ = _compare(capsys, base, fails, "--csv", "--fail-on-regression")
    s = _rows(out)[("A*", "success")]
    assert code == 1 and s["verdict"] == "regressed" and (int(s["up"]), int(s["down"])) == (0, 6)
    assert float(s["shift"]) == pytest.approx(-0.6)
    code, out, _ = _compare(capsys, fails, base, "--csv", "--fail-on-regression")
    assert code == 0 and _rows(out)[("A*", "success")]["verdict"] == "improved"


def test_holm_within_the_path_family_and_moved_most_sorted(base, tmp_path, capsys):
    changes = [0.5, -0.25, 3.0, 1.0, -2.0, 0.75, 4.0, -0.125, 2.0, 1.25]  # new - base per problem, distinct sizes
    new = _store(tmp_path, "mixed", lambda l, i, s: SynthRun(10.0 + i + changes[i], 0.001 * (1 + i)))
    code, out, _ = _compare(capsys, base, new, "--csv")
    rows = _rows(out)
    path_rows = [r for (e, m), r in rows.items() if m != "cpu_time"]
    informative = [r for r in path_rows if r["verdict"] != "no significant change" or float(r["p"]) < 1]
    adj = holm([float(r["p"]) for r in informative])
    assert [float(r["p_holm"]) for r in informative] == pytest.approx(list(adj), rel=1e-5)
    r = rows[("A*", "final_length")]
    worse = [float(x.rsplit(": ", 1)[1]) for x in r["worse"].split("; ")]
    better = [float(x.rsplit(": ", 1)[1]) for x in r["better"].split("; ")]
    assert worse == [4.0, 3.0, 2.0, 1.25, 1.0] and better == [-2.0, -0.25, -0.125]
    assert r["worse"].startswith("m-0#6 [no-cut start=0,7 goal=15,0]: +4")


def test_terminal_and_markdown_numbers_equal_the_csv(base, tmp_path, capsys):
    new = _store(tmp_path, "shift", lambda l, i, s: SynthRun(10.0 + i + 0.1 * (i + 1), 0.001 * (1 + i)))
    _, csv_text, _ = _compare(capsys, base, new, "--csv", "--metric", "final_length")
    _, term, _ = _compare(capsys, base, new, "--metric", "final_length")
    _, md, _ = _compare(capsys, base, new, "--markdown", "--metric", "final_length")
    r = _rows(csv_text)[("A*", "final_length")]
    line = next(l for l in md.splitlines() if l.startswith("| e | A* |"))
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[4:7] == [f"{float(r['base_median']):.3g}", f"{float(r['new_median']):.3g}",
                          f"+{float(r['shift']):.3g} [{float(r['ci_low']):.3g}, {float(r['ci_high']):.3g}]"]
    assert float(r["shift"]) == pytest.approx(0.55) and cells[7] == f"{float(r['w']):g}"
    term_cells = re.split(r"\s{2,}", next(l for l in term.splitlines() if l.startswith("e ")).strip())
    assert term_cells == cells


def test_edge_stores(base, tmp_path, capsys):
    """Only failed runs: success alone, regressed; no common problem: exit 2; one problem: no verdict possible;
    a metric never recorded (NaN times): not offered."""
    failed = _store(tmp_path, "failed", lambda l, i, s: SynthRun(None))
    code, out, _ = _compare(capsys, base, failed, "--csv")
    assert {m for _, m in _rows(out)} == {"success"} and _rows(out)[("A*", "success")]["down"] == "10"
    other = _store(tmp_path, "othermap", lambda l, i, s: SynthRun(10.0 + i), map_seed=9)
    code, out, err = _compare(capsys, base, other)
    assert code == 2 and "no problem is in both stores" in err and "10 problem(s) share a name" in err
    one_b = _store(tmp_path, "one_b", lambda l, i, s: SynthRun(10.0), problems=1)
    one_n = _store(tmp_path, "one_n", lambda l, i, s: SynthRun(13.0), problems=1)
    code, out, _ = _compare(capsys, one_b, one_n, "--fail-on-regression")
    assert code == 0 and "too few changed problems for a verdict" in out
    nan = _store(tmp_path, "nan", lambda l, i, s: SynthRun(10.0 + i, float("nan")))
    code, out, err = _compare(capsys, base, nan, "--metric", "cpu_time")
    assert code == 2 and "do not record it" in err


def test_a_thousand_problems(tmp_path, capsys):
    spec = dict(problems=1000, labels={"A*": "astar"})
    b = _store(tmp_path, "kb", lambda l, i, s: SynthRun(10.0 + i % 9, 0.001), **spec)
    n = _store(tmp_path, "kn", lambda l, i, s: SynthRun(10.0 + i % 9 + (i % 10 == 0), 0.001), **spec)
    code, out, _ = _compare(capsys, b, n, "--csv", "--fail-on-regression")
    r = _rows(out)[("A*", "final_length")]
    assert code == 1 and int(r["problems"]) == 1000 and r["verdict"] == "regressed"
    assert float(r["r_plus"]) == sum(range(1, 101)) + 900 * 0 and float(r["shift"]) == 0.0
    assert r["ci_method"] == "normal"
