"""The OMPL side of a plan: runs as a script in a fresh child process, one request per process.

Why a fresh process per plan: OMPL's C++ can segfault (e.g. some planners on Dubins), holds the GIL
for the whole solve, keeps static state (BIT*), seeds its RNG once per process, and nanobind prints
"leaked instances" at interpreter exit. One process per request, ended with ``os._exit`` after the
reply, makes every run start from the same state and die quietly. This file imports only the
standard library and ``ompl`` (it is started by path, not as part of ``planbench``), so a child is
ready in well under a second.

Protocol: the parent writes one pickled request dict to stdin and closes it; the child writes one
pickled reply dict to the original stdout; anything OMPL prints goes to stderr.
"""
from __future__ import annotations

import gc
import math
import os
import pickle
import sys
import time

TWO_PI = 2.0 * math.pi
GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0
CPU_BACKSTOP = 1e6  # wall seconds of the timed condition when the budget is on the CPU clock


def wrap(a: float) -> float:
    """Angle in [-pi, pi): OMPL planners misbehave with yaw == pi."""
    a = (a + math.pi) % TWO_PI - math.pi
    return -math.pi if a >= math.pi else a


class DiscChecker:
    """Validity of a disc robot of radius ``r`` centred at (x, y) on a grid of unit obstacle squares.

    A state is valid when its centre lies in the map, in a free cell, and every occupied square (and
    the map edge) is at least ``r`` away. For each cell the occupied squares that can be that close
    are listed once, on first use, so a check costs a few float comparisons.
    """

    def __init__(self, occupied: bytes, width: int, height: int, radius: float, indexed: bool = False) -> None:
        self.w, self.h, self.r = width, height, radius
        self.indexed = indexed
        self.r2 = radius * radius
        self.occ = occupied
        self.k = max(1, math.ceil(radius)) if radius > 0 else 0
        self.near: dict[int, tuple] = {}
        self.calls = 0
        self.cpu_end = 0.0  # > 0: call ``expire`` once this process's CPU clock passes it (looked at every 256 calls)
        self.expire = None

    def _blocked(self, x: int, y: int) -> bool:
        return x < 0 or y < 0 or x >= self.w or y >= self.h or self.occ[y * self.w + x] != 0

    def _squares_near(self, cx: int, cy: int) -> tuple:
        k = self.k
        out = [
            (x, y)
            for y in range(cy - k, cy + k + 1)
            for x in range(cx - k, cx + k + 1)
            if (x, y) != (cx, cy) and self._blocked(x, y)
        ]
        return tuple(out)

    def __call__(self, state) -> bool:
        self.calls += 1
        if self.cpu_end and not self.calls & 255 and time.process_time() >= self.cpu_end:
            self.cpu_end = 0.0
            self.expire()
        if self.indexed:  # RealVectorStateSpace(2): coordinates by index (inline: this runs millions of times)
            x = state[0]
            y = state[1]
        else:
            x = state.getX()
            y = state.getY()
        cx = math.floor(x)
        cy = math.floor(y)
        if cx < 0 or cy < 0 or cx >= self.w or cy >= self.h:
            return False
        idx = cy * self.w + cx
        if self.occ[idx]:
            return False
        if self.k == 0:
            return True
        sq = self.near.get(idx)
        if sq is None:
            sq = self.near[idx] = self._squares_near(cx, cy)
        r2 = self.r2
        for ax, ay in sq:
            dx = ax - x if x < ax else (x - ax - 1.0 if x > ax + 1.0 else 0.0)
            dy = ay - y if y < ay else (y - ay - 1.0 if y > ay + 1.0 else 0.0)
            if dx * dx + dy * dy < r2:
                return False
        return True


def _space(ob, req):
    kind = req["space"]
    if kind == "reeds-shepp":
        space = ob.ReedsSheppStateSpace(req["turning_radius"])
    elif kind == "dubins":
        space = ob.DubinsStateSpace(req["turning_radius"])
    elif kind == "r2":
        space = ob.RealVectorStateSpace(2)
    else:
        space = ob.SE2StateSpace()
    b = ob.RealVectorBounds(2)
    b.setLow(0, 0.0)
    b.setHigh(0, float(req["width"]))
    b.setLow(1, 0.0)
    b.setHigh(1, float(req["height"]))
    space.setBounds(b)
    return space


def _state(space, x: float, y: float, yaw: float):
    s = space.allocState()
    if not hasattr(s, "setX"):  # R2: no heading
        s[0] = x
        s[1] = y
        return s
    s.setX(x)
    s.setY(y)
    s.setYaw(wrap(yaw))
    return s


