"""The ACO family on one compiled engine: aco, aco1-aco4, nms-eaco (and the published variants)."""
from planbench.hookspecs import hookimpl

from planbench_aco.params import AcoParams
from planbench_aco.planners import PLANNERS
from planbench_aco.variants import VARIANTS

__all__ = ["AcoParams", "PLANNERS", "VARIANTS"]


@hookimpl
def register_planners(register):
    for cls in PLANNERS + VARIANTS:
        register(cls)
