"""Paper-shaped tables from the aggregate table: ours beside the paper's where the paper has numbers."""
from __future__ import annotations

import numpy as np
import pandas as pd

from planbench.harness.plugin_metrics import PREFIX
from planbench.harness.results import final_view, median_first_solution_s
from planbench.metrics import DRIVABLE_SLACK, gap_summary, tied
from planbench.report import paper_numbers as PN
from planbench.report.stats import ALPHA, cluster_median_ci, compare, median_ci

MAIN_COLUMNS = {
    "label": "algorithm", "runs": "runs", "success_rate": "success", "best_length": "best", "mean_length": "mean",
    "std_length": "std", "mean_turns": "turns", "mean_convergence_generation": "conv. gen.", "gap_to_optimum": "gap %",
    "grid_gap_pct": "grid gap %", "median_time_ms": "median ms", "median_smoother_ms": "smoother ms", "smoothed_mean_length": "smoothed length",
    "smoothed_max_curvature": "max curvature", "deadlock_rate": "deadlock rate",
}


# A map entry holding several problems: lengths of different problems are not pooled, gaps per problem are.
SUITE_MAIN_COLUMNS = {
    "label": "algorithm", "problems": "problems", "problems_solved": "solved", "runs": "runs", "success_rate": "success",
    "best_gap_pct": "best gap %", "gap_to_optimum": "gap %", "std_gap_pct": "gap std", "grid_gap_pct": "grid gap %", "mean_turns": "turns", "mean_convergence_generation": "conv. gen.",
    "median_time_ms": "median ms", "median_smoother_ms": "smoother ms", "smoothed_mean_length": "smoothed length",
    "smoothed_max_curvature": "max curvature", "deadlock_rate": "deadlock rate",
}


def main_table(agg: pd.DataFrame) -> pd.DataFrame:
    """The paper's five metrics plus success rate, gap to the A* optimum, median time, the smoothed path and the
    deadlock rate (share of launched ants lost: a colony that loses half its ants pays for it here). An entry of
    several problems shows per-problem gaps (best, mean, std) in place of lengths pooled over problems."""
    t = agg.copy()
    t["median_time_ms"] = t["median_time_s"] * 1e3
    t["median_smoother_ms"] = t["median_smoother_time_s"] * 1e3 if "median_smoother_time_s" in t else np.nan
    columns = SUITE_MAIN_COLUMNS if (t["problems"] > 1).any() else MAIN_COLUMNS
    plugin = {c: c[len(PREFIX):] for c in t.columns if c.startswith(PREFIX) and t[c].notna().any()}  # plugin metrics
    t = t[[*columns, *plugin]].rename(columns={**columns, **plugin})
    if t["smoothed length"].isna().all():
        t = t.drop(columns=["smoothed length", "max curvature"])
    if t["smoother ms"].isna().all():
        t = t.drop(columns=["smoother ms"])
    if t["deadlock rate"].isna().all():  # no ACO planner in this table
        t = t.drop(columns=["deadlock rate"])
    return t


SUITE_TABLE_COLUMNS = {"label": "algorithm", "problems": "problems", "runs": "runs", "success_rate": "success",
                       "problems_solved": "problems solved", "mean_gap_pct": "mean gap %", "median_gap_pct": "median gap %",
                       "common_gap_pct": "gap on common problems %", "grid_mean_gap_pct": "grid gap %",
                       "mean_rank": "mean rank", "median_time_ms": "median ms"}


def suite_rows(suite: pd.DataFrame) -> pd.DataFrame:
    """The suite table with readable headers and one time unit (ms), as every other table of the report."""
    t = suite.assign(median_time_ms=suite["median_time_s"] * 1e3)
    for col in SUITE_TABLE_COLUMNS:  # a suite table from before these columns
        if col not in t:
            t[col] = np.nan
    t = t[list(SUITE_TABLE_COLUMNS)].rename(columns=SUITE_TABLE_COLUMNS)
    if "common_problems" in suite and len(suite):
        t = t.rename(columns={"gap on common problems %": f"gap on the {int(suite['common_problems'].iloc[0])} common "
                                                            "problems %"})
    return t


