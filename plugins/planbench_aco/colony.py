"""From a parameter dataclass to the engine's typed parameters and switches, and back to a PlanResult."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from planbench import Deadline, ParameterError, generator_seed
from planbench.core.model import Path, PlanResult, Problem
from planbench_aco import engine as E
from planbench_search import distances_to

HEUR = {"goal": E.HEUR_GOAL_INV, "step": E.HEUR_STEP_INV}
DEPOSIT = {"all": E.DEP_ALL, "iteration-best": E.DEP_ITER_BEST, "best-so-far": E.DEP_BEST_SO_FAR}


def goal_distances(problem: Problem, kind: str) -> np.ndarray:
    """d_jE for every cell, flattened: straight-line, octile, or obstacle-aware (one reverse Dijkstra)."""
    m = problem.map
    gx, gy = problem.goal
    if kind == "geodesic":
        return np.ascontiguousarray(distances_to(problem.free_map, problem.goal).reshape(-1))
    ys, xs = np.mgrid[0 : m.height, 0 : m.width]
    dx, dy = np.abs(xs - gx), np.abs(ys - gy)
    if kind == "octile":
        d = dx + dy + (math.sqrt(2) - 2) * np.minimum(dx, dy)
    else:
        d = np.hypot(dx, dy)
    return np.ascontiguousarray(d.reshape(-1).astype(np.float64))


def turn_factors(p) -> np.ndarray:
    """F[k] for a turn of k * 45 degrees: mu^nu (Eq. 12) times phi^gamma (Eq. 14); 0 forbids the move."""
    f = np.ones(5)
    for k in range(5):
        if p.nonholonomic:
            f[k] *= E.eq12_mu(k * math.pi / 4, p.max_turn == "right-angle") ** p.nu  # Eqs. 11-12
        if p.smoothing_factor:
            f[k] *= E.eq14_phi(k == 0, p.chi) ** p.gamma_smooth  # Eqs. 13-14
    return f


def first_heading(problem: Problem, p) -> int:
    """Direction code (0 = east, counter-clockwise in screen axes) the ant faces before moving, or -1."""
    if p.first_heading != "goal" or not (p.nonholonomic or p.smoothing_factor):
        return -1
    (sx, sy), (gx, gy) = problem.start, problem.goal
    return int(round(math.atan2(gy - sy, gx - sx) / (math.pi / 4))) % 8


@dataclass
class EngineSetup:
    """Everything ``engine.run_colony`` takes besides the map: what one variant's configuration compiles to."""

    params: E.Params
    switches: E.Switches
    dist_goal: np.ndarray
    turn_factor: np.ndarray = field(default_factory=lambda: np.ones(5))
    first_prev: int = -1
    tau_init: np.ndarray | None = None
    log_eta: np.ndarray = field(default_factory=lambda: np.zeros(0))
    log_eta_turn: np.ndarray = field(default_factory=lambda: np.zeros(0))
    log_static: np.ndarray = field(default_factory=lambda: np.zeros(0))
    align: np.ndarray = field(default_factory=lambda: np.zeros(0))


def engine_params(p) -> tuple[E.Params, E.Switches]:
    """An AcoParams (ACO, ACO1-4, NMS-EACO) as the engine's numbers and switches."""
    prm = E.Params.of(ants=p.ants, iters=p.iterations, alpha=p.alpha, beta=p.beta, rho=p.rho, Q=p.Q, tau0=p.tau0,
                      eps=p.epsilon, gamma_turn=p.gamma_turn)
    if p.astar_heuristic:
        # Eqs. 5-6 belong to the A*-guided heuristic alone: u (and a rising epsilon) act only where it is on, so
        # ACO, ACO2-ACO4 and nf-aco stay "basic ACO plus exactly one strategy" whatever u_mode says.
        umode = E.U_EXPONENT if p.u_mode == "exponent" else E.U_FACTOR  # Eq. 6
        epsmode = E.EPS_RISING if p.epsilon_mode == "rising" else E.EPS_CONST  # Eq. 5
    else:
        umode, epsmode = E.U_NONE, E.EPS_CONST
    sw = E.Switches(heur=E.HEUR_EQ5 if p.astar_heuristic else HEUR[p.heuristic], umode=umode, epsmode=epsmode,
                    update=E.UPD_NMS if p.enhanced_update else E.UPD_AS, deposit=DEPOSIT[p.deposit],
                    goal_take=int(p.goal_take))
    return prm, sw


