"""planbench: a plugin framework for fair, reproducible comparisons of path planners on grid maps."""
from planbench.core import CORNER_RULES, GridMap, NoParams, Path, PlanResult, Planner, Problem, Smoother, make_params
from planbench.errors import (
    HarnessError,
    MapFormatError,
    ParameterError,
    PlanbenchError,
    PlannerCheckError,
    PluginError,
    ProblemError,
    ReportError,
    SpecError,
    StoreError,
    UnknownPluginError,
)
from planbench.evaluate import RunOutcome, run_once
from planbench.formats import MapFormat, Metric, ScenarioLine, read_map
from planbench.hookspecs import hookimpl
from planbench.metrics import Aggregate, aggregate, convergence_generation
from planbench.referee import Verdict, check_path
from planbench.readings import Reading, readings_of
from planbench.processes import child_command, child_env, die_with_parent, kill_group, signal_name
from planbench.registry import Registry, registry
from planbench.seeds import SEED_MAX, generator_seed

__version__ = "0.1.0"

# Campaign, report and export functions pull in pandas, SQLite and matplotlib: loaded on first use so
# that `import planbench` (and every worker process) stays quick.
_LAZY = {
    "load_spec": "planbench.harness", "run_campaign": "planbench.harness", "make_executor": "planbench.harness",
    "load_runs": "planbench.harness", "aggregate_table": "planbench.harness", "build_report": "planbench.report",
    "write_ompl_logs": "planbench.export_ompl", "check_planner": "planbench.testing",
    "tune_spec": "planbench.tune", "read_tuned": "planbench.tune",
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'planbench' has no attribute {name!r}")

__all__ = [
    "Aggregate", "CORNER_RULES", "HarnessError", "SEED_MAX", "child_command", "child_env", "die_with_parent", "generator_seed",
    "kill_group", "signal_name", "GridMap", "MapFormat", "MapFormatError", "Metric", "NoParams", "ParameterError",
    "Path", "PlanResult", "PlanbenchError", "Planner", "PlannerCheckError", "PluginError", "Problem", "ProblemError",
    "Reading", "Registry", "ReportError", "readings_of",
    "RunOutcome", "ScenarioLine", "Smoother", "SpecError", "StoreError", "UnknownPluginError", "Verdict",
    "aggregate", "check_path", "convergence_generation", "hookimpl", "make_params", "read_map", "registry", "run_once",
    *_LAZY,
]
