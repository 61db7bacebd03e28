"""Campaign specs in TOML: parsed, validated before any run, with errors that name the key.

See ``reports/example.toml`` for an annotated example. Paths in a spec are relative to the spec file.
"""
from __future__ import annotations

import errno
import math
import tomllib
import unicodedata
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any

from planbench.core.gridmap import CORNER_RULES
from planbench.core.model import usable_heading
from planbench.deadline import DEFAULT_CLOCK, check_clock
from planbench.errors import PlanbenchError, ProblemError, SpecError
from planbench.generate.family import DEFAULT_PROBLEMS, KINDS, Family
from planbench.processes import MAX_MEMORY_LIMIT, MIN_MEMORY_LIMIT
from planbench.plaintext import shown
from planbench.seeds import INT64_MAX

CAMPAIGN_KEYS = {"name": str, "runs": int, "seed": int, "budget": (int, float), "budget_clock": str,
                 "time_limit": (int, float), "description": str,
                 "memory_limit": (int, float), "tuned": str, "robot_radius": (int, float), "start_heading": (int, float)}
MAP_KEYS = {"file": str, "scen": str, "name": str, "corner": str, "start": list, "goal": list, "buckets": list,
            "every": int, "lines": list, "limit": int, "skip_unreachable": bool, "start_heading": (int, float), "goal_heading": (int, float),
            "generate": str, "size": list, "density": (int, float), "corridor": int, "room": int, "count": int,
            "problems": int, "seed": int}
# Keys of a generated family (planbench.generate); the others select problems from files.
FAMILY_KEYS = {"generate", "name", "size", "density", "corridor", "room", "count", "problems", "seed", "corner",
               "start_heading", "goal_heading"}
PLANNER_KEYS = {"name": str, "label": str, "params": dict, "smoother": str, "smoother_params": dict, "runs": int, "tune": dict}
TOP_KEYS = {"campaign": dict, "maps": list, "planners": list, "experiments": list}
EXPERIMENT_KEYS = {"name": str, "runs": int, "seed": int, "budget": (int, float), "budget_clock": str, "maps": list,
                   "planners": list,
                   "description": str, "paper_table": str, "turning_radius": (int, float), "tuned": str,
                   "tuning_budget": str, "summary": bool, "reference": str, "rivals": list, "show": dict,
                   "robot_radius": (int, float), "start_heading": (int, float)}
DEFAULT_TIME_LIMIT = 300.0
MAX_RUNS = 1_000_000
PAPER_TABLES = ("3", "6-8")  # the NMS-EACO paper's tables a report can print beside ours


@dataclass(frozen=True)
class MapEntry:
    """One map entry of a campaign: a map file with start/goal, a .scen file with a line selection, or a generated
    family (``family``; ``path`` is None) whose maps and problems are drawn from its keys."""

    path: FsPath | None
    name: str
    corner: str | None
    start: tuple[int, int] | None = None
    goal: tuple[int, int] | None = None
    scen: bool = False
    buckets: tuple[int, ...] | None = None
    every: int = 1
    lines: tuple[int, ...] | None = None
    limit: int | None = None
    start_heading: float | None = None
    goal_heading: float | None = None
    family: Family | None = None
    skip_unreachable: bool = False  # a .scen entry: drop the problems the experiment's robot cannot reach (counted)


@dataclass(frozen=True)
class PlannerEntry:
    """One planner configuration: registered name, report label, parameter overrides, optional smoother."""

    name: str
    label: str
    params: dict[str, Any] = field(default_factory=dict)
    smoother: str | None = None
    smoother_params: dict[str, Any] = field(default_factory=dict)
    runs: int | None = None
    tune: dict[str, Any] = field(default_factory=dict)  # search-space overrides for `planbench tune`


@dataclass(frozen=True)
class Experiment:
    """Every planner of the experiment on every map of it, ``runs`` seeds each (base seed ``seed``)."""

    name: str
    maps: tuple[MapEntry, ...]
    planners: tuple[PlannerEntry, ...]
    runs: int = 1
    seed: int = 0
    budget: float | None = None  # seconds per run: anytime planners plan until it (unless a cap of theirs ends first)
    budget_clock: str = "cpu"  # what the budget counts: CPU seconds of the run's process (all threads), or "wall"
    description: str = ""
    robot_radius: float = 0.0  # one disc robot for every planner and path of the experiment (0 = a point)
    start_heading: float | None = None  # one start yaw (radians) for every entry; None = facing the goal (kinematic)
    turning_radius: float | None = None  # a kinematic experiment's car (drivable paths); its problems get a start pose