def beside_paper(agg: pd.DataFrame, map_name: str, paper_table: str) -> pd.DataFrame | None:
    """Our numbers next to the paper's for the rows the paper has (Table 3 or Tables 6-8)."""
    if paper_table == "3":
        ref, cols = PN.TABLE3, PN.TABLE3_COLUMNS
    elif paper_table == "6-8" and map_name in PN.TABLES_6_8:
        ref, cols = PN.TABLES_6_8[map_name], PN.TABLES_6_8_COLUMNS
    else:
        return None
    rows = []
    for _, r in agg.iterrows():
        key = PN.paper_key(r["label"])
        if key not in ref and not (paper_table == "3" and r["label"].split()[0].startswith("ACO")):
            continue
        row = {"algorithm": r["label"]}
        for c, paper in zip(cols, ref.get(key, (np.nan,) * len(cols))):  # ACO5: Table 3 prints no row for it
            short = c.replace("mean_convergence_generation", "conv").replace("_length", "").replace("mean_turns", "turns")
            row[f"{short} (ours)"] = r[c]
            row[f"{short} (paper)"] = paper
        rows.append(row)
    return pd.DataFrame(rows) if rows else None


def paper_orderings(side: pd.DataFrame) -> list[str]:
    """Per metric of a beside-the-paper table: the paper's order of the algorithms and ours (lowest first), and on how
    many pairs they agree (Kendall's concordance), over the algorithms the paper has a number for."""
    from scipy import stats

    out = []
    for col in [c[: -len(" (ours)")] for c in side.columns if c.endswith(" (ours)")]:
        t = side[["algorithm", f"{col} (ours)", f"{col} (paper)"]].dropna()
        if len(t) < 2:
            continue
        ours = t.sort_values(f"{col} (ours)", kind="stable")["algorithm"].tolist()
        paper = t.sort_values(f"{col} (paper)", kind="stable")["algorithm"].tolist()
        a, b = t[f"{col} (ours)"].to_numpy(dtype=float), t[f"{col} (paper)"].to_numpy(dtype=float)
        i, j = np.triu_indices(len(t), 1)
        agree = int((np.sign(a[i] - a[j]) == np.sign(b[i] - b[j])).sum())
        tau = stats.kendalltau(a, b).statistic
        out.append(f"{col}: paper {' < '.join(paper)}; ours {' < '.join(ours)}: the orders agree on {agree} of {len(i)} "
                   f"pairs (Kendall tau {tau:.2f})" + (" (same order)." if ours == paper else "."))
    return out


def medians(runs: pd.DataFrame, first: tuple[str, str] = ("length", "length")) -> pd.DataFrame:
    """Median and bootstrap 95% CI of the final path's length (or ``first``: column, name), turns and the planner's
    convergence generation per algorithm; over several problems the bootstrap resamples problems (clusters), not runs."""
    runs = final_view(runs)
    rows = []
    several = "problem" in runs and runs["problem"].nunique() > 1
    for label in dict.fromkeys(runs["label"]):
        ok = runs[(runs["label"] == label) & runs["valid"]]
        row = {"algorithm": label}
        for col, name in (first, ("turns", "turns"), ("convergence_generation", "conv. gen.")):
            m, lo, hi = (cluster_median_ci(ok[col].to_numpy(), ok["problem"].to_numpy()) if several
                         else median_ci(ok[col].to_numpy()))
            row[f"{name} median"] = m
            row[f"{name} 95% CI"] = f"[{lo:.2f}, {hi:.2f}]" if np.isfinite(lo) else "-"
        rows.append(row)
    return pd.DataFrame(rows)


SINGLE_RUN = "{who} has 1 run (deterministic): compared over problems, paired by problem, in the across-problems section"


def mann_whitney_floor(n_x: int, n_y: int) -> float:
    """The smallest two-sided p Mann-Whitney U can give for samples of n_x and n_y: complete separation, 2 / C(n, n_x)."""
    from math import comb

    return min(1.0, 2.0 / comb(n_x + n_y, n_x)) if n_x and n_y else 1.0


