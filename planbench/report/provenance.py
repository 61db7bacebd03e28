"""The report's "What ran" section: software, machine, executor and each entry's effective parameters, from the
provenance the store recorded when the runs were made (planbench.harness.provenance)."""
from __future__ import annotations

import json
from datetime import datetime, timezone

import numpy as np
import pandas as pd

from planbench.harness.provenance import PACKAGES, Session

ENVIRONMENT_COLUMNS = ["planbench", "git commit", "python", *PACKAGES[1:], "processor", "cores", "os", "executor"]


def _date(t: float) -> str:
    return datetime.fromtimestamp(float(t), tz=timezone.utc).strftime("%Y-%m-%d %H:%M UTC")


def run_dates(runs: pd.DataFrame) -> str:
    """The first and last run's finishing dates (UTC)."""
    t = runs["finished"].dropna().astype(float) if "finished" in runs else pd.Series(dtype=float)
    if t.empty:
        return "The store records no run dates."
    return f"Runs made from {_date(t.min())} to {_date(t.max())} ({len(runs)} runs)."


def environment_table(sessions: list[Session], runs: pd.DataFrame) -> pd.DataFrame:
    """One row per recorded session (a `planbench run` that computed runs): when, how many of this report's runs it
    made, and on what software, machine and executor."""
    finished = runs["finished"].dropna().astype(float).to_numpy() if "finished" in runs else np.zeros(0)
    rows = []
    for i, s in enumerate(sessions):
        end = sessions[i + 1].recorded if i + 1 < len(sessions) else np.inf
        made = int(((finished >= s.recorded) & (finished < end)).sum())
        if not made:
            continue
        env = s.environment
        rows.append({"session": _date(s.recorded), "runs": made,
                     **{c: "-" if env.get(c) in (None, "") else str(env.get(c)) for c in ENVIRONMENT_COLUMNS}})
    return pd.DataFrame(rows, columns=["session", "runs", *ENVIRONMENT_COLUMNS])


def _params_text(values: dict) -> str:
    return ", ".join(f"{k}={v}" for k, v in values.items()) or "(none)"


def entry_records(sessions: list[Session], runs: pd.DataFrame, registry=None) -> tuple[dict[tuple[str, str], dict], list[str]]:
    """(experiment, label) -> the entry's recorded planner, distribution, versions and effective parameters: from the
    latest session that ran it; an entry no session recorded (runs made before provenance was kept) is resolved from
    its stored overrides with the installed planners and named in the second value."""
    recorded: dict[tuple[str, str], dict] = {}
    for s in sessions:
        for e in s.entries:
            recorded[(e["experiment"], e["label"])] = e
    out, resolved = {}, []
    for (ex, label), g in runs.groupby(["experiment", "label"], sort=False):
        e = recorded.get((ex, label))
        if e is None:
            e = _resolve(ex, label, g, registry)
            resolved.append(f"{ex}/{label}")
        out[(ex, label)] = e
    return out, resolved


def entries_table(sessions: list[Session], runs: pd.DataFrame, registry=None) -> tuple[pd.DataFrame, list[str]]:
    """Per experiment and label: planner, distribution and version, effective parameters (defaults included) and the
    smoother's (see entry_records)."""
    records, resolved = entry_records(sessions, runs, registry)
    rows = [{"experiment": ex, "algorithm": label, "planner": e["planner"],
             "distribution": f"{e['distribution']} {e['distribution version']}".strip() or "-",
             "planner version": e["planner version"], "parameters": _params_text(e["params"]),
             "smoother": e["smoother"] or "-",
             "smoother parameters": _params_text(e["smoother params"]) if e["smoother"] else "-"}
            for (ex, label), e in records.items()]
    return pd.DataFrame(rows), resolved


