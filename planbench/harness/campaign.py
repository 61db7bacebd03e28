"""Run a campaign: expand the spec, skip finished runs, execute the rest, referee and store each one."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import Any

from planbench.harness.progress import Progress
from planbench.harness.spec import CampaignSpec
from planbench.harness.store import Store
from planbench.harness.tasks import Task, expand
from planbench.referee import check_path


@dataclass
class CampaignSummary:
    """What a campaign call did."""

    total: int
    skipped: int
    ran: int
    failed: int
    store: FsPath


def referee_again(task: Task, record: dict[str, Any]) -> None:
    """Re-check the worker's paths here, independently of the process the planner ran in."""
    out = record.get("outcome")
    if out is None or out.path is None:
        return
    problem = task.problem()
    verdict = check_path(out.to_path(), problem)
    if out.valid and not verdict.valid:
        out.valid = False
        out.status = "invalid"
        out.reason = f"harness referee: {verdict.reason}"
        out.metrics = {}
        out.convergence_generation = math.nan
    if out.smoothed and out.smoothed.get("valid") and out.smoothed.get("path"):
        from planbench.core.model import Path

        import numpy as np

        sp = Path(np.asarray(out.smoothed["path"], dtype=float) + 0.5)
        v = check_path(sp, problem)
        if not v.valid:
            out.smoothed.update(valid=False, reason=f"harness referee: {v.reason}", length=None, max_curvature=None)


def is_failure(record: dict[str, Any]) -> bool:
    out = record.get("outcome")
    return out is None or not out.valid


def run_campaign(spec: CampaignSpec, store_path: str | FsPath, executor, registry, *, quiet: bool = False) -> CampaignSummary:
    """Compute the missing runs of ``spec`` into the store; finished runs are never recomputed or duplicated."""
    from planbench.oracle import optimum

    tasks = expand(spec, registry, optimum)
    with Store(store_path) as store:
        store.save_spec(spec.name, spec.source, str(spec.path or ""))
        store.set_current(spec.name, [(t.experiment, t.key) for t in tasks])
        for t in {t.map_name: t for t in tasks}.values():
            store.save_map(spec.name, t.map_name, t.shape, t.diagonal, t.occupied)
        done = store.done(spec.name)
        todo = []
        for t in tasks:
            if (t.experiment, t.key) not in done:
                done.add((t.experiment, t.key))
                todo.append(t)
        progress = Progress(len(todo), label=spec.name, quiet=quiet)
        failed = 0
        try:
            for task, record in executor.map(todo):
                referee_again(task, record)
                bad = is_failure(record)
                failed += int(bad)
                store.add(task, record)
                progress.update(bad)
        finally:
            progress.close()
    return CampaignSummary(total=len(tasks), skipped=len(tasks) - len(todo), ran=len(todo), failed=failed, store=FsPath(store_path))