def comparisons(runs: pd.DataFrame, ref: str, first: str = "length", over_problems: bool = False) -> pd.DataFrame:
    """The reference against every other algorithm on one problem's runs: Mann-Whitney U (Holm per metric), A12 and a
    verdict (never across problems: an entry of several is compared paired by problem, see
    suite_stats.wilcoxon_table). Valid runs only, so a verdict says how many runs each side solved when the two
    differ, and ``min p (Holm)`` the smallest corrected p these sample sizes allow.

    Convergence generation compares only within one family (planner_family); turns across families are replaced by
    the total heading change, which means the same for a grid polyline and a curve. With ``over_problems`` (the
    experiment has an across-problems section), a pair untestable here because one side is a single run says so and
    points to the Wilcoxon test over problems, instead of "not comparable"."""
    ok = runs[runs["valid"]]
    total = runs.groupby("label", sort=False).size()
    solved = ok.groupby("label", sort=False).size()
    x = ok[ok["label"] == ref]
    others = [l for l in dict.fromkeys(runs["label"]) if l != ref]
    families = planner_families(runs)
    rows = []
    for col in (first, "turns", "heading_change", "convergence_generation"):
        if col == "convergence_generation":  # iterations mean the same only within one family (ACO vs OMPL vs A*: no)
            against = [l for l in others if families.get(l) == families.get(ref)]
        elif col == "turns":  # turning stretches of a grid polyline and of a curve are not the same count
            against = [l for l in others if families.get(l) == families.get(ref)]
        elif col == "heading_change":
            against = [l for l in others if families.get(l) != families.get(ref)]
        else:
            against = others
        if col not in ok or not against:
            continue
        comps = compare(x[col].to_numpy(dtype=float), {l: ok.loc[ok["label"] == l, col].to_numpy(dtype=float)
                                                       for l in against}, col)
        m = sum(np.isfinite(c.p) for c in comps)
        for c in comps:
            verdict = f"{ref}: {c.verdict}"
            single = [l for l, n in ((ref, c.n_x), (c.other, c.n_y)) if n < 2 and total.get(l, 0) == 1]
            if over_problems and not np.isfinite(c.p_holm) and single:
                verdict = SINGLE_RUN.format(who=" and ".join(single))
            floor = min(1.0, m * mann_whitney_floor(c.n_x, c.n_y)) if np.isfinite(c.p_holm) else np.nan
            if np.isfinite(floor) and floor >= ALPHA:
                verdict += f" (with {c.n_x} and {c.n_y} runs no Holm p can fall below {floor:.3g})"
            sx, sy = int(solved.get(ref, 0)), int(solved.get(c.other, 0))
            tx, ty = int(total.get(ref, 0)), int(total.get(c.other, 0))
            if np.isfinite(c.p_holm) and sx * ty != sy * tx:  # success rates differ: the test saw only valid runs
                verdict += f"; valid runs only: {ref} solved {sx} of {tx}, {c.other} {sy} of {ty}"
            rows.append({"metric": col.replace("_pct", " %").replace("_", " "), "against": c.other, "n": f"{c.n_x} vs {c.n_y}", "U": c.u,
                         "p": c.p, "p (Holm)": c.p_holm, "min p (Holm)": floor, "A12": c.a12, "verdict": verdict})
    return pd.DataFrame(rows, columns=["metric", "against", "n", "U", "p", "p (Holm)", "min p (Holm)", "A12", "verdict"])


def table9(agg: pd.DataFrame, ref: str) -> pd.DataFrame:
    """Mean over maps of (other - NMS-EACO) in the five metrics (the paper's Table 9 compares Alg.4)."""
    cols = list(PN.TABLES_6_8_COLUMNS)
    base = agg[agg["label"] == ref].set_index("map")[cols]
    rows = []
    for label in dict.fromkeys(agg["label"]):
        if label == ref:
            continue
        other = agg[agg["label"] == label].set_index("map")[cols]
        diff = (other - base).mean()
        rows.append({"other algorithm": label, **{c: diff[c] for c in cols}})
    rows.append({"other algorithm": "paper: Alg.4 - Alg.5", **dict(zip(cols, PN.TABLE9))})
    rows.append({"other algorithm": "paper's Tables 6-8: Alg.4 - Alg.5", **dict(zip(cols, PN.table9_from_tables_6_8()))})
    return pd.DataFrame(rows).rename(columns={"best_length": "best", "mean_length": "mean", "mean_turns": "turns",
                                              "mean_convergence_generation": "conv. gen.", "std_length": "std"})


