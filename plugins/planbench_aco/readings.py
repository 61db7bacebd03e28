"""Where the NMS-EACO paper leaves room, the reading this plugin takes: declared on the planner classes (``readings``)
so the paper report's table of readings comes from here, beside the parameters that carry each decision."""
from __future__ import annotations

from planbench import Reading

TABLE1 = Reading(
    "Table 1's factors", "Table 1: alpha = 1.5 'heuristic function factor', beta = 0.5 'pheromone evaporation factor'; "
    "Section 2 uses alpha for the pheromone and beta for the heuristic exponent; rho is not listed",
    "Table 1's labels kept: heuristic exponent beta = 1.5, evaporation rho = 0.5",
    "the labels name what the numbers do; the symbols would leave rho unset", "beta")
ALPHA = Reading(
    "pheromone exponent alpha (Eq. 1)", "not given (Table 1's alpha is the heuristic factor)",
    "alpha = 1, the Ant System value", "the paper gives no pheromone exponent under Table 1's labels", "alpha")
ETA = Reading(
    "basic heuristic eta (Eq. 2)", "eta_ij = 1 / d_ij", "eta = 1 / d_jE, the straight line from the next cell to the goal "
    "(`heuristic = \"goal\"`)", "on a grid d_ij is 1 or sqrt 2 for every move, so 1/d_ij does not guide ants to the goal; "
    "1/d_jE is the grid-ACO tradition", "heuristic")
D_JE = Reading(
    "d_jE of Eq. 5", "Eq. 5's prose: the distance to the goal; Algorithm 1 line 3: A*'s heuristic",
    "octile distance (`d_je`), A*'s heuristic on an 8-connected grid", "the A*-guided heuristic should be A*'s own",
    "d_je", "astar_heuristic")
EPSILON = Reading(
    "epsilon of Eq. 5", "an 'adaptive' weight between d_ij and d_jE, neither value nor schedule given",
    "epsilon = 0.3, constant (`epsilon_mode = \"constant\"`; `rising` grows it with the iteration)",
    "no schedule is published; a constant keeps the heuristic the same in every iteration", "epsilon", "astar_heuristic")
U = Reading(
    "u of Eq. 6", "u multiplies eta in Eq. 5", "u scales the heuristic exponent (`u_mode = \"exponent\"`)",
    "a constant factor on every eta cancels in Eq. 1's normalisation, so read literally u would do nothing", "u_mode",
    "astar_heuristic")
GOAL = Reading(
    "an ant beside the goal", "not said", "steps into the goal (`goal_take`)",
    "common practice; without it ants pass the goal by and deadlock", "goal_take")
DEPOSIT = Reading(
    "who deposits (Algorithm 1 line 25)", "'elitist selection'", "every successful ant deposits (Eqs. 7-9), plus the "
    "elite bonus q Q / L_b (`deposit = \"all\"`)", "Eq. 8 sums over ants; the elite term is Eq. 10's", "deposit",
    "enhanced_update")
EQ12 = Reading(
    "turn limit of Eq. 12", "mu = 0 for |theta| >= pi/2", "read strictly: straight and +-45 degree turns only "
    "(`max_turn = \"strict\"`; `right-angle` allows |theta| <= pi/2)", "the equation as printed; the right-angle reading "
    "is a separate, named configuration", "max_turn", "nonholonomic")
GAMMA = Reading(
    "gamma of Eqs. 9 and 13", "one symbol, gamma = 0.6, in the deposit's turn penalty and the smoothing exponent",
    "two parameters, both 0.6 (`gamma_turn`, `gamma_smooth`)", "the two equations use it for different things",
    "gamma_smooth", "smoothing_factor")
BEZIER = Reading(
    "Bezier smoothing (Eq. 15)", "cubic Bezier curves over the best path; joins and collisions not discussed",
    "groups of 4 waypoints sharing end points, each piece checked exactly; a colliding piece falls back to 3, then 2 "
    "points (the original segment)", "the paper's curves can cut obstacle corners; the result must stay collision-free",
    "bezier", "bezier")

BASIC = (TABLE1, ALPHA, ETA, GOAL)
STRATEGIES = (D_JE, EPSILON, U, DEPOSIT, EQ12, GAMMA, BEZIER)
ALL = BASIC + STRATEGIES
