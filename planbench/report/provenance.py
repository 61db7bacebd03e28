"""The report's "What ran" section: software, machine, executor and each entry's effective parameters, from the
provenance the store recorded when the runs were made (planbench.harness.provenance)."""
from __future__ import annotations

import json
from datetime import datetime, timezone

import numpy as np
import pandas as pd

from planbench.harness.provenance import PACKAGES, Session

ENVIRONMENT_COLUMNS = ["planbench", "git commit", "python", *PACKAGES[1:], "processor", "cores", "os", "executor"]
LOAD_COLUMNS = ["load at start", "load at end", "CPU / wall"]
# A session ran on an oversubscribed machine when its runs got less than MIN_CPU_PER_WALL CPU seconds per wall second
# (they waited for a core a fifth of their time or more), or when the 1-minute load average at its start or end
# exceeded the machine's cores (more runnable processes than cores: its own workers and everyone else's).
MIN_CPU_PER_WALL = 0.8


def _date(t: float) -> str:
    return datetime.fromtimestamp(float(t), tz=timezone.utc).strftime("%Y-%m-%d %H:%M UTC")


def run_dates(runs: pd.DataFrame) -> str:
    """The first and last run's finishing dates (UTC)."""
    t = runs["finished"].dropna().astype(float) if "finished" in runs else pd.Series(dtype=float)
    if t.empty:
        return "The store records no run dates."
    return f"Runs made from {_date(t.min())} to {_date(t.max())} ({len(runs)} runs)."


def _made(sessions: list[Session], runs: pd.DataFrame) -> list[tuple[Session, int]]:
    """The sessions that made runs of this report, each with how many (a run belongs to the last session begun before
    it finished)."""
    finished = runs["finished"].dropna().astype(float).to_numpy() if "finished" in runs else np.zeros(0)
    out = []
    for i, s in enumerate(sessions):
        end = sessions[i + 1].recorded if i + 1 < len(sessions) else np.inf
        made = int(((finished >= s.recorded) & (finished < end)).sum())
        if made:
            out.append((s, made))
    return out


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and bool(np.isfinite(v))


def _figure(v) -> str:
    return f"{float(v):.2f}" if _finite(v) else "-"


def _loads(load: dict) -> list[float]:
    """The finite load averages of a session's record (at its start and end)."""
    return [float(v) for v in (load.get("load_start"), load.get("load_end")) if _finite(v)]


def environment_table(sessions: list[Session], runs: pd.DataFrame) -> pd.DataFrame:
    """One row per recorded session (a `planbench run` that computed runs): when, how many of this report's runs it
    made, on what software, machine and executor, and how busy the machine was (load average at its start and end,
    its runs' CPU seconds per wall second; "-" for a session recorded before planbench kept them)."""
    rows = []
    for s, made in _made(sessions, runs):
        env, load = s.environment, s.load
        rows.append({"session": _date(s.recorded), "runs": made,
                     **{c: "-" if env.get(c) in (None, "") else str(env.get(c)) for c in ENVIRONMENT_COLUMNS},
                     "load at start": _figure(load.get("load_start")), "load at end": _figure(load.get("load_end")),
                     "CPU / wall": _figure(load.get("cpu_per_wall"))})
    return pd.DataFrame(rows, columns=["session", "runs", *ENVIRONMENT_COLUMNS, *LOAD_COLUMNS])


def oversubscribed(load: dict) -> bool:
    """The rule above (MIN_CPU_PER_WALL, load average over the cores) on one session's load record; False when unknown."""
    ratio, cores = load.get("cpu_per_wall"), load.get("cores") or 0
    return (_finite(ratio) and ratio < MIN_CPU_PER_WALL) or (cores > 0 and max(_loads(load), default=0.0) > cores)


def load_warning(sessions: list[Session], runs: pd.DataFrame) -> str | None:
    """One sentence when a session that made this report's runs ran on an oversubscribed machine, else None."""
    made = _made(sessions, runs)
    busy = [(s, n) for s, n in made if oversubscribed(s.load)]
    if not busy:
        return None
    peak = max((v for s, _ in busy for v in _loads(s.load)), default=0.0)
    ratios = [s.load["cpu_per_wall"] for s, _ in busy if _finite(s.load.get("cpu_per_wall"))]
    cores = max(int(s.load.get("cores") or 0) for s, _ in busy)
    got = f", and its runs got as little as {min(ratios):.2f} CPU second per wall second" if ratios else ""
    return (f"Warning: the machine was oversubscribed while {sum(n for _, n in busy)} of these {len(runs)} runs were made "
            f"({len(busy)} of {len(made)} sessions; load average up to {peak:.1f} on {cores} cores{got}), so their wall-clock "
            "times are longer and less repeatable than on a quiet machine (budgets on the CPU clock still gave each run its "
            "CPU seconds).")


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