def _ordering_p(runs: pd.DataFrame | None, m: str, ref: str, other: str, col: str, against: list[str]) -> float:
    """Holm-corrected Mann-Whitney p of ref against ``other`` on map ``m``'s valid runs in the per-run column behind
    an aggregate (Holm over ``against``, as the per-map tests table); NaN when untestable or no runs are given."""
    per_run = {"mean_length": "length", "mean_turns": "turns", "mean_convergence_generation": "convergence_generation"}
    if runs is None or col not in per_run:
        return np.nan
    ok = runs[(runs["map"] == m) & runs["valid"]]
    x = ok.loc[ok["label"] == ref, per_run[col]].to_numpy(dtype=float)
    comps = compare(x, {l: ok.loc[ok["label"] == l, per_run[col]].to_numpy(dtype=float) for l in against}, per_run[col])
    return next((c.p_holm for c in comps if c.other == other), np.nan)


def orderings(agg: pd.DataFrame, ref: str, runs: pd.DataFrame | None = None) -> list[str]:
    """Which of the paper's claims (NMS-EACO best in mean length, turns, convergence, std) hold per map; values within
    TIE_RTOL of the best other are a tie, said as one ("ties"), never a win picked by float noise; with ``runs``, a
    difference the Mann-Whitney test (Holm) does not find significant is said as "not significantly different"."""
    out = []
    for m, g in agg.groupby("map", sort=False):
        if ref not in set(g["label"]):
            continue
        r = g[g["label"] == ref].iloc[0]
        for col, name in (("mean_length", "mean length"), ("mean_turns", "mean turns"),
                          ("mean_convergence_generation", "mean convergence generation"), ("std_length", "std dev")):
            others = g[(g["label"] != ref) & g[col].notna()]
            if others.empty or not np.isfinite(r[col]):
                continue
            best = others[col].min()
            level = [l for l, v in zip(others["label"], others[col]) if tied(v, best)]
            if tied(r[col], best):
                out.append(f"{m}: {ref} lowest {name}: ties ({r[col]:.2f}, equal to {', '.join(level)})")
                continue
            holds = r[col] < best
            p = _ordering_p(runs, m, ref, level[0], col, others["label"].tolist())
            if np.isfinite(p) and p >= ALPHA:
                out.append(f"{m}: {ref} lowest {name}: not significantly different ({r[col]:.2f} vs best other "
                           f"{', '.join(level)} {best:.2f}, Holm p = {p:.3g})")
                continue
            out.append(f"{m}: {ref} lowest {name}: {'holds' if holds else 'does not hold'} "
                       f"({r[col]:.2f} vs best other {', '.join(level)} {best:.2f}"
                       + (f", Holm p = {p:.3g})" if np.isfinite(p) else ")"))
    return out


def final_paths(runs: pd.DataFrame) -> pd.DataFrame:
    """Per run, the path a robot would drive (planbench.harness.results.final_view), with its values also under
    ``final_*`` names for the tables and figures that read those."""
    r = final_view(runs)
    return r.assign(final_valid=r["valid"], final_length=r["length"], final_curvature=r["max_curvature"],
                    final_min_turn_radius=r["min_turn_radius"], final_turns=r["turns"],
                    final_heading_change=r["heading_change"], final_path=r["path"], final_time_s=r["time_s"])


def as_final(runs: pd.DataFrame) -> pd.DataFrame:
    """Runs whose length, validity, turns, heading change and time are their final path's (final_view)."""
    return final_view(runs)