def _read(s) -> tuple[float, float, float]:
    if not hasattr(s, "getX"):  # R2
        return (s[0], s[1], 0.0)
    return (s.getX(), s.getY(), s.getYaw())


def _motion_sign(p, q) -> int:
    """+1 when the chord p -> q runs along p's heading, -1 against it."""
    return 1 if (q[0] - p[0]) * math.cos(p[2]) + (q[1] - p[1]) * math.sin(p[2]) >= 0.0 else -1


def _densify(space, a, b, step: float, turning_radius: float | None) -> list[tuple[float, float, float]]:
    """States along the motion a -> b no more than ``step`` apart, with every cusp as a sample.

    A Reeds-Shepp motion can reverse, even for a few thousandths of a cell; a chord that straddles
    a cusp looks like a sideways jump with a tiny radius. Interpolation is uniform in arc length,
    so a chord much shorter than its arc hides a cusp: it is located (golden-section search for the
    farthest point along the direction of travel) and inserted, and both halves are checked again.
    """
    if turning_radius is None:  # SE2 and R2 motions are straight segments: the endpoints say it all
        return [_read(a), _read(b)]
    d = space.distance(a, b)
    n = max(1, math.ceil(d / step))
    out = space.allocState()

    def at(t: float):
        if t <= 0.0:
            return _read(a)
        if t >= 1.0:
            return _read(b)
        space.interpolate(a, b, t, out)
        return _read(out)

    def refine(t0: float, p0, t1: float, p1, depth: int) -> list:
        arc = d * (t1 - t0)
        chord = math.hypot(p1[0] - p0[0], p1[1] - p0[1])
        theta = arc / turning_radius
        if depth >= 8 or arc < 1e-9 or chord >= arc * (1.0 - theta * theta / 20.0 - 1e-4):
            return [p1]
        u = _motion_sign(p0, at(t0 + (t1 - t0) * 1e-6))
        ux, uy = u * math.cos(p0[2]), u * math.sin(p0[2])

        def g(t: float) -> float:
            p = at(t)
            return (p[0] - p0[0]) * ux + (p[1] - p0[1]) * uy

        lo, hi = t0, t1
        c1, c2 = hi - GOLDEN * (hi - lo), lo + GOLDEN * (hi - lo)
        g1, g2 = g(c1), g(c2)
        while hi - lo > 1e-13:
            if g1 > g2:
                hi, c2, g2 = c2, c1, g1
                c1 = hi - GOLDEN * (hi - lo)
                g1 = g(c1)
            else:
                lo, c1, g1 = c1, c2, g2
                c2 = lo + GOLDEN * (hi - lo)
                g2 = g(c2)
        tc = (lo + hi) / 2.0
        if tc - t0 < 1e-12 or t1 - tc < 1e-12:
            return [p1]
        pc = at(tc)
        return refine(t0, p0, tc, pc, depth + 1) + refine(tc, pc, t1, p1, depth + 1)

    pts = [at(0.0)]
    for k in range(1, n + 1):
        pts.extend(refine((k - 1) / n, pts[-1], k / n, at(k / n), 0))
    return pts


