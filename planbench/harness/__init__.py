"""The campaign harness: TOML specs, stable run keys, a resumable SQLite store, executors, fault isolation.

Names load on first use, so `plan` (which needs the sandbox and the referee) never imports pandas."""
from importlib import import_module

_WHERE = {
    "CampaignSummary": "campaign", "run_campaign": "campaign",
    "DaskExecutor": "executors", "PoolExecutor": "executors", "SerialExecutor": "executors", "make_executor": "executors",
    "aggregate_table": "results", "load_histories": "results", "load_runs": "results",
    "CampaignSpec": "spec", "load_spec": "spec", "parse_spec": "spec", "Store": "store", "Task": "tasks", "expand": "tasks",
}


def __getattr__(name: str):
    if name in _WHERE:
        return getattr(import_module(f"planbench.harness.{_WHERE[name]}"), name)
    raise AttributeError(f"module 'planbench.harness' has no attribute {name!r}")


__all__ = [
    "CampaignSpec", "CampaignSummary", "DaskExecutor", "PoolExecutor", "SerialExecutor", "Store", "Task",
    "aggregate_table", "expand", "load_histories", "load_runs", "load_spec", "make_executor", "parse_spec", "run_campaign",
]
