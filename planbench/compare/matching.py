"""What two stores (or two entries of one store) have in common: entries by label (else planner name), problems by
identity (map content, corner rule, start, goal, robot), runs by seed. Whatever is on one side only is listed.

Each run is reduced to its final path first (the smoothed path where a smoother ran and the referee accepted it,
else the planner's; its CPU time is the planner's plus the smoother's), using the store's columns where they exist and
falling back where an older store lacks them.
"""
from __future__ import annotations

import hashlib
import tomllib
from dataclasses import dataclass, field
from pathlib import Path as FsPath

import numpy as np
import pandas as pd

from planbench.errors import StoreError
from planbench.metrics import gap_pct


@dataclass(frozen=True)
class Metric:
    """One compared quantity: its run column, its words, whether lower is better, and its Holm family."""

    name: str
    title: str
    unit: str
    lower_is_better: bool = True
    family: str = "path"  # "path": what the planner computes (deterministic); "machine": what the machine measures


METRICS: dict[str, Metric] = {m.name: m for m in (
    Metric("final_length", "final length", "cells"),
    Metric("gap", "gap to optimum", "%"),
    Metric("success", "success", "share of runs", lower_is_better=False),
    Metric("turns", "turns", "turns"),
    Metric("expanded", "expanded nodes", "nodes"),
    Metric("cpu_time", "CPU time of the final path", "ms", family="machine"),
    Metric("memory", "peak memory", "MiB", family="machine"),
)}
VALUE = "value_"  # prefix of a run's final-path value of each metric (the store's own columns keep their names)
METRIC_ALIASES = {"length": "final_length", "cpu": "cpu_time", "time": "cpu_time", "rss": "memory", "gap_pct": "gap"}


@dataclass
class Side:
    """One side of a comparison: a store's runs reduced to their final paths, with problem identities."""

    path: FsPath
    runs: pd.DataFrame
    sessions: list = field(default_factory=list)
    gap_reference: str = "grid optimum"
    time_clock: str = "CPU time"


def _num(df: pd.DataFrame, col: str) -> pd.Series:
    return pd.to_numeric(df[col], errors="coerce").astype(float) if col in df else pd.Series(np.nan, index=df.index)


def _robots(spec_text: str | None) -> dict[str, str]:
    """Experiment -> its robot as recorded in the stored spec (disc radius and, for a car, turning radius)."""
    if not spec_text:
        return {}
    try:
        doc = tomllib.loads(spec_text)
    except tomllib.TOMLDecodeError:
        return {}
    camp = doc.get("campaign", {})
    exps = doc.get("experiments") or [{"name": camp.get("name", "")}]
    out = {}
    for e in exps:
        radius = float(e.get("robot_radius", camp.get("robot_radius", 0.0)) or 0.0)
        turning = e.get("turning_radius")
        out[str(e.get("name", ""))] = f"r={radius:g}" + (f",car={float(turning):g}" if turning is not None else "")
    return out


def final_view(runs: pd.DataFrame) -> tuple[pd.DataFrame, str, str]:
    """Per run the compared values of its final path; also which optimum the gap uses and which clock times are."""
    smoothed = runs["smoother"].fillna("").astype(bool) & (_num(runs, "smoothed_valid") == 1)
    valid = runs["valid"].astype(bool)
    length = _num(runs, "smoothed_length").where(smoothed, _num(runs, "length")).where(valid)
    turns = _num(runs, "smoothed_turns").where(smoothed & _num(runs, "smoothed_turns").notna(), _num(runs, "turns"))
    continuous = _num(runs, "continuous_optimum")
    if continuous.notna().any():
        gap, reference = gap_pct(length, continuous), "continuous optimum"
    else:
        gap, reference = gap_pct(length, _num(runs, "optimum")), "grid optimum"
    ran_smoother = runs["smoother"].fillna("").astype(bool)
    if "cpu_s" in runs and _num(runs, "cpu_s").notna().any():
        cpu = _num(runs, "cpu_s") + _num(runs, "smooth_cpu_s").fillna(0.0).where(ran_smoother, 0.0)
        clock = "CPU time"
    else:  # before per-run CPU time was stored: the planner's and smoother's own timing, as results shows it
        cpu = _num(runs, "time_s") + _num(runs, "smoothed_time_s").where(ran_smoother, 0.0)
        clock = "time as its worker timed it (the store records no CPU time)"
    out = pd.DataFrame({
        "final_length": length, "gap": pd.Series(gap, index=runs.index).where(valid),
        "success": valid.astype(float), "turns": turns.where(valid), "expanded": _num(runs, "expanded").where(valid),
        "cpu_time": (1e3 * cpu).where(valid), "memory": _num(runs, "peak_rss_mb").where(valid),
    }, index=runs.index)
    return out, reference, clock


