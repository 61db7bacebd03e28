"""One Optuna study per planner entry, all with the same trials, problems and seeds; resumable from the store.

Determinism: trial i of a study is sampled by a TPE sampler seeded with ``seed + i`` from the i finished trials
before it, so an uninterrupted tune and one resumed after a kill ask the same parameters in the same order, and
the objective of a parameter set depends only on its runs, whose results do not depend on the executor. The runs
of every trial go through ``run_campaign`` into the same SQLite file as the studies (campaign ``tune:<spec>``),
so a trial killed half-way keeps its finished runs and its rerun computes only the missing ones; a finished
trial is never computed again. A trial left RUNNING by a killed process is marked FAIL on resume (TPE ignores
failed trials) and asked again.
"""
from __future__ import annotations

import os
import queue
import threading
import time
from dataclasses import dataclass, field, replace
from pathlib import Path as FsPath
from typing import Callable

import numpy as np

from planbench.errors import PlanbenchError, SpecError
from planbench.metrics import gap_pct
from planbench.harness.spec import CampaignSpec, Experiment, PlannerEntry
from planbench.tune.space import Dimension, search_space
from planbench.tune.tuned import TunedEntry

N_STARTUP = 10  # random trials before TPE models the objective (Optuna's default)


@dataclass
class TuneSummary:
    """What a tune call did: the tuned entries, trials computed now and found finished, and its seconds."""

    entries: list[TunedEntry]
    computed: int
    resumed: int
    seconds: float
    store: FsPath
    trials: dict[str, list[float]] = field(default_factory=dict)


@dataclass
class _Target:
    experiment: Experiment
    entry: PlannerEntry
    study_name: str
    dims: list[Dimension]


class KeepAlivePool:
    """The pool executor's sandboxed workers, kept alive across a tune's rounds (a fresh pool per trial would cost
    more than the trial's runs). Each worker thread owns its sandbox for the pool's lifetime: a sandbox child dies
    with the thread that started it (PR_SET_PDEATHSIG), so the threads must outlive the rounds too."""

    name = "pool"

    def __init__(self, workers: int | None = None) -> None:
        self.workers = max(1, workers or os.cpu_count() or 1)
        self.todo: queue.Queue = queue.Queue()
        self.done: queue.Queue = queue.Queue()
        self.threads: list[threading.Thread] = []

    def _work(self, box) -> None:
        from planbench.harness.execute import failure_record

        try:
            while True:
                t = self.todo.get()
                if t is None:
                    return
                try:
                    rec = box.execute(t)
                except Exception as exc:  # the sandbox itself failed to start
                    rec = failure_record(t, "crashed", f"worker could not run the task: {type(exc).__name__}: {exc}")
                self.done.put((t, rec))
        finally:
            box.close()

    def map(self, tasks):
        from planbench.harness.sandbox import Sandbox, can_fork

        tasks = list(tasks)
        boxes = [Sandbox() for _ in range(min(self.workers, len(tasks)) - len(self.threads))]
        for box in boxes:
            if can_fork():  # started while this is the only thread: a fork that reuses what this process imported
                try:
                    box.start()
                except Exception:
                    pass  # the worker thread tries again and records the failure
        for box in boxes:
            th = threading.Thread(target=self._work, args=(box,), daemon=True)
            th.start()
            self.threads.append(th)
        for t in tasks:
            self.todo.put(t)
        for _ in range(len(tasks)):
            yield self.done.get()

    def close(self) -> None:
        for _ in self.threads:
            self.todo.put(None)
        for th in self.threads:
            th.join(timeout=10)
        self.threads = []


def objective(runs, penalty: float) -> float:
    """Mean over problems of each problem's mean gap % (a run without a valid path counts ``penalty``)."""
    per_problem = []
    for _, g in runs.groupby(["map", "problem"], sort=True):
        ok = g["valid"].to_numpy(bool) & np.isfinite(g["length"].to_numpy(float))
        opt = g["optimum"].to_numpy(float)
        gap = np.where(ok, gap_pct(g["length"].to_numpy(float), opt), penalty)
        per_problem.append(float(np.mean(gap)))
    return float(np.mean(per_problem)) if per_problem else float(penalty)