def drivability(runs: pd.DataFrame, turning_radius: float | None, slack: float = DRIVABLE_SLACK) -> pd.DataFrame:
    """Head to head: success, final length, min turn radius (0 at a kink), turns, heading change, AOL and, for a
    turning radius, the share a car of this radius can drive."""
    r = final_paths(runs)
    rows = []
    for label in dict.fromkeys(r["label"]):
        g = r[r["label"] == label]
        ok = g[g["valid"] & g["final_valid"]]
        smoothed_entry = bool(g["smoother"].fillna("").astype(bool).any())
        rad = ok["final_min_turn_radius"].to_numpy(dtype=float)  # NaN: a straight path
        straight_or_wide = np.isnan(rad) | (rad * slack >= (turning_radius or 0.0))
        hc = ok["final_heading_change"].to_numpy(dtype=float)
        row = {
            "algorithm": label, "runs": len(g), "success": len(ok) / len(g) if len(g) else np.nan,
            "final path": "smoothed" if g["smoother"].fillna("").astype(bool).any() else "own",
            "mean length": ok["final_length"].mean() if len(ok) else np.nan,
            "best length": ok["final_length"].min() if len(ok) else np.nan,
            "median min turn radius": float(np.nanmedian(rad)) if np.isfinite(rad).any() else np.nan,
            "worst min turn radius": float(np.nanmin(rad)) if np.isfinite(rad).any() else np.nan,
            "mean turns": ok["final_turns"].mean() if len(ok) else np.nan,
            "mean heading change (rad)": float(np.nanmean(hc)) if np.isfinite(hc).any() else np.nan,
            "mean AOL (rad/cell)": float(np.nanmean(hc / ok["final_length"].to_numpy(dtype=float))) if np.isfinite(hc).any() else np.nan,
            "drivable": np.count_nonzero(straight_or_wide) / len(g) if len(g) else np.nan,
            "median first solution ms": median_first_solution_s(ok) * 1e3,
            "median ms": g["final_time_s"].median() * 1e3,
            "median cpu ms": g["cpu_s"].astype(float).median() * 1e3 if g["cpu_s"].notna().all() else np.nan,
            "median smoother ms": g["smoother_time_s"].median() * 1e3 if smoothed_entry else 0.0,
        }
        if not np.isfinite(row["median cpu ms"]):  # a store without CPU time: the column says nothing
            del row["median cpu ms"]
        if turning_radius:
            row[f"drivable (r = {turning_radius:g})"] = row.pop("drivable")
        else:
            del row["drivable"]
        rows.append(row)
    return pd.DataFrame(rows)


def _common_gaps(runs: pd.DataFrame, m: str) -> tuple[pd.Series, int]:
    """Per label, the mean gap over the problems of map entry ``m`` every label solved, and how many those are."""
    from planbench.harness.results import common_problems, problem_ids

    r = final_view(runs[runs["map"] == m])
    common = common_problems(r)
    ok = r[r["valid"] & problem_ids(r).isin(common)]
    col = "gap_pct" if ok["gap_pct"].notna().any() else "grid_gap_pct"
    return pd.Series({l: gap_summary(g[col], problem_ids(g)).mean_gap for l, g in ok.groupby("label", sort=False)},
                     dtype=float), len(common)


def tuned_leads(agg: pd.DataFrame, ref: str, budget: str = "", tol: float = 1e-6,
                runs: pd.DataFrame | None = None) -> list[str]:
    """One sentence per map: does the reference (NMS-EACO) still have the lowest mean length when every variant is tuned
    alike? An entry of several problems compares mean gaps to each problem's optimum instead of pooled lengths, with
    ``runs`` only on the problems every planner solved (and says how many)."""
    out = []
    for m, g in agg.groupby("map", sort=False):
        if ref not in set(g["label"]):
            continue
        several = "problems" in g and bool((g["problems"] > 1).any())
        col, what = ("gap_to_optimum", "mean gap %") if several else ("mean_length", "mean length")
        if several and runs is not None:
            gaps, n = _common_gaps(runs, m)
            g = g.assign(common_gap=g["label"].map(gaps))
            col, what = "common_gap", f"mean gap % on the {n} problems every planner solved"
        r = g[g["label"] == ref].iloc[0]
        others = g[(g["label"] != ref) & g[col].notna()]
        if others.empty:
            continue
        best = others.loc[others[col].idxmin()]
        how = f"with every variant tuned alike ({budget})" if budget else "with every variant tuned alike"
        ours, theirs = r[col], best[col]
        tied = others.loc[(others[col] - ours).abs() <= tol, "label"].tolist()
        if tied:
            tail = f"{ours:.2f} over {int(r['problems'])} problems" if several else f"{ours:.2f}; optimum {r['optimum']:.2f}"
            out.append(f"{m}: {how}, {ref} shares the lead in {what} with {', '.join(tied)} ({tail}).")
        elif ours < theirs:
            out.append(f"{m}: {how}, {ref} still leads in {what} ({ours:.2f} against the best other, "
                       f"{best['label']}, {theirs:.2f}).")
        else:
            out.append(f"{m}: {how}, {ref} does not lead in {what}: {best['label']} is {'lower' if several else 'shorter'} "
                       f"({theirs:.2f} against {ours:.2f}).")
    return out


def _clocked(runs: pd.DataFrame) -> dict[str, bool]:
    """Per label: whether its runs record a clock per iteration (OMPL), i.e. iterations that are not ACO generations."""
    return {label: bool(g["history_time"].notna().any()) if "history_time" in g else False
            for label, g in runs.groupby("label", sort=False)}