# The run columns compare reads (identity, matching, final-path values, the explorer's path lookup by key): never
# the paths, histories or info, which are most of a store's bytes. Columns an older store lacks read as missing.
COLUMNS = ("key", "campaign", "experiment", "map", "grid", "problem", "corner", "start_x", "start_y", "goal_x",
           "goal_y", "optimum", "continuous_optimum", "planner", "planner_version", "label", "smoother", "seed",
           "status", "valid", "length", "turns", "time_s", "cpu_s", "expanded", "peak_rss_mb", "smoothed_valid",
           "smoothed_length", "smoothed_turns", "smoothed_time_s", "smooth_cpu_s")


def load_runs(path: FsPath, campaign: str | None = None) -> pd.DataFrame:
    """planbench.harness.results.load_runs (the runs the campaigns' latest specs ask for, in spec order), reading
    only COLUMNS."""
    from planbench.harness.results import load_runs as load_all_columns
    from planbench.harness.store import Store

    with Store(path, create=False) as store:
        have = {r[1] for r in store.db.execute("PRAGMA table_info(runs)")}
    if not have:
        return load_all_columns(path, campaign)  # no runs table: its own one-line error
    cols = [c for c in COLUMNS if c in have]
    return load_all_columns(path, campaign, columns=cols)


def load_side(path: str | FsPath, campaign: str | None = None) -> Side:
    """A store's current runs (every campaign, or one), each with its problem identity and final-path values."""
    from planbench.harness.provenance import sessions as recorded_sessions
    from planbench.harness.store import Store

    path = FsPath(path)
    runs = load_runs(path, campaign)
    with Store(path, create=False) as store:
        hashes = {}
        for camp, name, w, h, occ in store.db.execute("SELECT campaign, name, width, height, occupied FROM maps"):
            hashes[(camp, name)] = hashlib.sha256(bytes(occ or b"") + f"{h}x{w}".encode()).hexdigest()[:16]
        camps = list(dict.fromkeys(runs["campaign"]))
        robots = {c: _robots(store.spec_of(c)) for c in camps}
        sessions = [(c, s) for c in camps for s in recorded_sessions(store.db, c)]
    runs = runs.reset_index(drop=True)
    many = len(camps) > 1
    runs["experiment"] = (runs["campaign"] + "/" + runs["experiment"]) if many else runs["experiment"]
    raw_ex = runs["experiment"].str.split("/", n=1).str[-1] if many else runs["experiment"]
    camp = runs["campaign"].astype(str) + "\x1f"  # vectorised lookups: a 36,000-run store has as many rows
    map_hash = (camp + runs["grid"].astype(str)).map({f"{c}\x1f{g}": v for (c, g), v in hashes.items()})
    map_hash = map_hash.fillna("unstored:" + runs["grid"].astype(str))
    robot = (camp + raw_ex.astype(str)).map({f"{c}\x1f{e}": v for c, r in robots.items() for e, v in r.items()})
    robot = robot.fillna("r=0")
    runs["map_hash"] = map_hash
    runs["identity"] = (map_hash + "|" + runs["corner"].astype(str) + "|"
                        + runs["start_x"].astype(str) + "," + runs["start_y"].astype(str) + "|"
                        + runs["goal_x"].astype(str) + "," + runs["goal_y"].astype(str) + "|" + robot)
    runs["problem"] = runs["problem"].fillna(runs["map"])
    values, reference, clock = final_view(runs)
    return Side(path, pd.concat([runs, values.add_prefix(VALUE)], axis=1), sessions, reference, clock)


