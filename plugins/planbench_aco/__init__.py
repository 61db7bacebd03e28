"""The ACO family on one compiled engine: aco, aco1-aco4, nms-eaco (and the published variants)."""
from planbench.hookspecs import hookimpl

from planbench_aco.params import AcoParams
from planbench_aco.planners import PLANNERS

__all__ = ["AcoParams", "PLANNERS"]


@hookimpl
def register_planners(register):
    for cls in PLANNERS:
        register(cls)
