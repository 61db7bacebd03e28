"""The campaign harness: TOML specs, stable run keys, a resumable SQLite store, executors, fault isolation."""
from planbench.harness.campaign import CampaignSummary, run_campaign
from planbench.harness.executors import DaskExecutor, PoolExecutor, SerialExecutor, make_executor
from planbench.harness.results import aggregate_table, load_histories, load_runs
from planbench.harness.spec import CampaignSpec, load_spec, parse_spec
from planbench.harness.store import Store
from planbench.harness.tasks import Task, expand

__all__ = [
    "CampaignSpec", "CampaignSummary", "DaskExecutor", "PoolExecutor", "SerialExecutor", "Store", "Task",
    "aggregate_table", "expand", "load_histories", "load_runs", "load_spec", "make_executor", "parse_spec", "run_campaign",
]