def readings_table(records: dict[tuple[str, str], dict], registry=None) -> pd.DataFrame:
    """Every reading the entries' planners declare (planbench.readings): the paper's text, ours, why, and per
    reading the entries it applies to with their effective value of its parameter, so code and report agree."""
    from planbench.readings import readings_of
    from planbench.registry import registry as installed

    reg = registry or installed()
    rows: dict[str, dict] = {}
    for (ex, label), e in records.items():
        try:
            cls = reg.planner(e["planner"])
        except Exception:
            continue
        for r in readings_of(cls):
            if not r.applies(e["params"]):
                continue
            row = rows.setdefault(r.topic, {"reading": r.topic, "paper": r.paper, "ours": r.ours, "why": r.why,
                                            "_values": {}})
            value = f"{r.param} = {e['params'][r.param]}" if r.param else "-"
            row["_values"].setdefault(value, []).append(label)
    out = []
    for row in rows.values():
        values = row.pop("_values")
        row["entries"] = "; ".join(f"{v}: {', '.join(dict.fromkeys(ls))}" for v, ls in values.items())
        out.append(row)
    return pd.DataFrame(out, columns=["reading", "paper", "ours", "why", "entries"])


def _resolve(ex: str, label: str, g: pd.DataFrame, registry) -> dict:
    """An unrecorded entry's effective parameters: its stored overrides through the installed planner's Params."""
    import dataclasses

    from planbench.harness.provenance import _version
    from planbench.registry import registry as installed

    reg = registry or installed()
    r = g.iloc[0]
    name, smoother = str(r["planner"]), r["smoother"] if isinstance(r["smoother"], str) else ""
    overrides = json.loads(r["params"]) if isinstance(r["params"], str) and r["params"] else {}
    try:
        cls = reg.planner(name)
        params = json.loads(json.dumps(dataclasses.asdict(cls.configure(overrides).params), default=str))
    except Exception:  # a planner no longer installed: its overrides are all we know
        params = overrides
    sm_params = {}
    if smoother:
        try:
            sm_params = json.loads(json.dumps(dataclasses.asdict(reg.smoother(smoother).configure({}).params), default=str))
        except Exception:
            sm_params = {}
    dist = reg.origins.get(f"planner:{name}", "")
    return {"planner": name, "distribution": dist, "distribution version": _version(dist) if dist else "",
            "planner version": str(r.get("planner_version", "")), "params": params, "smoother": smoother,
            "smoother params": sm_params}


def _stopped_by(info) -> str | None:
    """What ended a run, as the planner recorded it (``info["stopped_by"]``: budget, cap or done)."""
    if not isinstance(info, str) or "stopped_by" not in info:
        return None
    try:
        v = json.loads(info).get("stopped_by")
    except (ValueError, AttributeError):
        return None
    return v if v in ("budget", "cap", "done") else None


def task_table(runs: pd.DataFrame, meta: dict[str, dict], camp: dict) -> pd.DataFrame:
    """Per experiment and entry, the task every planner of it faced (robot, start pose, budget, turning radius) and
    what ended its runs: the budget, a cap (iterations, nodes) or the planner finishing, counted from the runs."""
    rows = []
    for (ex, label), g in runs.groupby(["experiment", "label"], sort=False):
        m = {**{k: camp[k] for k in ("robot_radius", "start_heading", "budget") if k in camp}, **meta.get(ex, {})}
        robot = float(m.get("robot_radius", 0) or 0)
        if "start_heading" in m:
            pose = f"{float(m['start_heading']):.4g} rad"
        else:
            pose = "facing the goal" if "turning_radius" in m else "free (geometric paths)"
        ended = g["info"].map(_stopped_by).value_counts()
        budget = m.get("budget")
        rows.append({
            "experiment": ex, "algorithm": label,
            "robot": f"disc of radius {robot:g}" if robot > 0 else "point",
            "start pose": pose,
            "budget s": f"{float(budget):g}" if budget is not None else "-",
            "turning radius": f"{float(m['turning_radius']):g}" if "turning_radius" in m else "-",
            "runs": len(g),
            "ended by budget": int(ended.get("budget", 0)), "ended by a cap": int(ended.get("cap", 0)),
            "finished": int(ended.get("done", 0)), "not recorded": int(len(g) - ended.sum()),
        })
    return pd.DataFrame(rows)