@dataclass(frozen=True)
class CampaignSpec:
    """A validated campaign: one or more experiments, with a time limit per run."""

    name: str
    experiments: tuple[Experiment, ...]
    time_limit: float = DEFAULT_TIME_LIMIT
    source: str = ""
    path: FsPath | None = None
    description: str = ""
    memory_limit: float | None = None

    @property
    def maps(self) -> tuple[MapEntry, ...]:
        return tuple(m for e in self.experiments for m in e.maps)

    @property
    def planners(self) -> tuple[PlannerEntry, ...]:
        return tuple(p for e in self.experiments for p in e.planners)


def _where(section: str, i: int | None, within: str = "") -> str:
    here = f"[[{section}]] #{i + 1}" if i is not None else f"[{section}]"
    return f"{within} {here}".strip()


def _check_keys(file: FsPath, where: str, table: dict, allowed: dict) -> None:
    for key, value in table.items():
        if key not in allowed:
            raise SpecError(f"{file}: {where}: unknown key {key!r}; allowed: {', '.join(sorted(allowed))}")
        want = allowed[key]
        if isinstance(value, bool) and want in (int, (int, float)):
            raise SpecError(f"{file}: {where}: {key} must be a number, got {value!r}")
        if not isinstance(value, want):
            names = "/".join(t.__name__ for t in (want if isinstance(want, tuple) else (want,)))
            raise SpecError(f"{file}: {where}: {key} must be {names}, got {type(value).__name__} {value!r}")


