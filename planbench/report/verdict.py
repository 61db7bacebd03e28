"""The suite's answer in plain sentences: does the reference planner's lead over its rivals hold across problems?

A lead holds when the Friedman test finds a difference, the reference has the best mean rank among
itself and its rivals (the spec's ``rivals``, default every other planner) and the Nemenyi test separates
it from each of them; it holds only in part when some rival is within the critical difference; it does
not hold when a rival ranks better; and there is none either way when Friedman finds no difference.
"""
from __future__ import annotations

import pandas as pd

from planbench.report.stats import ALPHA
from planbench.report.suite_stats import FriedmanResult


def lead_sentences(result: FriedmanResult, runs: pd.DataFrame, ref: str, rivals: list[str] | None) -> list[str]:
    """Where ``ref`` stands among ``rivals`` over the experiment's problems, with ranks, success rates and p-values."""
    ranks = result.mean_ranks
    if ref not in ranks.index:
        return []
    rivals = [r for r in (rivals or [l for l in ranks.index if l != ref]) if r in ranks.index and r != ref]
    if not rivals:
        return []
    group = ranks[[ref, *rivals]].sort_values(kind="stable")
    place = list(group.index).index(ref) + 1
    success = runs.groupby("label", sort=False)["valid"].mean()
    ahead = list(group.index[:place - 1])
    close = [r for r in rivals if r not in ahead and float(result.nemenyi.loc[ref, r]) >= ALPHA]
    low, high = min(success[r] for r in rivals), max(success[r] for r in rivals)
    spread = f"{low:.0%}" if f"{low:.0%}" == f"{high:.0%}" else f"{low:.0%} to {high:.0%}"
    out = [f"Across {result.problems} problems (Friedman p = {result.p_value:.2g}), {ref} has mean rank {ranks[ref]:.2f}: "
           f"{_ordinal(place)} of {len(group)} among itself and its rivals ({', '.join(rivals)}), and it solved "
           f"{success.get(ref, float('nan')):.0%} of its runs (rivals: {spread})."]
    if result.p_value >= ALPHA:
        out.append(f"The Friedman test finds no difference among the planners (p = {result.p_value:.2g} >= {ALPHA:g}), "
                   f"so this suite shows no lead for {ref} or against it.")
    elif ahead:
        p = lambda r: float(result.nemenyi.loc[ref, r])  # noqa: E731
        sig = [r for r in ahead if p(r) < ALPHA]
        same = [r for r in ahead if p(r) >= ALPHA]
        parts = []
        if sig:
            parts.append("significantly ahead of it (Nemenyi) are "
                         + ", ".join(f"{r} ({ranks[r]:.2f}, p = {p(r):.2g})" for r in sig))
        if same:
            parts.append(", ".join(f"{r} ({ranks[r]:.2f}, p = {p(r):.2g})" for r in same)
                         + f" {'ranks' if len(same) == 1 else 'rank'} ahead but "
                         + ("is" if len(same) == 1 else "are") + " indistinguishable from it (Nemenyi p >= "
                         + f"{ALPHA:g})")
        out.append(f"Its lead does not hold across the suite: {'; '.join(parts)}." if sig else
                   f"No planner is significantly ahead of it, and it does not lead either: {'; '.join(parts)}.")
    elif close:
        who = ", ".join(f"{r} (p = {float(result.nemenyi.loc[ref, r]):.2g})" for r in close)
        out.append(f"Its lead holds in rank, but the Nemenyi test cannot tell it apart from {who}.")
    else:
        out.append(f"Its lead holds across the suite: it ranks first among its rivals and the Nemenyi test separates it "
                   f"from each of them (p < {ALPHA:g}).")
    others = sorted((l for l in ranks.index if l not in group.index and ranks[l] < ranks[ref]), key=ranks.get)
    if others:
        sig = [l for l in others if float(result.nemenyi.loc[ref, l]) < ALPHA]
        same = [l for l in others if l not in sig]
        text = []
        if sig:
            text.append(f"{', '.join(f'{l} ({ranks[l]:.2f})' for l in sig)} significantly ahead of it")
        if same:
            text.append(f"{', '.join(f'{l} ({ranks[l]:.2f})' for l in same)} ahead in rank but indistinguishable from it "
                        f"(Nemenyi p >= {ALPHA:g})")
        out.append(f"Outside its rivals: {'; '.join(text)}.")
    return out


def _ordinal(n: int) -> str:
    return f"{n}{'th' if 10 <= n % 100 <= 20 else {1: 'st', 2: 'nd', 3: 'rd'}.get(n % 10, 'th')}"
