"""How a comparison is shown: a terminal table, CSV, or Markdown sized for a pull-request comment (verdict line first).

Time and memory verdicts carry the machine caveat: both stores' sessions (machine, executor and, where recorded, the
session's load and CPU/wall ratio) are shown, and two stores from different machines are warned about.
"""
from __future__ import annotations

import csv
import io
import math
from datetime import datetime, timezone

from planbench.compare.matching import METRICS, Matching, Side
from planbench.compare.stats import SuccessChange
from planbench.compare.verdicts import MetricResult

MACHINE_KEYS = ("processor", "cores", "os")


def _f(v: float, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if v == 0:
        return "0"
    return f"{v:.{digits}g}" if abs(v) < 10 ** digits else f"{v:.0f}"


def _p(v: float) -> str:
    return "-" if v is None or math.isnan(v) else ("<1e-4" if v < 1e-4 else f"{v:.4f}")


def _signed(v: float) -> str:
    s = _f(v)
    return ("+" + s) if isinstance(v, float) and v > 0 and s[0] != "+" else s


def shift_text(r: MetricResult) -> str:
    """The shift with its interval, or for success the problems up / down and the change in success rate."""
    t = r.test
    if isinstance(t, SuccessChange):
        return f"{_signed(100 * (t.new_rate - t.base_rate))} pp ({t.up} up, {t.down} down)"
    return f"{_signed(t.shift)} [{_f(t.ci_low)}, {_f(t.ci_high)}]"


def verdict_line(results: list[MetricResult]) -> str:
    """One line: what regressed, what improved, or that nothing changed significantly."""
    reg = [r for r in results if r.verdict == "regressed"]
    imp = [r for r in results if r.verdict == "improved"]
    name = lambda r: f"{r.label} {METRICS[r.metric].title} ({shift_text(r)})"  # noqa: E731
    if not results:
        return "planbench compare: nothing to compare (no matched entry and problem)"
    if not reg and not imp:
        return f"planbench compare: no significant change ({len(results)} tests, {len({r.label for r in results})} entries)"
    parts = []
    if reg:
        parts.append("REGRESSED: " + "; ".join(map(name, reg)))
    if imp:
        parts.append("improved: " + "; ".join(map(name, imp)))
    return "planbench compare: " + " | ".join(parts)


HEAD = ["experiment", "entry", "metric", "problems", "base median", "new median", "shift [CI]", "W", "p", "p Holm",
        "verdict"]


def rows(results: list[MetricResult]) -> list[list[str]]:
    out = []
    for r in results:
        t = r.test
        w = "-" if isinstance(t, SuccessChange) else _f(t.w, 6)
        out.append([r.experiment, r.label, METRICS[r.metric].name, str(r.n), _f(r.base_median), _f(r.new_median),
                    shift_text(r), w, _p(r.p), _p(r.p_holm), r.verdict])
    return out


def _machine(env: dict) -> str:
    return ", ".join(f"{env.get(k)}" for k in MACHINE_KEYS if env.get(k) is not None) or "unknown machine"


def _num(v) -> float | None:
    return float(v) if isinstance(v, (int, float)) and math.isfinite(float(v)) else None


def _load(session) -> str:
    """How busy the machine was, where the session recorded it: the load average at its start and end, and its
    runs' CPU / wall ratio (below 1: the runs waited for a core)."""
    load = getattr(session, "load", None) or {}
    parts = []
    start, end, ratio = _num(load.get("load_start")), _num(load.get("load_end")), _num(load.get("cpu_per_wall"))
    if start is not None or end is not None:
        parts.append(f"load {_f(start) if start is not None else '?'} -> {_f(end) if end is not None else '?'}")
    if ratio is not None:
        parts.append(f"CPU/wall {ratio:.2f}")
    return "; ".join(parts)


def provenance_lines(base: Side, new: Side) -> list[str]:
    """Both stores' sessions, and a warning when the machines differ (times then compare machines, not code)."""
    lines, machines = [], {}
    for tag, side in (("base", base), ("new", new)):
        machines[tag] = {_machine(s.environment) for _, s in side.sessions}
        if not side.sessions:
            lines.append(f"{tag} {side.path}: no sessions recorded (a store from before provenance)")
        for camp, s in side.sessions:
            when = datetime.fromtimestamp(s.recorded, timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
            load = _load(s)
            lines.append(f"{tag} {side.path.name} [{camp}] {when}: {_machine(s.environment)}; "
                         f"{s.environment.get('executor', '?')}; planbench {s.environment.get('planbench', '?')} "
                         f"{s.environment.get('git commit') or ''}".rstrip() + (f"; {load}" if load else ""))
    if machines["base"] and machines["new"] and machines["base"] != machines["new"]:
        lines.append("WARNING: the stores were measured on different machines; time and memory changes may be the "
                     "machine's, not the code's")
    return lines


def _times_compared(results: list[MetricResult]) -> bool:
    return any(METRICS[r.metric].family == "machine" for r in results)


def terminal(results: list[MetricResult], matching: Matching, base: Side, new: Side) -> str:
    """The verdict line, the table, the problems that moved most for each changed metric, what was not matched."""
    table = rows(results)
    widths = [max(len(h), *(len(r[i]) for r in table)) if table else len(h) for i, h in enumerate(HEAD)]
    out = [verdict_line(results), ""]
    out.append("  ".join(h.ljust(w) for h, w in zip(HEAD, widths)))
    out += ["  ".join(v.ljust(w) for v, w in zip(r, widths)) for r in table]
    out.append(f"gap to the {base.gap_reference}; cpu_time: the final path's {base.time_clock} in ms; shift: the "
               "Hodges-Lehmann estimate of new - base with its confidence interval")
    for r in results:
        if not (r.worse or r.better) or not (r.significant or r.metric == "final_length"):
            continue
        out.append(f"\n{r.label} {METRICS[r.metric].title}: moved most (new - base)")
        out += [f"  worse  {_signed(v):>8}  {pid}" for pid, v in r.worse]
        out += [f"  better {_signed(v):>8}  {pid}" for pid, v in r.better]
    weak = [f"{r.label} {r.metric}" for r in results if r.underpowered]
    if weak:
        out.append(f"\ntoo few changed problems for a verdict (no test of them could reach alpha after Holm): "
                   + ", ".join(weak))
    notes = matching.notes + [f"{p.experiment} {p.base_label}: {n}" for p in matching.pairs for n in p.notes]
    versions = [f"{p.experiment} {p.base_label}: planner version {p.base_version} -> {p.new_version}"
                for p in matching.pairs if p.base_version != p.new_version]
    if versions or notes or matching.caveats:
        out.append("")
        out += matching.caveats + versions + [f"not matched: {n}" for n in notes]
    if _times_compared(results):
        out += ["", "where the times were measured:"] + provenance_lines(base, new)
    return "\n".join(out)


def markdown(results: list[MetricResult], matching: Matching, base: Side, new: Side) -> str:
    """For a pull-request comment: the verdict line, then one table (and the caveats as one line each)."""
    out = [f"**{verdict_line(results)}**", "", "| " + " | ".join(HEAD) + " |", "|" + "---|" * len(HEAD)]
    out += ["| " + " | ".join(c.replace("|", "/") for c in r) + " |" for r in rows(results)]
    unmatched = len(matching.notes) + sum(len(p.notes) for p in matching.pairs)
    tail = list(matching.caveats)
    if unmatched:
        tail.append(f"{unmatched} things not matched (see `planbench compare` in a terminal)")
    if _times_compared(results) and any(l.startswith("WARNING") for l in provenance_lines(base, new)):
        tail.append("times measured on different machines")
    if tail:
        out += ["", "_" + "; ".join(tail) + "_"]
    return "\n".join(out)


CSV_HEAD = ["experiment", "entry", "metric", "problems", "base_median", "new_median", "shift", "ci_low", "ci_high",
            "ci_method", "w", "r_plus", "r_minus", "up", "down", "p", "p_holm", "verdict", "worse", "better"]


def to_csv(results: list[MetricResult]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_HEAD)
    for r in results:
        t = r.test
        s = isinstance(t, SuccessChange)
        moved = lambda xs: "; ".join(f"{pid}: {v:+.6g}" for pid, v in xs)  # noqa: E731
        w.writerow([r.experiment, r.label, r.metric, r.n, f"{r.base_median:.6g}", f"{r.new_median:.6g}", f"{r.shift:.6g}",
                    "" if s else f"{t.ci_low:.6g}", "" if s else f"{t.ci_high:.6g}", "" if s else t.ci_method,
                    "" if s else f"{t.w:.6g}", "" if s else f"{t.r_plus:.6g}", "" if s else f"{t.r_minus:.6g}",
                    t.up if s else "", t.down if s else "", f"{r.p:.6g}", f"{r.p_holm:.6g}", r.verdict,
                    moved(r.worse), moved(r.better)])
    return buf.getvalue()


def per_problem_csv(matching: Matching, metrics: list[str]) -> str:
    """Every matched problem's paired values: one row per entry, problem and metric (base, new, new - base)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["experiment", "entry", "problem", "corner", "start", "goal", "runs", "metric", "base", "new", "change"])
    for pair in matching.pairs:
        label = pair.base_label if pair.base_label == pair.new_label else f"{pair.base_label} -> {pair.new_label}"
        for r in pair.problems.itertuples():
            for m in metrics:
                b, a = getattr(r, f"base_{m}"), getattr(r, f"new_{m}")
                d = a - b if math.isfinite(a) and math.isfinite(b) else math.nan
                w.writerow([pair.experiment, label, r.problem, r.corner, f"{r.start_x},{r.start_y}", f"{r.goal_x},{r.goal_y}",
                            r.runs, m, f"{b:.9g}", f"{a:.9g}", f"{d:.9g}"])
    return buf.getvalue()
