"""TUNED.toml: one table per planner label with the planner, its tuned parameters and how they were found."""
from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any

from planbench.errors import SpecError


@dataclass(frozen=True)
class TunedEntry:
    """The tuned configuration of one label: planner name, parameters, trial count, objective, training spec."""

    label: str
    planner: str
    params: dict[str, Any] = field(default_factory=dict)
    trials: int = 0
    objective: float = math.nan
    training_spec: str = ""
    seed: int = 0
    penalty: float = 100.0


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
    if isinstance(v, str):
        return json.dumps(v)
    raise TypeError(f"cannot write {type(v).__name__} {v!r} to TOML")


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else json.dumps(k)


def write_tuned(path: str | FsPath, entries: list[TunedEntry], header: str = "") -> FsPath:
    """Write entries in the given order; the text depends on the entries alone (no clock), so equal tunes give equal files."""
    lines = [f"# {line}" for line in header.splitlines()] + ([""] if header else [])
    for e in entries:
        params = ", ".join(f"{_key(k)} = {_value(v)}" for k, v in e.params.items())
        lines += [f"[{json.dumps(e.label)}]", f"planner = {_value(e.planner)}", f"params = {{ {params} }}" if params else "params = {}",
                  f"trials = {e.trials}", f"objective = {_value(float(e.objective))}  # mean gap % over the training problems",
                  f"training_spec = {_value(e.training_spec)}", f"seed = {e.seed}", f"penalty = {_value(float(e.penalty))}", ""]
    p = FsPath(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text("\n".join(lines), encoding="utf-8")
    return p


def read_tuned(path: str | FsPath) -> dict[str, TunedEntry]:
    """Label -> TunedEntry; a SpecError names the file and the table when something is missing."""
    p = FsPath(path)
    if not p.is_file():
        raise SpecError(f"{p}: no such tuned file (write one with `planbench tune SPEC -o {p.name}`)")
    try:
        doc = tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{p}: not valid TOML ({exc})") from None
    out = {}
    for label, t in doc.items():
        if not isinstance(t, dict) or not isinstance(t.get("planner"), str) or not isinstance(t.get("params", {}), dict):
            raise SpecError(f"{p}: [{label!r}] needs planner = \"NAME\" and params = {{...}}")
        out[label] = TunedEntry(label, t["planner"], dict(t.get("params", {})), int(t.get("trials", 0)),
                                float(t.get("objective", math.nan)), str(t.get("training_spec", "")), int(t.get("seed", 0)),
                                float(t.get("penalty", 100.0)))
    return out
