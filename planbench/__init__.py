"""planbench: a plugin framework for fair, reproducible comparisons of path planners on grid maps."""
from planbench.core import CORNER_RULES, GridMap, NoParams, Path, PlanResult, Planner, Problem, Smoother, make_params
from planbench.errors import (
    MapFormatError,
    ParameterError,
    PlanbenchError,
    PluginError,
    ProblemError,
    SpecError,
    StoreError,
    UnknownPluginError,
)
from planbench.evaluate import RunOutcome, run_once
from planbench.formats import MapFormat, Metric, ScenarioLine, read_map
from planbench.hookspecs import hookimpl
from planbench.metrics import Aggregate, aggregate, convergence_generation
from planbench.referee import Verdict, check_path
from planbench.registry import Registry, registry

__version__ = "0.1.0"

__all__ = [
    "Aggregate", "CORNER_RULES", "GridMap", "MapFormat", "MapFormatError", "Metric", "NoParams", "ParameterError",
    "Path", "PlanResult", "PlanbenchError", "Planner", "PluginError", "Problem", "ProblemError", "Registry",
    "RunOutcome", "ScenarioLine", "Smoother", "SpecError", "StoreError", "UnknownPluginError", "Verdict",
    "aggregate", "check_path", "convergence_generation", "hookimpl", "make_params", "read_map", "registry", "run_once",
]
