"""Run a campaign: expand the spec, skip finished runs, execute the rest, referee and store each one."""
from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any

import numpy as np

from planbench.core.model import Path
from planbench.evaluate import MAX_PATH_POINTS, smoothed_values, work_done
from planbench.harness import provenance, writers
from planbench.metrics import convergence_generation, path_metrics
from planbench.plaintext import clipped, plain
from planbench.seeds import INT64_MAX

from planbench.harness.progress import Progress
from planbench.harness.spec import CampaignSpec
from planbench.harness.store import RUN_STATUSES, Store, store_lock
from planbench.harness.tasks import Task, expand
from planbench.harness.writers import writer_claim
from planbench.referee import check_path


RETRY_STATUSES = ("error", "timeout", "crashed", "invalid", "memory")


@dataclass
class CampaignSummary:
    """What a campaign call did, with its failures grouped by status and reason."""

    total: int
    skipped: int
    ran: int
    failed: int
    store: FsPath
    retried: int = 0
    failures: dict[tuple[str, str], list] = field(default_factory=dict)  # (status, reason shape) -> [count, example]
    stored_failures: int = 0  # failed runs of the campaign left in the store after this call
    stored_invalid: dict[str, int] = field(default_factory=dict)  # status -> current runs stored without a valid path
    metric_failures: dict[str, list] = field(default_factory=dict)  # plugin metric -> [runs it failed on, example]
    unreachable: list = field(default_factory=list)  # tasks.Skipped: scenario problems skip_unreachable left out

    def lines(self, name: str, spec_file: str | None = None) -> list[str]:
        """The closing lines of `planbench run`: totals, one line per kind of failure, and how to retry."""
        out = [f"campaign {name}: {self.total} runs, {self.skipped} already in {self.store}, {self.ran} computed"
               + (f" ({self.retried} retried)" if self.retried else "") + f", {self.failed} failed or invalid"]
        for (status, _), (count, example) in sorted(self.failures.items(), key=lambda kv: -kv[1][0]):
            out.append(f"  {count} {status}: {example}")
        held = sum(self.stored_invalid.values())
        if held and held != self.failed:  # a rerun computes nothing, yet the store may hold failures: say so
            out.append(f"  the store holds {held} failed or invalid runs of it ("
                       + ", ".join(f"{n} {st}" for st, n in sorted(self.stored_invalid.items(), key=lambda kv: -kv[1])) + ")")
        if self.unreachable:
            first = self.unreachable[0]
            out.append(f"  {len(self.unreachable)} scenario problems left out as unreachable for the robot (skip_unreachable), "
                       f"first: map {first.map!r} scenario line {first.line}")
        for name, (count, example) in sorted(self.metric_failures.items()):
            out.append(f"  metric {name!r} failed on {count} runs (stored as null, the runs kept): {example}")
        if self.stored_failures:
            how = f"planbench run {spec_file} --retry-failed" if spec_file else "--retry-failed"
            out.append(f"{self.stored_failures} stored runs ended in {'/'.join(RETRY_STATUSES)}; "
                       f"recompute them with `{how}` (after fixing the cause, e.g. a higher time_limit)")
        return out


def _reason_shape(reason: str) -> str:
    return re.sub(r"\d+(\.\d+)?", "#", reason or "")[:120]


def _as_int64(v) -> int | None:
    try:
        i = int(v)
    except (TypeError, ValueError, OverflowError):
        return None
    return i if 0 <= i <= INT64_MAX else None


def _finite_list(values) -> list[float] | None:
    try:
        arr = np.asarray(values, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        return None
    return [float(v) if math.isfinite(v) else math.nan for v in arr]


def _rebuilt(points, headings=None, radius=None) -> Path | None:
    try:
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) == 0 or not np.isfinite(pts).all():
            return None
        h = None if headings is None else np.asarray(headings, dtype=float)
        r = None if radius is None else float(radius)
        return Path(pts + 0.5, headings=h, min_turn_radius=r)
    except (TypeError, ValueError):
        return None


METRIC_TIME_LIMIT = 30.0  # s per plugin metric and run (at most the run's own time limit)
_metric_box = None  # the sandbox plugin metrics run in, started on first use


