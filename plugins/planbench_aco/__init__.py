"""The ACO family on one compiled engine: aco, aco1-aco4, nms-eaco (and the published variants).

Declared lazily: the engine (numba) is imported only when one of these planners is asked for."""
from importlib import import_module

from planbench import hookimpl

_P, _V = "planbench_aco.planners", "planbench_aco.variants"
DECLARED = {
    "aco": f"{_P}:Aco", "aco1": f"{_P}:Aco1", "aco2": f"{_P}:Aco2", "aco3": f"{_P}:Aco3", "aco4": f"{_P}:Aco4",
    "nms-eaco": f"{_P}:NmsEaco", "nf-aco": f"{_V}:NfAco", "acs": f"{_V}:Acs", "mmas": f"{_V}:Mmas",
    "iaaco": f"{_V}:Iaaco", "maaco": f"{_V}:Maaco", "iqaco": f"{_V}:Iqaco",
}
_EXPORTS = {"AcoParams": "planbench_aco.params", "PLANNERS": _P, "VARIANTS": _V}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@hookimpl
def register_planners(register):
    for name, target in DECLARED.items():
        register.lazy(name, target)
