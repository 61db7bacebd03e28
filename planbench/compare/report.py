"""A report's "Since base" section (`planbench report NEW --base BASE`): the comparison's verdicts as a table."""
from __future__ import annotations

from pathlib import Path as FsPath

import pandas as pd

from planbench.compare.matching import METRICS, available_metrics, load_side, match
from planbench.compare.output import HEAD, provenance_lines, rows, verdict_line
from planbench.compare.verdicts import compare_matching


def since_base(base_path: str | FsPath, new_path: str | FsPath, campaign: str, alpha: float = 0.05):
    """The section (planbench.report.build.Section) comparing the report's campaign with the same campaign, or else
    every campaign, of the base store: the verdict line, one row per entry and metric, and what was not matched."""
    from planbench.harness.store import campaigns_in
    from planbench.report.build import Section

    new = load_side(new_path, campaign)
    base = load_side(base_path, campaign if campaign in campaigns_in(base_path) else None)
    metrics = available_metrics(base, new)
    matching = match(base, new, metrics)
    results = compare_matching(matching, metrics, alpha)
    s = Section("Since base")
    s.text(f"This store against the base `{FsPath(base_path).name}`, paired per problem (problems by map content, "
           "corner rule, start, goal and robot; runs by seed): Wilcoxon signed-rank tests over problems with the "
           "Hodges-Lehmann shift (new - base) and its interval, McNemar's mid-p test for success, Holm-corrected "
           f"within the path metrics and within the machine metrics (alpha {alpha:g}).")
    s.text(verdict_line(results))
    if results:
        s.table("since-base", pd.DataFrame(rows(results), columns=HEAD),
                f"Each entry's change since the base; gap to the {new.gap_reference}; cpu_time is the final path's "
                f"{new.time_clock} in ms.")
    moved = [f"{r.label} {METRICS[r.metric].title}: worse on " + ", ".join(f"{pid} ({v:+.3g})" for pid, v in r.worse)
             for r in results if r.verdict == "regressed" and r.worse]
    notes = matching.notes + [f"{p.experiment} {p.base_label}: {n}" for p in matching.pairs for n in p.notes]
    if moved or notes:
        s.items(moved + [f"not matched: {n}" for n in notes])
    if any(METRICS[r.metric].family == "machine" for r in results):
        s.items(provenance_lines(base, new))
    return s
