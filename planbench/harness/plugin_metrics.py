"""Metrics registered by plugins (``register_metrics``): stored per run as one JSON column, averaged per entry.

The store has a column for each built-in metric; a plugin's are open-ended, so each run keeps them as
``metrics`` = {name: value} (null where the metric failed or the run had no valid path). ``results`` and the
report's per-entry tables show each one's mean over an entry's valid runs as a column ``metric:NAME``.
"""
from __future__ import annotations

import json
import math
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the store imports this module to write runs: pandas only where tables are read
    import pandas as pd

PREFIX = "metric:"  # an aggregate column holding a plugin metric's mean, e.g. "metric:toy-good"


def stored_metrics(values: dict[str, Any], builtin: tuple[str, ...]) -> str | None:
    """The JSON a run stores for the metrics that have no column of their own (None when there are none)."""
    extra = {}
    for name, v in values.items():
        if name in builtin:
            continue
        try:
            f = float(v)
        except (TypeError, ValueError, OverflowError):
            f = math.nan
        extra[name] = f if math.isfinite(f) else None
    return json.dumps(extra, sort_keys=True) if extra else None


def metric_frame(runs: "pd.DataFrame") -> "pd.DataFrame":
    """One column per plugin metric a run recorded (NaN where it did not), aligned with ``runs``."""
    import pandas as pd

    if "metrics" not in runs:
        return pd.DataFrame(index=runs.index)
    rows = [json.loads(m) if isinstance(m, str) and m else {} for m in runs["metrics"]]
    frame = pd.DataFrame(rows, index=runs.index, dtype=float)
    return frame.reindex(columns=sorted(frame.columns))


def with_plugin_metrics(table: "pd.DataFrame", runs: "pd.DataFrame",
                        keys: tuple[str, ...] = ("experiment", "map", "label")) -> "pd.DataFrame":
    """``table`` (one row per ``keys``) with a ``metric:NAME`` column per plugin metric: its mean over valid runs."""
    values = metric_frame(runs)
    if values.empty or not len(values.columns):
        return table
    valid = values[runs["valid"].astype(bool)]
    means = valid.join(runs.loc[valid.index, list(keys)]).groupby(list(keys), sort=False).mean()
    means.columns = [PREFIX + c for c in means.columns]
    out = table.merge(means, how="left", left_on=list(keys), right_index=True)
    return out