def _budget(ex: Experiment):
    """The budget as a study's identity sees it: a CPU-second budget is another study; a wall one keeps its old digest."""
    return (ex.budget, ex.budget_clock) if ex.budget is not None and ex.budget_clock != "wall" else ex.budget


def study_identity(spec: CampaignSpec, ex: Experiment, pe: PlannerEntry, dims: list[Dimension], seed: int,
                   penalty: float) -> str:
    """A digest of everything a study's trials depend on: the entry (planner, fixed parameters such as ants and
    iterations, search space), its problems, runs, seeds and budget (with its clock), the time limit, the TPE seed and the penalty.
    A study is reused only under the same settings; other settings get a study of their own."""
    import hashlib

    what = repr((pe.name, sorted(pe.params.items()), sorted((k, repr(v)) for k, v in pe.tune.items()),
                 [(d.name, repr(d.distribution())) for d in dims], ex.maps, ex.runs, ex.seed, _budget(ex),
                 spec.time_limit, spec.memory_limit, int(seed), float(penalty)))
    return hashlib.sha256(what.encode()).hexdigest()[:12]


def _targets(spec: CampaignSpec, registry, seed: int = 0, penalty: float = 100.0) -> list[_Target]:
    out = []
    for ex in spec.experiments:
        for pe in ex.planners:
            cls = registry.planner(pe.name)
            owner = f"{spec.path or spec.name}: planner {pe.label!r}"
            dims = search_space(cls.Params, cls.configure(pe.params).params, pe.tune, owner)
            if not dims:
                raise SpecError(f"{owner}: nothing to tune (no parameter of {pe.name!r} declares a search space; add tune = {{...}})")
            ident = study_identity(spec, ex, pe, dims, seed, penalty)
            out.append(_Target(ex, pe, f"{spec.name}/{ex.name}/{pe.label}#{ident}", dims))
    labels = [t.entry.label for t in out]
    dup = sorted({x for x in labels if labels.count(x) > 1})
    if dup:
        raise SpecError(f"{spec.path or spec.name}: label {dup[0]!r} appears in two experiments; TUNED.toml keys its tables by label")
    return out


def _complete(study, trials: int | None = None):
    from optuna.trial import TrialState

    done = sorted(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)), key=lambda t: t.number)
    return done if trials is None else done[:trials]


def _fail_stale(study) -> int:
    """Trials a killed process left RUNNING: marked FAIL so they are neither counted nor modelled."""
    from optuna.trial import TrialState

    stale = study.get_trials(deepcopy=False, states=(TrialState.RUNNING, TrialState.WAITING))
    for t in stale:
        study.tell(t.number, state=TrialState.FAIL)
    return len(stale)


def tune_spec(spec: CampaignSpec, store_path: str | FsPath, executor, registry, *, trials: int = 30, seed: int = 0,
              penalty: float = 100.0, log: Callable[[str], None] | None = None) -> TuneSummary:
    """Tune every planner entry of ``spec`` with ``trials`` TPE trials each; the store keeps studies and runs."""
    import optuna

    if trials < 1:
        raise PlanbenchError("--trials must be >= 1")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    t0 = time.perf_counter()
    store_path = FsPath(store_path).resolve()
    store_path.parent.mkdir(parents=True, exist_ok=True)
    targets = _targets(spec, registry, seed, penalty)
    from planbench.harness.store import store_lock
    from planbench.harness.writers import writer_claim

    with store_lock(store_path), writer_claim(store_path):  # one writer per store: a second is told it is busy
        return _tune(spec, store_path, executor, registry, targets, trials, seed, penalty, log, t0)