def aco_setup(problem: Problem, p) -> EngineSetup:
    """The engine inputs of ACO, ACO1-ACO4 and NMS-EACO."""
    prm, sw = engine_params(p)
    return EngineSetup(prm, sw, goal_distances(problem, p.d_je if p.astar_heuristic else "euclidean"),
                       turn_factors(p), first_heading(problem, p))


def run(problem: Problem, setup: EngineSetup, seed: int, deadline: Deadline | None = None,
        t0: float | None = None) -> PlanResult:
    """One seeded colony run on ``problem``; the history is the best length so far per iteration.

    With a ``deadline`` (made when the plan call started, on the run's budget clock) a watcher thread raises the
    kernel's stop flag once it is spent and the colony ends after the generation it is in; the history then covers
    the generations that ran; ``t0`` (perf_counter at the plan call's start) begins its ``time_s``."""
    t0 = time.perf_counter() if t0 is None else t0
    m = problem.free_map  # a disc robot's moves (the map itself for a point)
    if setup.params.iters == 0 and (deadline is None or deadline.budget is None):
        raise ParameterError("ACO: iterations = 0 runs until the budget, and this run has none; give the experiment "
                             "a budget (seconds) or set iterations >= 1")
    (sx, sy), (gx, gy) = problem.start, problem.goal
    prm, ctl = setup.params, np.zeros(2, dtype=np.int64)  # ctl: [STOP, DONE], shared with the watcher thread
    tau_init = setup.tau_init if setup.tau_init is not None else np.full(m.width * m.height * 8, prm.tau0)
    with (deadline or Deadline(None)).watch(lambda: ctl.__setitem__(E.STOP, 1)):
        cells, best, h_best, h_iter, h_mean, h_dead, h_ok, steps, _ = E.run_colony(
            m.move_mask, m.width, sy * m.width + sx, gy * m.width + gx, setup.dist_goal, setup.turn_factor, setup.first_prev,
            tau_init, setup.log_eta, setup.log_eta_turn, setup.log_static, setup.align, prm, setup.switches, ctl,
            generator_seed(seed),
        )
    iterations = int(ctl[E.DONE])
    h_best, h_iter, h_mean, h_dead, h_ok = (a[:iterations] for a in (h_best, h_iter, h_mean, h_dead, h_ok))
    elapsed = time.perf_counter() - t0
    launched = prm.ants * iterations
    capped = prm.iters > 0 and iterations >= prm.iters or iterations >= E.OPEN_MAX
    info = {
        "stopped_by": "cap" if capped else "budget",  # the iteration count, or the budget's stop flag
        "ant_steps": int(steps),
        "expanded": int(steps),  # the run's work (PlanResult): every step of every ant
        "ants_launched": launched,
        "deadlocks": int(h_dead.sum()),
        "deadlock_rate": float(h_dead.sum()) / launched,  # lost ants cost something: reported beside length
        "iteration_best": h_iter.tolist(),
        "iteration_mean": h_mean.tolist(),
        "deadlocks_per_iteration": h_dead.tolist(),
        "arrivals_per_iteration": h_ok.tolist(),
    }
    if not math.isfinite(best):
        info["reason"] = f"no ant reached the goal in {iterations} iterations ({int(h_dead.sum())} deadlocks)"
        if setup.turn_factor[2] == 0.0:  # Eq. 12 read strictly: an ant turns at most 45 degrees per step
            where = " on a map without corner cutting" if m.diagonal == "no-cut" else ""
            info["reason"] += (f"; ants that turn at most 45 degrees a step and never step back are easily trapped{where}: "
                               "max_turn = \"right-angle\" lets them turn square")
        return PlanResult(None, "failed", h_best, iterations, elapsed, info)
    xy = np.column_stack([cells % m.width, cells // m.width])
    return PlanResult(Path.from_cells(xy), "solved", h_best, iterations, elapsed, info)