@dataclass
class Pair:
    """Two matched entries of one experiment: per problem the values of each side (over the seeds both ran)."""

    experiment: str
    base_label: str
    new_label: str
    base_version: str
    new_version: str
    problems: pd.DataFrame  # one row per matched problem: identity, problem, map, start, goal, then base_/new_ values
    notes: list[str] = field(default_factory=list)  # what could not be matched, said once each


@dataclass
class Matching:
    pairs: list[Pair]
    notes: list[str]  # entries or experiments on one side only
    caveats: list[str] = field(default_factory=list)  # what was matched though it may not be meant to be


def _names(items, most: int = 5) -> str:
    items = list(items)
    return ", ".join(map(str, items[:most])) + (f" and {len(items) - most} more" if len(items) > most else "")


def _entries(runs: pd.DataFrame, experiment: str) -> dict[str, pd.DataFrame]:
    g = runs[runs["experiment"] == experiment]
    return {label: r for label, r in g.groupby("label", sort=False)}


def _match_labels(base: dict[str, pd.DataFrame], new: dict[str, pd.DataFrame]) -> list[tuple[str, str]]:
    """By label; then a label left on each side whose planner is the only one of that name left on both sides."""
    pairs = [(l, l) for l in base if l in new]
    left_b = {l: r["planner"].iloc[0] for l, r in base.items() if l not in new}
    left_n = {l: r["planner"].iloc[0] for l, r in new.items() if l not in base}
    for lb, planner in left_b.items():
        nb = [l for l, p in left_n.items() if p == planner]
        if len(nb) == 1 and list(left_b.values()).count(planner) == 1:
            pairs.append((lb, nb[0]))
    return pairs


def pair_entries(experiment: str, b: pd.DataFrame, n: pd.DataFrame, metrics: list[str], lb: str, ln: str) -> Pair:
    """Per problem both sides ran: each metric's mean over the seeds both ran (valid runs; success over all)."""
    notes = []
    ib, inew = set(b["identity"]), set(n["identity"])
    by_name_b = b.drop_duplicates("identity").set_index("identity")["problem"]
    by_name_n = n.drop_duplicates("identity").set_index("identity")["problem"]
    names_b = [p for i, p in by_name_b.items() if i not in inew]  # in store order
    names_n = [p for i, p in by_name_n.items() if i not in ib]
    changed = [p for p in names_b if p in set(names_n)]
    if changed:
        notes.append(f"{len(changed)} problem(s) share a name but not the map, corner rule, start, goal or robot, so "
                     f"are not matched: {_names(changed)}")
    only_b = [p for p in names_b if p not in changed]
    only_n = [p for p in names_n if p not in changed]
    if only_b:
        notes.append(f"{len(only_b)} problem(s) only in base: {_names(only_b)}")
    if only_n:
        notes.append(f"{len(only_n)} problem(s) only in new: {_names(only_n)}")
    j = b.merge(n, on=["identity", "seed"], suffixes=("_b", "_n"))
    seeds_b = len(b[b["identity"].isin(inew)]) - len(j)
    seeds_n = len(n[n["identity"].isin(ib)]) - len(j)
    if seeds_b or seeds_n:
        notes.append(f"runs whose seed the other side did not run: {seeds_b} in base, {seeds_n} in new (left out)")
    cols = {f"{side}_{m}": (f"{VALUE}{m}_{s}", "mean") for m in metrics for side, s in (("base", "b"), ("new", "n"))}
    first = {c: (f"{c}_b", "first") for c in ("problem", "map", "start_x", "start_y", "goal_x", "goal_y", "corner", "grid",
                                                  "campaign", "experiment")}
    probs = j.groupby("identity", sort=False).agg(**first, runs=("seed", "size"), **cols).reset_index()
    probs = probs.rename(columns={f"{c}_b": c for c in first})
    probs["campaign_new"] = j.groupby("identity", sort=False)["campaign_n"].first().to_numpy() if len(j) else []
    probs["experiment_new"] = j.groupby("identity", sort=False)["experiment_n"].first().to_numpy() if len(j) else []
    version = lambda r: str(r["planner_version"].iloc[0]) if "planner_version" in r and len(r) else "?"  # noqa: E731
    return Pair(experiment, lb, ln, version(b), version(n), probs, notes)