def _check_numbers(file: FsPath, node: Any, where: str) -> None:
    """Every number of a spec must be finite and fit SQLite's 64-bit integers, whatever key it sits under."""
    if isinstance(node, dict):
        for k, v in node.items():
            _check_numbers(file, v, f"{where}.{k}" if where else str(k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            _check_numbers(file, v, f"{where}[{i}]")
    elif isinstance(node, bool):
        return
    elif isinstance(node, int) and not -INT64_MAX - 1 <= node <= INT64_MAX:
        raise SpecError(f"{file}: {where} = {node} does not fit a 64-bit integer (|value| < 2**63)")
    elif isinstance(node, float) and not math.isfinite(node):
        raise SpecError(f"{file}: {where} = {node} must be a finite number")


def _cell(file: FsPath, where: str, key: str, value) -> tuple[int, int]:
    if not (isinstance(value, list) and len(value) == 2 and all(isinstance(v, int) and not isinstance(v, bool) for v in value)):
        raise SpecError(f"{file}: {where}: {key} must be [x, y] with whole numbers, got {value!r}")
    return int(value[0]), int(value[1])


def _int_list(file: FsPath, where: str, key: str, value) -> tuple[int, ...]:
    if not all(isinstance(v, int) and not isinstance(v, bool) for v in value):
        raise SpecError(f"{file}: {where}: {key} must be a list of whole numbers, got {value!r}")
    return tuple(value)


def _heading(file: FsPath, where: str, t: dict, key: str) -> float | None:
    """A heading in radians, wrapped to [-pi, pi) here so the planner and the referee see the same angle."""
    if key not in t:
        return None
    try:
        return usable_heading(t[key], key)
    except ProblemError as exc:
        raise SpecError(f"{file}: {where}: {exc}") from None


def _family_entry(file: FsPath, where: str, t: dict) -> MapEntry:
    """A ``generate = KIND`` entry: its keys checked here, its maps drawn when the campaign expands."""
    kind = t["generate"]
    if kind not in KINDS:
        raise SpecError(f"{file}: {where}: generate must be one of {', '.join(KINDS)}, got {kind!r}")
    wrong = sorted(set(t) - FAMILY_KEYS)
    if wrong:
        raise SpecError(f"{file}: {where}: {wrong[0]!r} does not apply to a generated family; its keys are "
                        f"{', '.join(sorted(FAMILY_KEYS))}")
    shape_key, _, _, default = KINDS[kind]
    others = sorted({k for k, *_ in KINDS.values()} - {shape_key} & set(t))
    if others:
        raise SpecError(f"{file}: {where}: {others[0]!r} shapes another family; {kind} maps take {shape_key!r}")
    if "name" not in t:
        raise SpecError(f"{file}: {where}: a generated family needs a 'name' (it names the report's rows and the maps NAME-0, NAME-1, ...)")
    if "size" not in t:
        raise SpecError(f"{file}: {where}: a generated family needs size = [width, height] in cells")
    size = t["size"]
    if not (isinstance(size, list) and len(size) == 2 and all(isinstance(v, int) and not isinstance(v, bool) for v in size)):
        raise SpecError(f"{file}: {where}: size must be [width, height] in cells, got {size!r}")
    try:  # the family checks its own keys (the CLI's `generate` builds one too)
        fam = Family(kind, t["name"], size[0], size[1], t.get(shape_key, default), t.get("count", 1),
                     t.get("problems", DEFAULT_PROBLEMS), t.get("seed", 0), t.get("corner", "no-cut"))
    except SpecError as exc:
        raise SpecError(f"{file}: {where}: {exc}") from None
    return MapEntry(path=None, name=fam.name, corner=fam.corner, family=fam,
                    start_heading=_heading(file, where, t, "start_heading"),
                    goal_heading=_heading(file, where, t, "goal_heading"))


def _map_entry(file: FsPath, i: int, t: dict, within: str = "") -> MapEntry:
    where = _where("maps", i, within)
    _check_keys(file, where, t, MAP_KEYS)
    if "generate" in t:
        if "file" in t or "scen" in t:
            raise SpecError(f"{file}: {where}: give one of 'file', 'scen' or 'generate', not several")
        return _family_entry(file, where, t)
    stray = sorted((FAMILY_KEYS - {"name", "corner", "start_heading", "goal_heading"}) & set(t))
    if stray:
        raise SpecError(f"{file}: {where}: {stray[0]} belongs to a generated family; add generate = \"{'|'.join(KINDS)}\"")
    if ("file" in t) == ("scen" in t):
        raise SpecError(f"{file}: {where}: give exactly one of 'file' (a map), 'scen' (a Moving AI scenario) "
                        "or 'generate' (a map family)")
    rel = t.get("file") or t["scen"]
    try:
        path = (file.parent / rel).resolve()
        path.stat()
    except RuntimeError:  # Python < 3.13 reports a symlink loop so
        raise SpecError(f"{file}: {where}: map file {rel!r} is a symbolic link that loops; point it at a map file") from None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise SpecError(f"{file}: {where}: map file {rel!r} is a symbolic link that loops; point it at a map file") from None
    if path.is_dir():
        raise SpecError(f"{file}: {where}: map file {rel!r} is a folder; give one map file")
    if not path.is_file():
        raise SpecError(f"{file}: {where}: map file {rel!r} not found (looked at {path})")
    corner = t.get("corner")
    if corner is not None and corner not in CORNER_RULES:
        raise SpecError(f"{file}: {where}: corner must be one of {', '.join(CORNER_RULES)}, got {corner!r}")
    scen = "scen" in t
    if scen:
        for k in ("start", "goal"):
            if k in t:
                raise SpecError(f"{file}: {where}: {k} comes from the scenario lines; remove it or use 'file'")
    else:
        for k in ("start", "goal"):
            if k not in t:
                raise SpecError(f"{file}: {where}: missing key {k!r} ([x, y]) for map {rel!r}")
        for k in ("buckets", "every", "lines", "limit", "skip_unreachable"):
            if k in t:
                raise SpecError(f"{file}: {where}: {k} selects scenario lines; it needs 'scen', not 'file'")
    if t.get("every", 1) < 1 or t.get("limit", 1) < 1:
        raise SpecError(f"{file}: {where}: every and limit must be >= 1")
    return MapEntry(
        path=path,
        name=t.get("name", path.stem),
        corner=corner,
        start=_cell(file, where, "start", t["start"]) if "start" in t else None,
        goal=_cell(file, where, "goal", t["goal"]) if "goal" in t else None,
        scen=scen,
        buckets=_int_list(file, where, "buckets", t["buckets"]) if "buckets" in t else None,
        every=t.get("every", 1),
        lines=_int_list(file, where, "lines", t["lines"]) if "lines" in t else None,
        limit=t.get("limit"),
        start_heading=_heading(file, where, t, "start_heading"),
        goal_heading=_heading(file, where, t, "goal_heading"),
        skip_unreachable=bool(t.get("skip_unreachable", False)),
    )


def _planner_entry(file: FsPath, i: int, t: dict, registry, within: str = "") -> PlannerEntry:
    where = _where("planners", i, within)
    _check_keys(file, where, t, PLANNER_KEYS)
    if "name" not in t:
        raise SpecError(f"{file}: {where}: missing key 'name' (a planner from `planbench plugins`)")
    try:
        cls = registry.planner(t["name"])
        planner = cls.configure(t.get("params", {}))  # validates names and types now, before any run
        if t.get("tune"):
            from planbench.tune.space import search_space

            search_space(cls.Params, planner.params, t["tune"], f"planner {t['name']!r}")  # `planbench tune` overrides
        smoother = t.get("smoother")
        if smoother not in (None, "none"):
            registry.smoother(smoother).configure(t.get("smoother_params", {}))
    except PlanbenchError as exc:
        raise SpecError(f"{file}: {where}: {exc}") from None
    if not 1 <= t.get("runs", 1) <= MAX_RUNS:
        raise SpecError(f"{file}: {where}: runs must be between 1 and {MAX_RUNS}")
    if t.get("smoother_params") and t.get("smoother") in (None, "none"):
        raise SpecError(f"{file}: {where}: smoother_params without a smoother; add smoother = \"NAME\" or remove them")
    if "label" in t:
        _check_name(file, where, "label", t["label"], "it names the planner's rows, columns and figure legends")
    return PlannerEntry(
        name=t["name"],
        label=t.get("label", t["name"]),
        params=dict(t.get("params", {})),
        smoother=t.get("smoother"),
        smoother_params=dict(t.get("smoother_params", {})),
        runs=t.get("runs"),
        tune=dict(t.get("tune", {})),
    )


def _check_name(file: FsPath, where: str, key: str, value: str, why: str) -> None:
    """A name a report shows: one line, not blank, no control characters, no leading or trailing blanks."""
    bad = next((c for c in value if unicodedata.category(c)[0] == "C"), None)
    if not value.strip() or value != value.strip() or bad is not None:
        what = "is empty" if not value.strip() else (f"holds the control character {bad!r}" if bad is not None
                                                      else "starts or ends with blanks")
        raise SpecError(f"{file}: {where}: {key} {shown(value)} {what}; give a visible one-line name ({why})")


def _number(file: FsPath, where: str, table: dict, key: str, default, low: float, strict: bool = False):
    v = table.get(key, default)
    if v is not None and (v <= low if strict else v < low):
        raise SpecError(f"{file}: {where}: {key} must be {'>' if strict else '>='} {low:g}, got {v}")
    return v


def _apply_tuned(file: FsPath, where: str, planners: tuple[PlannerEntry, ...], tuned: FsPath, registry,
                 hits: set[str]) -> tuple[PlannerEntry, ...]:
    """Entries whose label has a table in the tuned file get its parameters; the entry's own ``params`` win.
    The labels that found a table are added to ``hits``."""
    from planbench.tune.tuned import read_tuned

    table = read_tuned(tuned)
    out = []
    for pe in planners:
        te = table.get(pe.label)
        if te is None:
            out.append(pe)
            continue
        hits.add(pe.label)
        if te.planner != pe.name:
            raise SpecError(f"{file}: {where}: {tuned.name} tunes {pe.label!r} as planner {te.planner!r}, the spec runs {pe.name!r}")
        params = {**te.params, **pe.params}
        try:
            registry.planner(pe.name).configure(params)
        except PlanbenchError as exc:
            raise SpecError(f"{file}: {where}: tuned parameters of {pe.label!r} from {tuned.name}: {exc}") from None
        out.append(PlannerEntry(pe.name, pe.label, params, pe.smoother, pe.smoother_params, pe.runs, pe.tune))
    return tuple(out)


def _experiment(file: FsPath, where: str, t: dict, registry, name: str, defaults: dict) -> Experiment:
    if "paper_table" in t and t["paper_table"] not in PAPER_TABLES:
        raise SpecError(f"{file}: {where}: paper_table must be one of {', '.join(map(repr, PAPER_TABLES))} (the NMS-EACO "
                        f"paper's tables planbench knows), got {t['paper_table']!r}")
    _number(file, where, t, "turning_radius", None, 0, strict=True)
    for section in ("maps", "planners"):
        if not t.get(section):
            raise SpecError(f"{file}: {where}: no [[{section}]] entries; an experiment needs at least one")
        for i, entry in enumerate(t[section]):
            if not isinstance(entry, dict):
                raise SpecError(f"{file}: {where}: {section} must be an array of tables, entry {i + 1} is {entry!r}")
    maps = tuple(_map_entry(file, i, m, where) for i, m in enumerate(t["maps"]))
    seen: dict[str, int] = {}
    for i, m in enumerate(maps):
        if m.name in seen:
            raise SpecError(f"{file}: {where}: [[maps]] #{seen[m.name] + 1} and #{i + 1} are both named {m.name!r}; "
                            "give each map entry its own name (it names the rows of the report)")
        seen[m.name] = i
    planners = tuple(_planner_entry(file, i, p, registry, where) for i, p in enumerate(t["planners"]))
    tuned = defaults.get("tuned_override") or t.get("tuned") or defaults.get("tuned")
    if tuned:
        path = tuned if isinstance(tuned, FsPath) else (file.parent / tuned).resolve()
        hits: set[str] = set()
        planners = _apply_tuned(file, where, planners, path, registry, hits)
        if t.get("tuned") and not defaults.get("tuned_override") and not hits:  # this experiment's own tuned file
            raise SpecError(f"{file}: {where}: {path.name} has no table for any planner label of this experiment "
                            f"({', '.join(map(repr, (p.label for p in planners)))}); its tables are named by label")
        defaults.setdefault("tuned_hits", set()).update(hits)
    labels = [p.label for p in planners]
    if "reference" in t and t["reference"] not in labels:
        raise SpecError(f"{file}: {where}: reference {t['reference']!r} is not a planner label of this experiment; "
                        f"labels: {', '.join(labels)}")
    rivals = t.get("rivals")
    if rivals is not None:
        bad = next((r for r in rivals if not isinstance(r, str) or r not in labels), None)
        if bad is not None:
            raise SpecError(f"{file}: {where}: rivals must list planner labels of this experiment; {bad!r} is not one "
                            f"(labels: {', '.join(labels)})")
        reference = t.get("reference", labels[0] if labels else None)
        if not rivals or reference in rivals or len(set(rivals)) != len(rivals):
            raise SpecError(f"{file}: {where}: rivals must name each planner the reference ({reference!r}) is judged against "
                            "once, without the reference itself; leave the key out to judge it against all others")
    dup = {x for x in labels if labels.count(x) > 1}
    if dup:
        raise SpecError(f"{file}: {where}: planner label {sorted(dup)[0]!r} is used twice; labels name the rows of the report")
    budget = _number(file, where, t, "budget", defaults.get("budget"), 0, strict=True)
    clock = _budget_clock(file, where, t.get("budget_clock", defaults.get("budget_clock", DEFAULT_CLOCK)))
    runs = _number(file, where, t, "runs", defaults.get("runs", 1), 1)
    if runs > MAX_RUNS:
        raise SpecError(f"{file}: {where}: runs must be at most {MAX_RUNS}, got {runs}")
    seed = _number(file, where, t, "seed", defaults.get("seed", 0), 0)
    robot = _number(file, where, t, "robot_radius", defaults.get("robot_radius", 0.0), 0)
    heading = _heading(file, where, {**defaults, **t}, "start_heading")
    most = max([runs] + [p.runs or 0 for p in planners])
    if seed + most - 1 > INT64_MAX:
        raise SpecError(f"{file}: {where}: seeds run from seed to seed + runs - 1, which must stay <= 2**63 - 1; got seed {seed}")
    return Experiment(
        name=name,
        maps=maps,
        planners=planners,
        runs=runs,
        seed=seed,
        budget=float(budget) if budget is not None else None,
        budget_clock=clock,
        description=t.get("description", ""),
        robot_radius=float(robot),
        start_heading=heading,
        turning_radius=float(t["turning_radius"]) if "turning_radius" in t else None,
    )


def _budget_clock(file: FsPath, where: str, value: str) -> str:
    """The experiment's budget clock, or a SpecError naming the key and the two clocks there are."""
    try:
        return check_clock(value)
    except PlanbenchError as exc:
        raise SpecError(f"{file}: {where}: {exc}") from None


def parse_spec(text: str, file: FsPath, registry, tuned: str | FsPath | None = None) -> CampaignSpec:
    """Validate a spec's text; every problem is a SpecError naming the file, the table and the key.

    ``tuned`` (a TUNED.toml, e.g. from `planbench run --tuned`) applies to every experiment, before the spec's own
    ``tuned`` keys; an entry's label picks its table."""
    text = text.removeprefix("\ufeff")  # a byte-order mark some editors write; TOML itself does not allow one
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{file}: not valid TOML ({exc})") from None
    _check_keys(file, "top level", doc, TOP_KEYS)
    _check_numbers(file, doc, "")
    camp = doc.get("campaign", {})
    _check_keys(file, "[campaign]", camp, CAMPAIGN_KEYS)
    name = camp.get("name", file.stem)
    _check_name(file, "[campaign]", "name", name, "it keys the campaign's runs in the store")
    defaults = {k: camp[k] for k in ("runs", "seed", "budget", "budget_clock", "tuned", "robot_radius", "start_heading")
                if k in camp}
    if "start_heading" in camp:  # checked (and wrapped) here, so an error names [campaign], not the first experiment
        defaults["start_heading"] = _heading(file, "[campaign]", camp, "start_heading")
    if tuned is not None:
        defaults["tuned_override"] = FsPath(tuned).resolve()
    _number(file, "[campaign]", camp, "runs", 1, 1)
    _number(file, "[campaign]", camp, "budget", None, 0, strict=True)
    _budget_clock(file, "[campaign]", camp.get("budget_clock", DEFAULT_CLOCK))
    _number(file, "[campaign]", camp, "robot_radius", 0.0, 0)
    if "experiments" in doc:
        if "maps" in doc or "planners" in doc:
            raise SpecError(f"{file}: use either top-level [[maps]]/[[planners]] or [[experiments]], not both")
        experiments = []
        for i, t in enumerate(doc["experiments"]):
            where = _where("experiments", i)
            if not isinstance(t, dict):
                raise SpecError(f"{file}: experiments must be an array of tables ([[experiments]]), entry {i + 1} is {t!r}")
            _check_keys(file, where, t, EXPERIMENT_KEYS)
            if "name" not in t:
                raise SpecError(f"{file}: {where}: missing key 'name' (it names the experiment's part of the report)")
            _check_name(file, where, "name", t["name"], "it names the experiment's part of the report")
            experiments.append(_experiment(file, where, t, registry, t["name"], defaults))
        names = [e.name for e in experiments]
        if len(set(names)) != len(names):
            raise SpecError(f"{file}: two experiments share a name; each names its part of the report")
    else:
        if not doc.get("maps"):
            raise SpecError(f"{file}: no [[maps]] entries; a campaign needs at least one map")
        if not doc.get("planners"):
            raise SpecError(f"{file}: no [[planners]] entries; a campaign needs at least one planner")
        experiments = [_experiment(file, "top level", {"maps": doc["maps"], "planners": doc["planners"]}, registry, name, defaults)]
    if (tuned is not None or "tuned" in camp) and not defaults.get("tuned_hits"):
        which = FsPath(tuned).name if tuned is not None else camp["tuned"]
        raise SpecError(f"{file}: {which} has no table for any planner label of the campaign; its tables are named by "
                        "label (see the file's [\"LABEL\"] headers)")
    limit = float(_number(file, "[campaign]", camp, "time_limit", DEFAULT_TIME_LIMIT, 0, strict=True))
    memory = _number(file, "[campaign]", camp, "memory_limit", None, 0, strict=True)
    if memory is not None and memory > MAX_MEMORY_LIMIT:
        raise SpecError(f"{file}: [campaign]: memory_limit = {memory:g} MiB is beyond what a machine holds (at most "
                        f"{MAX_MEMORY_LIMIT:g}, 1 PiB); give the MiB one run may allocate, or leave the key out for no limit")
    if memory is not None and memory < MIN_MEMORY_LIMIT:
        raise SpecError(f"{file}: [campaign]: memory_limit = {memory:g} MiB is below the {MIN_MEMORY_LIMIT:g} MiB a run "
                        "needs for its own arrays; it is the MiB one run may allocate beyond its worker's baseline")
    return CampaignSpec(
        name=name,
        experiments=tuple(experiments),
        time_limit=limit,
        source=text,
        path=file,
        description=camp.get("description", ""),
        memory_limit=float(memory) if memory is not None else None,
    )


def load_spec(path: str | FsPath, registry, tuned: str | FsPath | None = None) -> CampaignSpec:
    """Read and validate a spec file (optionally with a TUNED.toml applied, see ``parse_spec``)."""
    p = FsPath(path)
    if not p.is_file():
        raise SpecError(f"{p}: no such campaign spec")
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise SpecError(f"{p}: not UTF-8 text ({exc.reason} at byte {exc.start}); save the spec as UTF-8") from None
    except OSError as exc:
        raise SpecError(f"{p}: cannot read the spec ({exc.strerror})") from None
    return parse_spec(text, p.resolve(), registry, tuned)