def _trusted(metric) -> bool:
    """planbench's own metrics run here; any other plugin's run in a sandbox (it may hang, raise or exit)."""
    mod = getattr(metric.fn, "__module__", None) or ""
    return mod.split(".")[0] in ("planbench", "planbench_metrics")


def close_metric_sandbox() -> None:
    """End the plugin-metric sandbox (at the end of a campaign or a plan)."""
    global _metric_box
    if _metric_box is not None:
        _metric_box.close()
        _metric_box = None


def measure(path: Path, task: Task, problem, metrics) -> tuple[dict[str, float], dict[str, str]]:
    """Every metric of a refereed path: (values, failures). A plugin metric that raises, hangs, exits or returns
    something that is not a number is that metric's failure (NaN and a reason), never the run's or the campaign's."""
    global _metric_box
    mine = {n: m for n, m in metrics.items() if _trusted(m)}
    values = path_metrics(path, problem, mine)
    errors: dict[str, str] = {}
    others = [n for n in metrics if n not in mine]
    if not others:
        return values, errors
    from planbench.harness.sandbox import Sandbox

    limit = min(METRIC_TIME_LIMIT, task.time_limit)
    for name in others:
        if _metric_box is None:
            _metric_box = Sandbox()
        _warm_metric(_metric_box, name, task, limit)
        try:
            kind, reply = _metric_box.request(("metric", name, task, path), limit)
        except Exception as exc:  # the sandbox could not even start
            kind, reply = "crashed", f"{type(exc).__name__}: {exc}"
        if kind == "ok" and isinstance(reply, dict) and isinstance(reply.get("value"), float):
            values[name] = reply["value"]
            continue
        values[name] = math.nan
        if kind == "ok":
            errors[name] = str(reply.get("error") if isinstance(reply, dict) else reply)[:300]
        elif kind == "timeout":
            errors[name] = f"killed after {limit:g} s"
        else:
            errors[name] = str(reply)[:300]
    return values, errors


def _warm_metric(box, name: str, task: Task, limit: float) -> None:
    """A plugin metric's first computation in its sandbox is a warm-up on a tiny problem (compiled code loads there,
    not in a measured run); one that hangs or crashes is not warmed again, the runs then show what it does."""
    key = ("metric", name, task.diagonal, float(task.robot_radius))
    if key in box.warmed or key in box.cold:
        return
    try:
        kind, _ = box.request(("warm-metric", name, task), limit)
    except Exception:
        kind = "crashed"
    (box.warmed if kind == "ok" else box.cold).add(key)


def _too_long(out) -> str | None:
    """Why the planner's path is refused for its size (an oversize smoothed path fails only the smoothing)."""
    from planbench.evaluate import MAX_PATH_POINTS

    try:
        n = len(out.path) if out.path is not None else 0
    except TypeError:
        return None
    if n > MAX_PATH_POINTS:
        return f"the returned path has {n} points, more than the {MAX_PATH_POINTS} a run may return"
    return None


def referee_again(task: Task, record: dict[str, Any], metrics) -> None:
    """Re-check and re-measure the worker's result here: the planner's and the worker's numbers are never trusted.

    A run is valid only when its status is ``solved`` and this referee accepts the path; ``solved``
    without a usable path is ``invalid``; every metric is recomputed from the path itself.
    """
    out = record.get("outcome")
    if out is None:
        return
    problem = task.problem()
    if str(out.status) not in RUN_STATUSES:  # a plugin's own word: recorded as the run's error, with what it said
        out.reason = (f"harness: the planner returned status {str(out.status)[:60]!r}, not one of {', '.join(RUN_STATUSES)}"
                      + (f"; {out.reason}" if out.reason else ""))
        out.status, out.valid, out.metrics, out.smoothed, out.convergence_generation = "error", False, {}, None, math.nan
        return
    bad = _too_long(out) or _sanitise(out, record)
    if bad and out.path is not None and len(out.path) > 1000:
        out.path = None  # never store what was refused for its size
    path = None
    if out.path is not None and not bad:
        try:
            path = out.to_path()
            pts = np.asarray(path.points, dtype=float)
            if pts.ndim != 2 or len(pts) == 0 or not np.isfinite(pts).all():
                path = None
        except Exception:
            path = None
        if path is None:
            bad = "returned path is not a list of finite [x, y] points"
    if bad:
        out.status, out.valid, out.reason, out.metrics = "invalid", False, f"harness: {bad}", {}
        out.convergence_generation = math.nan
        out.smoothed = None
        return
    if path is None:
        out.valid, out.metrics, out.convergence_generation = False, {}, math.nan
        if out.status == "solved":
            out.status, out.reason = "invalid", "harness: status 'solved' but no path was returned"
        return
    verdict = check_path(path, problem)
    out.metrics = {}
    if verdict.valid:
        out.metrics, failures = measure(path, task, problem, metrics)
        for name, why in failures.items():
            out.info[f"metric_error:{name}"] = f"metric {name!r} failed: {why}"
    out.valid = verdict.valid and out.status == "solved"
    if out.status == "solved" and not verdict.valid:
        out.status, out.reason = "invalid", f"harness referee: {verdict.reason}"
    elif out.status == "solved":
        out.reason = ""
    out.convergence_generation = convergence_generation(out.history) if out.valid else math.nan
    if out.smoothed is not None:
        _remeasure_smoothed(out, problem, metrics)


