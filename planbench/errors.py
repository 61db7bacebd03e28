"""One exception hierarchy: every message says what was wrong and what to do about it."""
from __future__ import annotations


class PlanbenchError(Exception):
    """Base of every error planbench raises on purpose; the CLI prints it as one line, exit 2."""


class MapFormatError(PlanbenchError):
    """A map file could not be read: wrong format, ragged rows, unknown characters, bad header."""


class ProblemError(PlanbenchError):
    """A start or goal is outside the map, on an obstacle, or unreachable."""


class UnknownPluginError(PlanbenchError):
    """A planner, smoother, map format or metric name that no installed plugin registers."""


class ParameterError(PlanbenchError):
    """An unknown or ill-typed parameter for a planner or smoother."""


class PluginError(PlanbenchError):
    """A plugin misbehaved: raised, returned garbage, or could not be loaded."""


class SpecError(PlanbenchError):
    """A campaign spec is malformed: unknown key, missing file, bad type, unknown planner."""


class StoreError(PlanbenchError):
    """A result store could not be opened or does not hold what was asked for."""


class HarnessError(PlanbenchError):
    """The harness itself could not run (a worker could not start or load the plugins): nothing is stored."""


class ReportError(PlanbenchError):
    """A report cannot be written where or how it was asked: a foreign non-empty folder, a bad format or dpi."""


class PlannerCheckError(PluginError, AssertionError):
    """A planner failed planbench.testing.check_planner; an AssertionError too, so pytest shows it as a failed test."""