def solve(req: dict) -> dict:
    """Plan one request; returns plain Python data only (no OMPL objects outlive this call)."""
    from ompl import base as ob, geometric as og, util as ou

    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(int(req["seed"]))
    space = _space(ob, req)
    checker = DiscChecker(req["occupied"], req["width"], req["height"], req["robot_radius"], indexed=req["space"] == "r2")
    ss = og.SimpleSetup(space)
    ss.setStateValidityChecker(checker)
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(req["check_step"] / space.getMaximumExtent())
    sx, sy, syaw = req["start"]
    ss.setStartState(_state(space, sx, sy, syaw))
    gx, gy = req["goal"]
    goal = ob.GoalStates(si)
    for yaw in req["goal_yaws"][:1] if req["space"] == "r2" else req["goal_yaws"]:
        goal.addState(_state(space, gx, gy, yaw))
    ss.setGoal(goal)
    ss.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    planner = getattr(og, req["ompl_class"])(si)
    for setter, value in req["settings"].items():
        getattr(planner, setter)(value)
    ss.setPlanner(planner)

    counter = req["counter"]
    cap = int(req["max_iterations"])
    anytime = req["anytime"]
    history: list[float] = []
    stamps: list[float] = []
    budget = float(req["time_limit"])
    on_cpu = req.get("clock", "wall") == "cpu"  # the budget in CPU seconds of this process (the one that plans)
    t0 = time.perf_counter()
    cpu0 = time.process_time()
    cpu_end = cpu0 + budget

    def iterations() -> int:
        if counter == "numIterations":
            return planner.numIterations()
        if counter == "milestoneCount":
            return planner.milestoneCount()
        return checker.calls

    def stop() -> bool:
        it = iterations()
        if anytime and it > len(history):
            c = planner.bestCost().value()
            best = c if math.isfinite(c) else math.nan
            history.extend([best] * (it - len(history)))
            stamps.extend([time.perf_counter() - t0] * (it - len(stamps)))
        return (cap > 0 and counter != "none" and it >= cap) or (on_cpu and time.process_time() >= cpu_end)

    # On the CPU clock the timed condition is only a wall-clock backstop (the sandbox's time_limit is the real kill).
    timed = ob.timedPlannerTerminationCondition(CPU_BACKSTOP if on_cpu else budget)
    if req["ompl_class"] == "PRMstar" and not (cap > 0 and counter != "none"):
        # PRM* grows its roadmap in a second thread that evaluates the condition too; a Python condition
        # there contends for the GIL that solve() holds, and the child hung at the end (3 of 8 runs). On the CPU
        # clock the validity checker, which PRM* calls all the time, ends the C++ condition instead (a profiling
        # timer's signal handler ran up to 0.3 s late: Python runs it only between the main thread's bytecodes).
        ptc = timed
        if on_cpu:
            checker.cpu_end, checker.expire = cpu_end, timed.terminate
    else:
        ptc = ob.plannerOrTerminationCondition(timed, ob.PlannerTerminationCondition(stop))
    status = ss.solve(ptc)
    elapsed = time.perf_counter() - t0
    cpu = time.process_time() - cpu0
    reply = {"ompl_status": str(status), "time_s": elapsed, "cpu_s": cpu, "iterations": iterations(),
             "checks": checker.calls, "clock": "cpu" if on_cpu else "wall"}
    # What ended the solve: the iteration cap, the time budget, or the planner itself (a first solution, FMT*'s batch).
    capped = cap > 0 and counter != "none" and reply["iterations"] >= cap
    spent = cpu if on_cpu else elapsed
    reply["stopped_by"] = "cap" if capped else ("budget" if spent >= 0.98 * budget else "done")
    if not ss.haveExactSolutionPath():
        reply.update(status="failed", reason=f"OMPL found no exact solution ({status}) within the budget")
        reply.update(history=history, history_time=stamps)
        return reply
    path = og.PathGeometric(ss.getSolutionPath())
    if req["simplify"]:
        og.PathSimplifier(si).simplifyMax(path)
    cost = path.length()
    if anytime:
        stop()
        if history:
            history[-1] = min(cost, history[-1]) if math.isfinite(history[-1]) else cost
    else:
        history, stamps = [cost], [elapsed]
    kinematic = req["space"] not in ("se2", "r2")
    states = [path.getState(i) for i in range(path.getStateCount())]
    pts: list[tuple[float, float, float]] = [_read(states[0])]
    radius = req["turning_radius"] if kinematic else None
    for a, b in zip(states[:-1], states[1:]):
        pts.extend(_densify(space, a, b, req["sample_step"], radius)[1:])
    reply.update(
        status="solved", reason="", cost=cost, points=[(p[0], p[1]) for p in pts],
        headings=[p[2] for p in pts] if kinematic else None, history=history, history_time=stamps,
    )
    return reply


def _die_with_parent() -> None:
    """Be SIGKILLed when the sandbox that started us dies (no orphan at 99 % CPU), and exit if it already has."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, 9)  # PR_SET_PDEATHSIG, SIGKILL
    except (OSError, AttributeError):
        pass
    want = os.environ.get("PLANBENCH_PARENT_PID", "")
    if want.isdigit() and os.getppid() != int(want):
        os._exit(1)


def main() -> None:
    _die_with_parent()
    gc.disable()  # one short-lived plan per process: the collector only costs time (7 % of a solve, seen)
    proto = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)  # OMPL's chatter goes to stderr, never into the reply
    sys.stdout = sys.stderr
    req = pickle.load(sys.stdin.buffer)
    try:
        reply = solve(req)
    except Exception as exc:  # reported to the parent as a failed run with its reason
        reply = {"status": "error", "reason": f"OMPL raised {type(exc).__name__}: {exc}"}
    proto.write(pickle.dumps(reply, protocol=pickle.HIGHEST_PROTOCOL))
    proto.flush()
    os._exit(0)  # skip interpreter teardown: nothing OMPL holds is freed twice or reported leaked


if __name__ == "__main__":
    main()