def _sanitise(out, record: dict[str, Any]) -> str | None:
    """Numbers a plugin returned that the store cannot hold or that make no sense: the run is invalid."""
    iters = _as_int64(out.iterations)
    if iters is None:
        given, out.iterations = out.iterations, 0
        return f"iterations = {plain(given)[:40]} is not a whole number in 0..2**63-1"
    out.iterations = iters
    history = _finite_list(out.history)
    if history is None:
        return "history is not a list of numbers"
    out.history = history
    if out.history_time is not None:
        out.history_time = _finite_list(out.history_time)
    t = float(out.time_s) if isinstance(out.time_s, (int, float)) else math.nan
    if not (math.isfinite(t) and t >= 0):
        t = float(record.get("wall_s") or 0.0)  # a nonsense planner clock falls back to the measured wall time
    out.time_s = t
    out.expanded = work_done({"expanded": getattr(out, "expanded", None)})  # the planner's own count: a whole number or none
    for name in ("cpu_s", "peak_rss_mb"):  # measured in the worker (planbench.usage); anything else is unknown
        v = getattr(out, name, math.nan)
        setattr(out, name, float(v) if isinstance(v, (int, float)) and math.isfinite(v) and v >= 0 else math.nan)
    return None


def _remeasure_smoothed(out, problem, metrics) -> None:
    s = out.smoothed
    if not out.valid:
        out.smoothed = None
        return
    too_many = len(s["path"]) if isinstance(s.get("path"), (list, tuple)) and len(s["path"]) > MAX_PATH_POINTS else 0
    sp = _rebuilt(s.get("path"), s.get("headings"), s.get("claimed_radius")) if s.get("path") and not too_many else None
    if too_many:
        s.update(valid=False, path=None, **smoothed_values({}), reason=f"smoother {s.get('smoother')!r} returned a path of "
                 f"{too_many} points, more than the {MAX_PATH_POINTS} a run may return")
        return
    if sp is None:
        s.update(valid=False, **smoothed_values({}),
                 reason=s.get("reason") if not s.get("valid") else "harness: smoother returned no usable path")
        return
    v = check_path(sp, problem)
    if not v.valid:
        s.update(valid=False, reason=f"harness referee: {v.reason}", **smoothed_values({}))
        return
    s.update(valid=True, reason="", **smoothed_values(path_metrics(sp, problem, {n: m for n, m in metrics.items() if _trusted(m)})))


def _warm_parent(tasks: list[Task], metrics) -> None:
    """This process's referee and own metrics warmed once per kind of problem, before the first run comes back
    (plugin metrics warm in their sandbox: _warm_metric)."""
    from planbench.warmup import tiny_problem, warm_metric, warm_referee

    mine = [m for m in metrics.values() if _trusted(m)]
    for task in {(t.diagonal, t.robot_radius, t.start_heading is None, t.goal_heading is None): t for t in tasks}.values():
        try:
            tiny = tiny_problem(task.problem())
            warm_referee(tiny)
            for metric in mine:
                warm_metric(metric, tiny)
        except Exception:  # warming is an optimisation: the runs are refereed and measured whatever happens here
            pass