def planner_families(runs: pd.DataFrame) -> dict[str, str]:
    """Per label: the planner's family, whose iterations and turn counts mean the same thing: the package its class
    lives in (planbench_aco, planbench_search, planbench_kinematic, ...), from the installed registry, else the
    planner's name; planners recording a clock per iteration (OMPL's anytime planners) are one family."""
    from planbench.registry import registry

    reg = registry()
    out = {}
    for label, g in runs.groupby("label", sort=False):
        if "history_time" in g and bool(g["history_time"].notna().any()):
            out[label] = "anytime"
            continue
        name = str(g["planner"].iloc[0]) if "planner" in g else str(label)
        try:
            out[label] = reg.planner(name).__module__.split(".")[0]
        except Exception:  # not installed here: its own family
            out[label] = name
    return out


def _leaders(values: pd.Series, lowest: bool = True) -> tuple[list[str], float]:
    """The labels at the best value, ties (within TIE_RTOL) included, and that value."""
    v = values.dropna()
    best = float(v.min() if lowest else v.max())
    return [l for l, x in v.items() if tied(float(x), best) or x == best], best


def _ends(values: pd.Series, fmt: str, unit: str = "") -> str:
    """"A (1.00); highest B 2.00" with ties named together at either end."""
    low, lo = _leaders(values, True)
    high, hi = _leaders(values, False)
    if tied(lo, hi) or lo == hi:
        return f"{', '.join(low)} (all {format(lo, fmt)}{unit})"
    return f"{', '.join(low)} ({format(lo, fmt)}{unit}; highest {', '.join(high)} {format(hi, fmt)}{unit})"


def path_families(runs: pd.DataFrame) -> dict[str, str]:
    """Per label, the kind of final path, whose turn counts mean the same thing: "grid polyline" for an unsmoothed
    grid-search or ACO path (cell-centre moves), "curve" for a smoothed, OMPL or kinematic one (dense samples whose
    turning stretches depend on refinement)."""
    planners = planner_families(runs)
    out = {}
    for label, g in runs.groupby("label", sort=False):
        smoothed = bool(g["smoother"].fillna("").astype(bool).any()) if "smoother" in g else False
        grid = planners.get(label) in ("planbench_search", "planbench_aco")
        out[label] = "grid polyline" if grid and not smoothed else "curve"
    return out


def _gap_sentence(r: pd.DataFrame, ok: pd.DataFrame, what: str) -> str:
    """Lowest mean gap, compared only on the problems every planner solved (and saying how many): a gap over the 70
    problems one planner solved is not comparable with another's over 100. To the continuous optimum where recorded."""
    from planbench.harness.results import problem_ids

    col, ref = ("gap_pct", "continuous optimum") if ok["gap_pct"].notna().any() else ("grid_gap_pct", "grid optimum")
    labels = set(ok["label"])  # the planners with a (drivable) final path at all: the others have no gap to compare
    pid = problem_ids(ok)
    solved = ok.groupby(pid)["label"].agg(lambda x: set(x) >= labels)
    common = set(solved[solved].index)
    if not common:
        return f"no problem has a {what}final path of every planner with one, so their {what}gaps are not compared"
    c = ok[pid.isin(common)]
    gap = pd.Series({l: gap_summary(g[col], problem_ids(g)).mean_gap for l, g in c.groupby("label", sort=False)})
    every = "every planner solved" if labels == set(r["label"]) else f"every planner with a {what}final path solved"
    return (f"lowest mean gap of the {what}final paths to each problem's {ref}, on the {len(common)} of "
            f"{r['problem'].nunique()} problems {every}: {_ends(gap, '.2f', ' %')}")