def _tune(spec, store_path, executor, registry, targets, trials, seed, penalty, log, t0) -> TuneSummary:
    import optuna
    from optuna.samplers import TPESampler

    from planbench.harness.campaign import run_campaign
    from planbench.harness.results import load_runs

    # Our tables are there already (writer_claim opened the store): the file is a planbench store that also holds the studies.
    url = f"sqlite:///{store_path}"
    try:
        storage = optuna.storages.RDBStorage(url, engine_kwargs={"connect_args": {"timeout": 60}})
    except Exception as exc:
        raise PlanbenchError(f"{store_path}: cannot open the tuning store ({type(exc).__name__}: {exc})") from None
    resumed = 0
    studies = {}
    for t in targets:
        study = studies[t.study_name] = optuna.create_study(study_name=t.study_name, storage=storage, direction="minimize",
                                                            load_if_exists=True)
        _fail_stale(study)
        resumed += min(len(_complete(study)), trials)
    if log and resumed:
        log(f"resuming: {resumed} finished trials found in {store_path}")
    pool = executor if executor is not None else KeepAlivePool()
    computed = 0
    camp = f"tune:{spec.name}"
    try:
        while True:
            batch = []
            for t in targets:
                study = studies[t.study_name]
                n = len(_complete(study))
                if n >= trials:
                    continue
                study.sampler = TPESampler(seed=seed + n, n_startup_trials=N_STARTUP)  # trial n: seed + n (see above)
                trial = study.ask({d.name: d.distribution() for d in t.dims})
                params = {**t.entry.params, **trial.params}
                batch.append((t, study, trial, params, n))
            if not batch:
                break
            valid, experiments = [], []
            for t, study, trial, params, n in batch:
                try:
                    registry.planner(t.entry.name).configure(params)
                except PlanbenchError as exc:
                    trial.set_user_attr("invalid", str(exc))
                    study.tell(trial, float(penalty))
                    computed += 1
                    continue
                name = f"{t.experiment.name}/{t.entry.label}"
                pe = replace(t.entry, params=params, smoother="none", smoother_params={}, tune={})
                experiments.append(replace(t.experiment, name=name, planners=(pe,)))
                valid.append((t, study, trial, params, n, name))
            if experiments:
                sub = CampaignSpec(name=camp, experiments=tuple(experiments), time_limit=spec.time_limit, source=spec.source,
                                   path=spec.path, description=f"tuning runs of {spec.name}")
                s = run_campaign(sub, store_path, pool, registry, quiet=True)
                runs = load_runs(store_path, camp)
                for t, study, trial, params, n, name in valid:
                    value = objective(runs[runs["experiment"] == name], penalty)
                    own = int((runs["experiment"] == name).sum())  # this trial's runs, not the whole round's
                    trial.set_user_attr("pid", os.getpid())
                    trial.set_user_attr("runs", own)
                    study.tell(trial, value)
                    computed += 1
                    if log:
                        log(f"{t.entry.label}: trial {n + 1}/{trials} gap {value:.3f} % over its {own} runs")
    finally:
        if hasattr(pool, "close"):
            pool.close()
    entries, values = [], {}
    for t in targets:
        done = _complete(studies[t.study_name], trials)
        best = min(done, key=lambda tr: (tr.value, tr.number))
        values[t.entry.label] = [float(tr.value) for tr in done]
        entries.append(TunedEntry(t.entry.label, t.entry.name, {**t.entry.params, **best.params}, len(done), float(best.value),
                                  spec.name, seed, float(penalty)))
    return TuneSummary(entries, computed, resumed, time.perf_counter() - t0, store_path, values)


class LocalDask:
    """``--dask local`` for a tune: one embedded LocalCluster for all rounds (one per round costs seconds each)."""

    name = "dask"

    def __init__(self, workers: int | None = None) -> None:
        self.workers = max(1, workers or os.cpu_count() or 1)
        self.cluster = None

    def map(self, tasks):
        from planbench.harness.executors import DaskExecutor

        if self.cluster is None:
            from dask.distributed import LocalCluster

            self.cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True, dashboard_address=None,
                                        silence_logs=40)
        yield from DaskExecutor(self.cluster.scheduler_address, self.workers).map(tasks)

    def close(self) -> None:
        if self.cluster is not None:
            self.cluster.close()
            self.cluster = None


def resolve_executor(workers: int | None, dask: str | None, serial: bool = False):
    """The tune's executor: a kept-alive sandbox pool by default, one LocalCluster for ``--dask local``, else
    what ``make_executor`` gives (a remote scheduler, or serial)."""
    from planbench.harness.executors import make_executor

    if dask == "local":
        return LocalDask(workers)
    if serial or dask:
        return make_executor(workers, dask, serial=serial)
    return KeepAlivePool(workers)


__all__ = ["KeepAlivePool", "LocalDask", "TuneSummary", "objective", "resolve_executor", "tune_spec"]