def is_failure(record: dict[str, Any]) -> bool:
    out = record.get("outcome")
    return out is None or not out.valid


def _status_reason(record: dict[str, Any]) -> tuple[str, str]:
    out = record.get("outcome")
    if out is None:
        return record.get("status", "error"), record.get("reason") or record.get("error", "")
    return out.status, out.reason


def run_campaign(spec: CampaignSpec, store_path: str | FsPath, executor, registry, *, quiet: bool = False,
                 retry_failed: bool = False) -> CampaignSummary:
    """Compute the missing runs of ``spec`` into the store; finished runs are never recomputed or duplicated.

    With ``retry_failed`` the stored runs that ended in error, timeout, crash, memory or an invalid path
    are computed again; each replaces its failed row in one transaction, so an interrupted retry loses nothing.
    """
    from planbench.oracle import optimum
    from planbench.processes import check_limits

    check_limits(spec.time_limit, spec.memory_limit, str(spec.path or spec.name))
    skipped: list = []
    tasks = expand(spec, registry, optimum, skipped)
    with store_lock(store_path):  # a second campaign on this store is told it is busy, before any run
        if hasattr(executor, "prepare"):
            executor.prepare()  # a worker that cannot load the plugins, or no scheduler: refused before the store is touched
        try:
            with writer_claim(store_path):  # the store's own record of its writer: the lock file may be deleted
                return _run(spec, tasks, store_path, executor, registry, quiet, retry_failed, skipped)
        finally:
            close_metric_sandbox()


def _run(spec: CampaignSpec, tasks: list[Task], store_path, executor, registry, quiet: bool,
         retry_failed: bool, skipped: list = ()) -> CampaignSummary:
    with Store(store_path) as store:
        store.save_spec(spec.name, spec.source, str(spec.path or ""))
        store.save_skipped(spec.name, skipped)  # skip_unreachable: what the report counts as left out
        store.set_current(spec.name, [(t.experiment, t.key) for t in tasks])
        for t in {t.grid: t for t in tasks}.values():
            store.save_map(spec.name, t.grid, t.shape, t.diagonal, t.occupied)
        done = store.done(spec.name)
        retry = store.failed(spec.name, RETRY_STATUSES) if retry_failed else set()
        todo = []
        for t in tasks:
            k = (t.experiment, t.key)
            if k not in done or k in retry:
                done.add(k)
                todo.append(t)
        retried = sum((t.experiment, t.key) in retry for t in todo)
        # what runs now and where, and how busy the machine was, for the report's disclosure
        load = provenance.Load(provenance.load_average(), os.cpu_count() or 1)
        session = provenance.record(store.db, spec.name, todo, executor, registry, load) if todo else None
        summary = CampaignSummary(total=len(tasks), skipped=len(tasks) - len(todo), ran=len(todo), failed=0,
                                  store=FsPath(store_path), retried=retried, unreachable=list(skipped))
        _warm_parent(todo, registry.metrics)
        progress = Progress(len(todo), label=spec.name, quiet=quiet)
        try:
            for task, record in executor.map(todo):
                referee_again(task, record, registry.metrics)
                out = record.get("outcome")
                for k, why in (out.info.items() if out is not None else ()):
                    if k.startswith("metric_error:"):
                        entry = summary.metric_failures.setdefault(k.split(":", 1)[1], [0, why])
                        entry[0] += 1
                bad = is_failure(record)
                if bad:
                    summary.failed += 1
                    status, reason = _status_reason(record)
                    entry = summary.failures.setdefault((status, _reason_shape(reason)), [0, ""])
                    entry[0] += 1
                    entry[1] = entry[1] or clipped(f"{task.label} on {task.problem_name}, seed {task.seed}: {reason}")
                store.add(task, record, replace=(task.experiment, task.key) in retry)
                writers.beat(store.db)
                load.add(record)
                progress.update(bad)
        finally:
            progress.close()
            if session is not None:
                provenance.finish(store.db, spec.name, session, load)
        summary.stored_failures = len(store.failed(spec.name, RETRY_STATUSES))
        summary.stored_invalid = store.invalid_counts(spec.name)
    return summary