def match(base: Side, new: Side, metrics: list[str], experiment: str | None = None,
          planners: tuple[str, ...] = ()) -> Matching:
    """Every (experiment, entry) both stores hold, with its matched problems; the rest is listed in ``notes``."""
    notes: list[str] = []
    caveats: list[str] = []
    if base.path.resolve() == new.path.resolve():
        caveats.append(f"base and new are the same store ({base.path}): every difference is zero")
    camps_b, camps_n = list(dict.fromkeys(base.runs["campaign"])), list(dict.fromkeys(new.runs["campaign"]))
    if set(camps_b) != set(camps_n):
        caveats.append(f"the stores hold different campaigns (base {_names(camps_b)}, new {_names(camps_n)}): "
                     "experiments are matched by name")
    exps_b, exps_n = list(dict.fromkeys(base.runs["experiment"])), list(dict.fromkeys(new.runs["experiment"]))
    if experiment is not None:
        if experiment not in exps_b or experiment not in exps_n:
            side = "base" if experiment not in exps_b else "new"
            have = exps_b if side == "base" else exps_n
            raise StoreError(f"--experiment {experiment!r}: the {side} store has no such experiment; it has {_names(have, 8)}")
        exps_b = exps_n = [experiment]
    for e in exps_b:
        if e not in exps_n:
            notes.append(f"experiment {e!r} only in base")
    for e in exps_n:
        if e not in exps_b:
            notes.append(f"experiment {e!r} only in new")
    pairs = []
    for ex in (e for e in exps_b if e in exps_n):
        eb, en = _entries(base.runs, ex), _entries(new.runs, ex)
        matched = _match_labels(eb, en)
        if planners:
            matched = [(lb, ln) for lb, ln in matched if lb in planners or ln in planners
                       or eb[lb]["planner"].iloc[0] in planners]
        else:
            done_b, done_n = {lb for lb, _ in matched}, {ln for _, ln in matched}
            notes += [f"experiment {ex!r}: entry {l!r} only in base" for l in eb if l not in done_b]
            notes += [f"experiment {ex!r}: entry {l!r} only in new" for l in en if l not in done_n]
        for lb, ln in matched:
            pairs.append(pair_entries(ex, eb[lb], en[ln], metrics, lb, ln))
    if planners:
        known = {l for p in pairs for l in (p.base_label, p.new_label)}
        missing = [p for p in planners if p not in known and not any(
            base.runs.loc[base.runs["label"] == x.base_label, "planner"].iloc[0] == p for x in pairs)]
        if missing:
            raise StoreError(f"--planner {missing[0]!r}: no entry of that label or planner in both stores")
    return Matching(pairs, notes, caveats)


def match_entries(side: Side, a: str, b: str, metrics: list[str], experiment: str | None = None) -> Matching:
    """Two entries of one store, A as the base and B as the new, in every experiment (or one) holding both."""
    if a == b:
        raise StoreError(f"--a and --b both name {a!r}: an entry compared with itself cannot change; name two entries")
    runs = side.runs
    exps = [e for e in dict.fromkeys(runs["experiment"]) if experiment in (None, e)]
    if experiment is not None and not exps:
        raise StoreError(f"--experiment {experiment!r}: {side.path} has no such experiment")
    labels = set(runs.loc[runs["experiment"].isin(exps), "label"])
    for flag, label in (("--a", a), ("--b", b)):
        if label not in labels:
            raise StoreError(f"{flag} {label!r}: {side.path} has no entry of that label; it has {_names(sorted(labels), 8)}")
    pairs, notes = [], []
    for ex in exps:
        e = _entries(runs, ex)
        if a in e and b in e:
            pairs.append(pair_entries(ex, e[a], e[b], metrics, a, b))
        elif a in e or b in e:
            notes.append(f"experiment {ex!r} holds only {a if a in e else b!r}")
    if not pairs:
        raise StoreError(f"{side.path}: no experiment holds both {a!r} and {b!r}")
    return Matching(pairs, notes)


def available_metrics(base: Side, new: Side) -> list[str]:
    """The metrics both sides have values for (memory and expanded nodes only once stores record them)."""
    return [m for m in METRICS if m == "success" or (base.runs[VALUE + m].notna().any()
                                                     and new.runs[VALUE + m].notna().any())]

