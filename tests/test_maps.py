"""The project's own maps: sizes, obstacle ratios and recorded optima hold (both corner rules)."""
from __future__ import annotations

import json
import pathlib

import pytest

from planbench import Problem, read_map
from planbench.oracle import optimum

MAPS = pathlib.Path(__file__).resolve().parents[1] / "maps"
TABLE = json.loads((MAPS / "optima.json").read_text())


@pytest.mark.parametrize("name", sorted(TABLE))
def test_recorded_optima(reg, name):
    e = TABLE[name]
    grid = read_map(MAPS / f"{name}.txt", reg.formats)
    assert grid.width == grid.height == e["size"]
    assert 0.20 <= grid.obstacle_ratio <= 0.32
    assert grid.obstacle_ratio == pytest.approx(e["obstacle_ratio"], abs=1e-4)
    for rule in ("cut", "no-cut"):
        best = optimum(Problem(grid.with_diagonal(rule), tuple(e["start"]), tuple(e["goal"])))
        assert best == pytest.approx(e[f"optimum_{rule}"], abs=1e-6)
    assert e["optimum_cut"] < e["optimum_no-cut"]
