"""Metrics that misbehave on purpose (chosen by TOY_METRIC), beside a good one: a metric's failure is its own."""
import os
import time

import planbench as pb
from planbench.formats import Metric


def _bad(path, problem):
    how = os.environ.get("TOY_METRIC", "")
    if how == "sleep":
        time.sleep(10_000)
    if how == "raise":
        raise RuntimeError("toy metric failure")
    if how == "lots":
        return "lots"
    if how == "huge":
        return 10**400
    if how == "exit":
        os._exit(3)
    return 1.0


@pb.hookimpl
def register_metrics(register):
    if os.environ.get("TOY_METRIC"):
        register(Metric("toy-bad", _bad, "misbehaves as TOY_METRIC says"))
        register(Metric("toy-good", lambda path, problem: 7.0, "always 7"))
