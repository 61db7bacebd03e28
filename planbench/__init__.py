"""planbench: a plugin framework for fair, reproducible comparisons of path planners on grid maps.

Every public name is loaded on first use (PEP 562), so ``import planbench`` costs nothing and a
command, a worker or a plugin pays only for what it touches. Plugins import from ``planbench`` itself
or from the documented public modules in ``PUBLIC_MODULES``.
"""
from __future__ import annotations

import importlib
from typing import Any

# Bound now (it is cheap): the function `registry`, not the submodule of the same name, is `planbench.registry`.
from planbench.registry import Registry, registry

__version__ = "0.1.0"

# Modules a plugin may import by name besides ``planbench``: the data model and interfaces, map formats and
# metrics, the hooks and errors. Anything else (harness, report, cli, ...) is internal.
PUBLIC_MODULES = (
    "planbench", "planbench.core", "planbench.core.gridmap", "planbench.core.interfaces", "planbench.core.model",
    "planbench.deadline", "planbench.errors", "planbench.formats", "planbench.hookspecs", "planbench.metrics", "planbench.seeds",
)

_ERRORS = ("HarnessError", "MapFormatError", "ParameterError", "PlanbenchError", "PlannerCheckError", "PluginError",
           "ProblemError", "ReportError", "SpecError", "StoreError", "UnknownPluginError")

_LAZY: dict[str, str] = {
    **{n: "planbench.core" for n in ("CORNER_RULES", "GridMap", "NoParams", "Path", "PlanResult", "Planner", "Problem",
                                     "Smoother", "make_params")},
    **{n: "planbench.errors" for n in _ERRORS},
    "Deadline": "planbench.deadline",
    "tiny_problem": "planbench.warmup", "tiny_path": "planbench.warmup",  # for a plugin's own warm_up(problem)
    "RunOutcome": "planbench.evaluate", "run_once": "planbench.evaluate",
    "MapFormat": "planbench.formats", "Metric": "planbench.formats", "ScenarioLine": "planbench.formats",
    "read_map": "planbench.formats",
    "hookimpl": "planbench.hookspecs",
    "Aggregate": "planbench.metrics", "aggregate": "planbench.metrics", "convergence_generation": "planbench.metrics",
    "Verdict": "planbench.referee", "check_path": "planbench.referee", "fits": "planbench.referee",
    "clear_segments": "planbench.referee", "continuous_optimum": "planbench.visibility",
    "Reading": "planbench.readings", "readings_of": "planbench.readings",
    **{n: "planbench.processes" for n in ("child_command", "child_env", "die_with_parent", "kill_group", "signal_name")},
    "SEED_MAX": "planbench.seeds", "generator_seed": "planbench.seeds",
    # campaigns, reports and export pull in pandas, SQLite and matplotlib
    "load_spec": "planbench.harness", "run_campaign": "planbench.harness", "make_executor": "planbench.harness",
    "load_runs": "planbench.harness", "aggregate_table": "planbench.harness", "build_report": "planbench.report",
    "write_ompl_logs": "planbench.export_ompl", "check_planner": "planbench.testing", "check_smoother": "planbench.testing",
    "tune_spec": "planbench.tune", "read_tuned": "planbench.tune",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = globals()[name] = getattr(importlib.import_module(_LAZY[name]), name)
        return value
    raise AttributeError(f"module 'planbench' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = sorted([*_LAZY, "Registry", "registry"])
