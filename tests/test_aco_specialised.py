"""Every ACO variant walks exactly as before the engine was specialised per variant (issue 31, item 1).

tests/data/aco_walks.json was recorded with the one generic kernel (commit 1554950, before the per-variant
specialisations): per planner configuration, paper map, corner rule and seed, the best length, the best-so-far
and iteration-mean histories, ant steps and deadlocks. Any change in any ant's walk changes at least one of
them; record again only for a documented change of behaviour:
``python tests/test_aco_specialised.py --record``.
"""
from __future__ import annotations

import json
import math
import pathlib
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
FIXTURE = ROOT / "tests" / "data" / "aco_walks.json"
MAPS = {"Map-1": "map1.txt", "Map-2": "map2.txt", "Map-3": "map3.txt"}
SEEDS = (0, 1)
ITERATIONS = 12  # capped: past half of it extended ants walk, MAACO's V turns, MMAS may re-initialise

# Every registered ACO planner at its defaults, plus the switches the defaults leave off.
CONFIGS: dict[str, tuple[str, dict]] = {
    "aco": ("aco", {}), "aco1": ("aco1", {}), "aco2": ("aco2", {}), "aco3": ("aco3", {"max_turn": "right-angle"}),
    "aco4": ("aco4", {}), "nms-eaco": ("nms-eaco", {}), "nf-aco": ("nf-aco", {}), "acs": ("acs", {}),
    "mmas": ("mmas", {}), "iaaco": ("iaaco", {}), "maaco": ("maaco", {}), "iqaco": ("iqaco", {}),
    "nms-eaco right-angle": ("nms-eaco", {"max_turn": "right-angle"}),
    "nms-eaco goal heading": ("nms-eaco", {"max_turn": "right-angle", "first_heading": "goal"}),
    "aco step heuristic": ("aco", {"heuristic": "step"}),
    "aco1 factor rising geodesic": ("aco1", {"u_mode": "factor", "epsilon_mode": "rising", "d_je": "geodesic"}),
    "aco1 euclidean": ("aco1", {"d_je": "euclidean", "alpha": 1.5}),
    "aco2 iteration-best": ("aco2", {"deposit": "iteration-best"}),
    "nf-aco from start": ("nf-aco", {"extended_start": "start", "alpha": 2.0}),
    "mmas best-so-far grid": ("mmas", {"deposit": "best-so-far", "preset": "grid", "reinit_after": 3}),
    "acs grid": ("acs", {"preset": "grid"}),
}
CORNERS = {"Map-1": ("cut",), "Map-2": ("cut", "no-cut"), "Map-3": ("cut",)}


def cases() -> list[tuple[str, str, str, int]]:
    return [(c, m, corner, s) for c in CONFIGS for m in MAPS for corner in CORNERS[m] for s in SEEDS]


def key(config: str, map_name: str, corner: str, seed: int) -> str:
    return f"{config} | {map_name} {corner} | seed {seed}"


def _finite(xs) -> list:
    return [None if not math.isfinite(x) else float(x) for x in xs]


def walk(reg, config: str, map_name: str, corner: str, seed: int) -> dict:
    """What one run's ants did, in numbers that change when any walk changes."""
    from planbench import Problem, read_map

    name, params = CONFIGS[config]
    grid = read_map(ROOT / "maps" / MAPS[map_name], reg.formats, diagonal=corner)
    problem = Problem(grid, (0, 0), (grid.width - 1, grid.height - 1))
    res = reg.planner(name).configure({**params, "iterations": ITERATIONS}).plan(problem, seed=seed)
    return {
        "length": res.path.length if res.path is not None else None,
        "best": _finite(res.history),
        "mean": _finite(res.info["iteration_mean"]),
        "ant_steps": res.info["ant_steps"],
        "deadlocks": res.info["deadlocks"],
    }


def record() -> None:
    from planbench.registry import registry

    reg = registry()
    out = {key(*c): walk(reg, *c) for c in cases()}
    FIXTURE.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    print(f"wrote {len(out)} runs to {FIXTURE}")


@pytest.fixture(scope="module")
def recorded() -> dict:
    return json.loads(FIXTURE.read_text())


def test_fixture_covers_every_registered_aco_planner(reg, recorded):
    from planbench_aco import DECLARED

    assert {name for name, _ in CONFIGS.values()} == set(DECLARED)
    assert set(recorded) == {key(*c) for c in cases()}
    assert len(recorded) == len(CONFIGS) * 8


# Configurations whose switches compile a kernel of their own that no other test needs (about 10 s each on a
# fresh clone): slow, so the default suite compiles only the registered planners' kernels.
OWN_KERNEL = {"aco step heuristic", "aco1 factor rising geodesic", "aco1 euclidean", "aco2 iteration-best",
              "nf-aco from start", "mmas best-so-far grid"}


@pytest.mark.parametrize("config", [pytest.param(c, marks=pytest.mark.slow) if c in OWN_KERNEL else c for c in CONFIGS])
def test_walks_identical_to_the_generic_kernel(reg, recorded, config):
    for c in cases():
        if c[0] == config:
            assert walk(reg, *c) == recorded[key(*c)], key(*c)


if __name__ == "__main__" and "--record" in sys.argv:
    record()


def test_two_variants_in_one_process_each_return_their_own_arrays(tmp_path):
    """ACS after ACO in one worker raised SystemError ('descr' is NULL): both cached kernels were named
    `kernel.<locals>.run` and shared numba's environment. A fresh process, as a sandbox is, with both loaded."""
    import subprocess

    code = (
        "from planbench.registry import registry\nfrom planbench.formats import read_map\n"
        "from planbench.core.model import Problem\n"
        f"g = read_map({str(ROOT / 'maps' / 'map1.txt')!r}, diagonal='cut')\n"
        "p = Problem(g, (0, 0), (29, 29))\n"
        "for n in ('aco', 'acs', 'iqaco'):\n"
        "    r = registry().planner(n).configure({'iterations': 3})\n"
        "    res = r.plan(p, seed=0)\n"
        "    print(n, res.status, round(res.path.length, 4) if res.path is not None else None)\n"
    )
    for _ in range(2):  # the second process loads every kernel from numba's disk cache
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
        assert out.returncode == 0, out.stderr[-2000:]
        lines = out.stdout.split()
        assert lines[1::3] == ["solved"] * 3, out.stdout