def _time_sentence(r: pd.DataFrame, ok: pd.DataFrame, what: str) -> str:
    """Fastest to a final path, on this machine: a lead inside the runs' own spread (the leader's and the runner-up's
    interquartile ranges overlap) is no win; CPU seconds where every run has them, else wall."""
    from planbench.harness.results import time_clock

    col, clock = time_clock(r)
    g = ok.groupby("label", sort=False)[col]
    t = g.median() * 1e3
    missing = [l for l, v in t.items() if not np.isfinite(v)]
    t = t.dropna()
    head = f"fastest to a {what}final path on this machine (median {clock} ms, smoother included)"
    tail = f"; not timed (smoother time not recorded): {', '.join(missing)}" if missing else ""
    if len(t) < 2:
        return f"{head}: {_ends(t, '.1f', ' ms')}{tail}" if len(t) else f"not timed: {', '.join(missing)}"
    lo, hi = g.quantile(0.25) * 1e3, g.quantile(0.75) * 1e3
    leaders, _ = _leaders(t, True)
    rest = [l for l in t.sort_values(kind="stable").index if l not in leaders]
    reach = max(hi[l] for l in leaders)
    if rest and reach >= lo[rest[0]]:  # the runner-up's spread reaches the leaders': within noise, no win
        close = leaders + [l for l in rest if reach >= lo[l]]
        return (f"{head}: no clear fastest: {', '.join(f'{l} ({t[l]:.1f})' for l in close)} lie within each other's "
                f"interquartile range of run times{tail}")
    return f"{head}: {_ends(t, '.1f', ' ms')}" + (", beyond the runs' spread" if rest else "") + tail


def summary_sentences(runs: pd.DataFrame, turning_radius: float | None = None) -> list[str]:
    """One sentence per map: who wins on final length, time and time to a first path (and drivability), every figure
    taken over valid final paths (smoothed where a smoother ran) and, for a turning radius, drivable ones; a final
    path's time includes its smoother's; equal values within TIE_RTOL are named together."""
    out = []
    for m in dict.fromkeys(runs["map"]):
        r = final_paths(runs[runs["map"] == m])
        ok = r[r["valid"] & r["final_valid"].astype(bool)]
        if ok.empty:
            out.append(f"{m}: no planner returned an accepted path.")
            continue
        parts = []
        if turning_radius:
            rad = ok["final_min_turn_radius"].to_numpy(dtype=float)
            ok = ok.assign(drivable=np.isnan(rad) | (rad * DRIVABLE_SLACK >= turning_radius))
            share = ok.groupby("label", sort=False)["drivable"].sum() / r.groupby("label", sort=False).size()
            leaders, best = _leaders(share.fillna(0.0), lowest=False)
            parts.append(f"drivable in the most runs: {', '.join(leaders)} ({best:.0%})")
            ok = ok[ok["drivable"]]
            if ok.empty:
                parts.append("no drivable path at all")
                out.append(f"{m}: " + "; ".join(parts) + ".")
                continue
            what = "drivable "
        else:
            what = ""
        if r["problem"].nunique() > 1:  # lengths of different problems are not pooled: gaps to each one's optimum
            parts.append(_gap_sentence(r, ok, what))
        else:
            mean = ok.groupby("label", sort=False)["final_length"].mean()
            parts.append(f"shortest {what}final mean length: {_ends(mean, '.2f')}")
        succ = (r["valid"] & r["final_valid"].astype(bool)).groupby(r["label"], sort=False).mean()
        if succ.min() < 1:
            low, v = _leaders(succ, True)
            parts.append(f"lowest success: {', '.join(low)} ({v:.0%})")
        families = path_families(r)
        for family in dict.fromkeys(families.values()):  # a grid polyline's turns are not a curve's turning stretches
            turns = ok[ok["label"].map(families) == family].groupby("label", sort=False)["final_turns"].mean()
            if turns.notna().sum() > 1:
                parts.append(f"fewest turns of the {what}{family} final paths: {_ends(turns, '.1f')}")
        if len(set(families.values())) > 1:
            hc = ok.groupby("label", sort=False)["final_heading_change"].mean()
            if hc.notna().sum() > 1:
                parts.append(f"least heading change of the {what}final paths (across path families): "
                             f"{_ends(hc, '.2f', ' rad')}")
        parts.append(_time_sentence(r, ok, what))
        first = {l: median_first_solution_s(g) * 1e3 for l, g in ok.groupby("label", sort=False)}
        clocked = _clocked(r)
        anytime = pd.Series({l: v for l, v in first.items() if clocked.get(l) and np.isfinite(v)}, dtype=float)
        if len(anytime):
            low, v = _leaders(anytime, True)
            parts.append(f"first path soonest among the OMPL planners: {', '.join(low)} ({v:.0f} ms median)")
        out.append(f"{m}: " + "; ".join(parts) + ".")
    return out