def _applied(params: dict, budget: float | None, robot: float | None) -> dict:
    """The parameters as they applied to the runs: a run's budget replaces a planner's own ``time_limit``, the
    experiment's disc robot its ``robot_radius`` (the harness poses both on the problem), each said so."""
    out = dict(params)
    if budget is not None and "time_limit" in out:
        out["time_limit"] = f"{budget:g} (the run's budget; own {params['time_limit']})"
    if robot and "robot_radius" in out:
        out["robot_radius"] = f"{robot:g} (the experiment's robot; own {params['robot_radius']})"
    return out


def entries_table(sessions: list[Session], runs: pd.DataFrame, registry=None, meta: dict | None = None,
                  camp: dict | None = None) -> tuple[pd.DataFrame, list[str]]:
    """Per experiment and label: planner, distribution and version, effective parameters (defaults included, as they
    applied to the runs: see _applied) and the smoother's (see entry_records)."""
    records, resolved = entry_records(sessions, runs, registry)
    budgets = runs.groupby(["experiment", "label"], sort=False)["budget"].first() if "budget" in runs else {}

    def robot_of(ex: str) -> float | None:
        m = {**{k: v for k, v in (camp or {}).items() if k == "robot_radius"}, **(meta or {}).get(ex, {})}
        return float(m["robot_radius"]) if m.get("robot_radius") else None

    def budget_of(key) -> float | None:
        b = budgets.get(key) if len(budgets) else None
        return float(b) if b is not None and b == b else None

    rows = [{"experiment": ex, "algorithm": label, "planner": e["planner"],
             "distribution": f"{e['distribution']} {e['distribution version']}".strip() or "-",
             "planner version": e["planner version"],
             "parameters": _params_text(_applied(e["params"], budget_of((ex, label)), robot_of(ex))),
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
            value += _not_as_read(cls, r.param, e)
            row["_values"].setdefault(value, []).append(label)
    out = []
    for row in rows.values():
        values = row.pop("_values")
        row["entries"] = "; ".join(f"{v}: {', '.join(dict.fromkeys(ls))}" for v, ls in values.items())
        out.append(row)
    return pd.DataFrame(out, columns=["reading", "paper", "ours", "why", "entries"])


def _not_as_read(cls, param: str | None, entry: dict) -> str:
    """What an entry ran instead of the reading: a value other than the planner's default (the reading is stated for
    the default), or a switch that only picks the planner's default smoother when the entry ran another smoother."""
    import dataclasses

    if param is None:
        return ""
    params = entry["params"]
    try:
        default = next(f.default for f in dataclasses.fields(cls.Params) if f.name == param)
    except Exception:
        return ""
    if json.loads(json.dumps(default, default=str)) != params.get(param):
        return " (another reading than ours)"
    try:  # does this switch choose the planner's default smoother? then it applied only if that smoother ran
        on = cls.configure({**params, param: True}).default_smoother()
        off = cls.configure({**params, param: False}).default_smoother()
    except Exception:
        return ""
    if on and not off and params.get(param) is True and "smoother" in entry and (entry["smoother"] or "") != on:
        return f" (not run: smoother {entry.get('smoother') or 'none'})"
    return ""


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


def task_table(runs: pd.DataFrame, meta: dict[str, dict], camp: dict, records: dict | None = None) -> pd.DataFrame:
    """Per experiment and entry, the task every planner of it faced (robot, start pose, budget and its clock, turning
    radius) and what ended its runs: the budget, a cap (iterations, nodes) or the planner finishing, counted from the
    runs. The clock is the one the session recorded (``records``, see entry_records); an entry recorded before
    planbench kept it ran on the wall clock, as every budget did then."""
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
            "budget clock": ((records or {}).get((ex, label), {}).get("budget clock") or "wall") if budget is not None else "-",
            "turning radius": f"{float(m['turning_radius']):g}" if "turning_radius" in m else "-",
            "runs": len(g),
            "ended by budget": int(ended.get("budget", 0)), "ended by a cap": int(ended.get("cap", 0)),
            "finished": int(ended.get("done", 0)), "not recorded": int(len(g) - ended.sum()),
        })
    return pd.DataFrame(rows)
