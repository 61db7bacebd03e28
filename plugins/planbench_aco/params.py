"""Parameters of the ACO family: one frozen dataclass, one switch per NMS-EACO strategy.

Defaults are Table 1 of the NMS-EACO paper under the *label* reading (see ``TABLE1_READING``):
Table 1 calls alpha = 1.5 the "heuristic function factor" and beta = 0.5 the "pheromone evaporation
factor", while Section 2 uses alpha for the pheromone exponent and beta for the heuristic one, and
rho is never listed. We keep Section 2's symbols and trust Table 1's labels: heuristic exponent
beta = 1.5, evaporation rho = 0.5, pheromone exponent alpha = 1 (the Ant System value). The other
reading (alpha = 1.5, rho = 0.5, beta = 7 from the grid-ACO tradition) is the ``symbols`` preset and
is compared in the sensitivity table of benchmarks/aco_table.py.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from typing import Literal


MAX_ANTS = 100_000
MAX_ITERATIONS = 1_000_000


def _p(default, doc, tune: tuple | None = None, log: bool = False, choices: tuple | None = None, when: str | None = None):
    """A parameter field: its doc and, for `planbench tune`, its search space.

    ``tune = (low, high)`` (``log`` for a log scale) or ``choices``; ``when`` names a boolean field that must be on
    for the parameter to matter (Eq. 5's epsilon only with the A*-guided heuristic), so a planner's tuning budget is
    not spent on knobs it does not use.
    """
    meta: dict = {"doc": doc}
    if tune is not None:
        meta["tune"] = {"low": tune[0], "high": tune[1], "log": log}
    elif choices is not None:
        meta["tune"] = {"choices": list(choices)}
    if when is not None and "tune" in meta:
        meta["tune"]["when"] = when
    return field(default=default, metadata=meta)


TABLE1_READING = "labels"
SYMBOLS_READING = {"alpha": 1.5, "beta": 7.0, "rho": 0.5}


@dataclass(frozen=True)
class AcoParams:
    """Basic Ant System (Alg. 1) on the grid; each NMS-EACO strategy is one switch."""

    ants: int = _p(50, "ants per iteration (Table 1: m = 50)")
    iterations: int = _p(50, "iterations (Table 1: N_max = 50); 0 = anytime: generations until the run's budget, the "
                            "schedules of Eqs. 5-7 over 50 generations and held after them (needs a budget)")
    alpha: float = _p(1.0, "pheromone exponent (Eq. 1)", tune=(0.5, 3.0))
    beta: float = _p(1.5, "heuristic exponent (Eq. 1; Table 1's 'heuristic function factor' 1.5)", tune=(1.0, 12.0))
    rho: float = _p(0.5, "evaporation (Eq. 3; Table 1's 'pheromone evaporation factor' 0.5)", tune=(0.02, 0.9), log=True)
    Q: float = _p(20.0, "pheromone enhancement coefficient (Table 1: Q = 20)", tune=(1.0, 100.0), log=True)
    tau0: float = _p(1.0, "initial pheromone (Table 1: 1)")
    heuristic: Literal["goal", "step"] = _p(
        "goal", "basic eta: 1/d_jE (goal, the grid-ACO tradition) or 1/d_ij (step, Eq. 2 as printed)"
    )
    d_je: Literal["euclidean", "octile", "geodesic"] = _p(
        "octile",
        "d_jE of Eq. 5: octile (the A* heuristic of Algorithm 1 line 3), straight line (Eq. 5 prose) or obstacle-aware "
        "(reverse Dijkstra); the basic eta = 1/d_jE always uses the straight line, as grid ACO does",
    )
    goal_take: bool = _p(True, "an ant next to the goal steps into it (not in the paper; common practice)")
    # Strategy 1: A*-guided heuristic, Eqs. 5-6.
    astar_heuristic: bool = _p(False, "Eqs. 5-6: eta = u / exp(eps d_ij + (1 - eps) d_je)")
    epsilon: float = _p(0.3, "Eq. 5's distance weight (undefined in the paper)", tune=(0.0, 1.0), when="astar_heuristic")
    epsilon_mode: Literal["constant", "rising"] = _p("constant", "constant epsilon, or epsilon * N / N_max (only with astar_heuristic)")
    u_mode: Literal["exponent", "factor"] = _p(
        "exponent", "u of Eq. 6 scales the heuristic exponent (exponent) or multiplies eta literally (factor: cancels in Eq. 1); "
        "only with astar_heuristic (Eq. 6 is part of the A*-guided heuristic), ignored otherwise"
    )
    # Strategy 2: adaptive enhanced elite pheromone update with turn penalty, Eqs. 7-10.
    enhanced_update: bool = _p(False, "Eqs. 7-10: rho-weighted deposits Q/(L + gamma Z) plus an elite bonus q Q/L_b")
    gamma_turn: float = _p(0.6, "gamma of Eq. 9 (turn penalty in the deposit; Table 1: 0.6)", tune=(0.0, 3.0),
                            when="enhanced_update")
    deposit: Literal["all", "iteration-best"] = _p(
        "all", "which ants deposit (Algorithm 1 line 25's 'elitist selection' read as: all successful ants plus the elite bonus)"
    )
    # Strategy 3: nonholonomic transition, Eqs. 11-12.
    nonholonomic: bool = _p(False, "Eqs. 11-12: turning factor mu = exp(-|theta| / pi), 0 beyond the limit")
    nu: float = _p(0.6, "exponent of mu in Eq. 11 (Table 1: angle factor 0.6)", tune=(0.1, 3.0), when="nonholonomic")
    max_turn: Literal["strict", "right-angle"] = _p(
        "strict", "Eq. 12's |theta| < pi/2 (strict: straight and +-45 degrees) or <= pi/2 (right-angle)"
    )
    first_heading: Literal["free", "goal"] = _p("free", "heading before the first move: none (free) or facing the goal")
    # Strategy 4: smoothing factor, Eqs. 13-14.
    smoothing_factor: bool = _p(False, "Eqs. 13-14: phi = chi if the move keeps the heading, else 1 - chi")
    chi: float = _p(0.7, "turning factor chi of Eq. 14 (Table 1: 0.7)", tune=(0.5, 0.95), when="smoothing_factor")
    gamma_smooth: float = _p(0.6, "exponent gamma of Eq. 13 (Table 1: 0.6, the same symbol as Eq. 9)", tune=(0.1, 3.0),
                              when="smoothing_factor")
    # Strategy 5: global Bezier smoothing, Eq. 15.
    bezier: bool = _p(False, "Eq. 15: smooth the best path with the 'bezier' smoother unless another is given")

    def __post_init__(self) -> None:
        checks = [
            (1 <= self.ants <= MAX_ANTS, f"ants must be between 1 and {MAX_ANTS}"),
            # The history keeps a few numbers per iteration: a cap keeps a typo from allocating gigabytes.
            (0 <= self.iterations <= MAX_ITERATIONS,
             f"iterations must be between 1 and {MAX_ITERATIONS}, or 0 to run until the budget"),
            (0.0 < self.rho <= 1.0, "rho must lie in (0, 1]"),
            (self.tau0 > 0, "tau0 must be > 0"),
            (self.Q > 0, "Q must be > 0"),
            (0.0 <= self.epsilon <= 1.0, "epsilon must lie in [0, 1]"),
            (0.0 < self.chi < 1.0, "chi must lie in (0, 1)"),
        ]
        for ok, msg in checks:
            if not ok:
                raise ValueError(msg)


def with_defaults(cls: type, name: str, doc: str, **defaults) -> type:
    """A subclass of ``cls`` whose field defaults are replaced: how ACO1-4 and NMS-EACO differ from ACO."""
    ns = {"__doc__": doc, "__annotations__": {}}
    for f in fields(cls):
        if f.name in defaults:
            ns["__annotations__"][f.name] = f.type
            ns[f.name] = field(default=defaults[f.name], metadata=f.metadata)
    return dataclass(frozen=True)(type(name, (cls,), ns))


__all__ = ["AcoParams", "SYMBOLS_READING", "TABLE1_READING", "replace", "with_defaults"]
