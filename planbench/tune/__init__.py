"""`planbench tune`: the same seeded TPE budget for every planner of a spec, resumable, written to a TUNED.toml."""
from planbench.tune.space import search_space
from planbench.tune.study import TuneSummary, tune_spec
from planbench.tune.tuned import TunedEntry, read_tuned, write_tuned

__all__ = ["TuneSummary", "TunedEntry", "read_tuned", "search_space", "tune_spec", "write_tuned"]
