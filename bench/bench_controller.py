"""
Benchmarks of the controller (wired into ``make bench`` by the lead). No timing in tests.

``bench_controller()``: warm-started solve time of the 600 s horizon on a 1 s grid (600 stages),
receding along a synthetic route (shift of ``shift_s`` between solves), with the structure-exploiting
``nlp`` solver (fatrop, SX, built once) called as the controller calls it (``solve_with_fallback``: the
hard-state problem first, the soft one if that fails; the count of soft solves is reported), and the
same problem written with CasADi Opti, IPOPT and MX functions (no expand; hard state bounds as well),
warm-started from its previous solution, measured in the same run.
"""
from __future__ import annotations

import time

import casadi as ca
import numpy as np

from aux_common.signals import N_U, N_X
from aux_controller.model import ControlModelParams, rhs
from aux_controller.nlp import NlpSolver
from aux_controller.problem import state_bounds
from aux_controller.scenarios import route_profile
from aux_controller.settings import ControllerSettings


def _opti_problem(settings: ControllerSettings, params: ControlModelParams, n: int, hard: bool):
    """
    Problem (2)-(3) in Opti with MX functions, for comparison.
    Same dynamics (RK4 one step), same bounds, exact terminal, the state bounds hard (on x_1..x_N) or
    L1-soft as in the NlpSolver of the same kind.
    """
    h = settings.problem.step_s
    x = ca.MX.sym('x', N_X)
    u = ca.MX.sym('u', N_U)
    v = ca.MX.sym('v', 4)
    f = ca.Function('f', [x, u, v], [ca.vertcat(*rhs(x, u, v, params))])
    k1 = f(x, u, v)
    k2 = f(x + h / 2 * k1, u, v)
    k3 = f(x + h / 2 * k2, u, v)
    k4 = f(x + h * k3, u, v)
    F = ca.Function('F', [x, u, v], [x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    opti = ca.Opti()
    X = opti.variable(N_X, n + 1)
    U = opti.variable(N_U, n)
    S = opti.variable(2, n) if not hard else ca.DM.zeros(2, n)
    x0 = opti.parameter(N_X)
    V = opti.parameter(4, n)
    D = opti.parameter(1, n)
    B = opti.parameter(4)
    xs = np.array([settings.problem.coolant_max_degc - settings.problem.coolant_min_degc,
                   settings.problem.soc_max - settings.problem.soc_min])
    rho = settings.problem.state_penalty * xs[0]
    eps_reg = settings.problem.electrical_regularisation
    J = 0
    for k in range(n):
        opti.subject_to(X[:, k + 1] == F(X[:, k], U[:, k], V[:, k]))
        J += h * (D[k] * U[2, k] + eps_reg * ((params.c10 * U[0, k] ** 3 + params.c11 * U[1, k] ** 3) / params.c8
                                              + 0.1 * U[2, k] ** 2) + rho * (S[0, k] / xs[0] + S[1, k] / xs[1]))
    opti.subject_to(X[:, 0] == x0)
    opti.subject_to(opti.bounded(settings.problem.pump_min, U[0, :], 1))
    opti.subject_to(opti.bounded(settings.problem.fan_min, U[1, :], 1))
    opti.subject_to(opti.bounded(0, U[2, :], 1))
    if hard:
        opti.subject_to(opti.bounded(B[0], X[0, 1:], B[1]))
        opti.subject_to(opti.bounded(B[2], X[1, 1:], B[3]))
    else:
        opti.subject_to(ca.vec(S) >= 0)
        opti.subject_to(X[0, :n] + S[0, :] >= B[0])
        opti.subject_to(X[0, :n] - S[0, :] <= B[1])
        opti.subject_to(X[1, :n] + S[1, :] >= B[2])
        opti.subject_to(X[1, :n] - S[1, :] <= B[3])
    opti.subject_to(X[0, n] == (B[0] + B[1]) / 2)
    opti.subject_to(X[1, n] == (B[2] + B[3]) / 2)
    opti.minimize(J)
    opti.solver('ipopt', {'print_time': False}, {'print_level': 0, 'sb': 'yes', 'max_iter': 500,
                                                 'warm_start_init_point': 'yes'})
    return opti, (X, U, S, x0, V, D, B)


def bench_controller(n_solves: int = 50, n_opti_solves: int = 5, shift_s: float = 10.0,
                     horizon_s: float = 600.0) -> dict:
    # The paper's exact terminal condition in both formulations, so they solve the same problem.
    settings = ControllerSettings().replace(horizon_s=horizon_s, control_horizon_s=min(100.0, horizon_s),
                                            terminal='exact')
    params = ControlModelParams()
    n = settings.problem.n_steps
    shift = int(round(shift_s / settings.problem.step_s))
    route = route_profile(horizon_s + shift * (n_solves + 2), settings.problem.step_s, seed=1)
    bounds = state_bounds(settings, route.ambient_degc)

    solver = NlpSolver(settings, params)
    solver.prepare()
    x = np.array([60.0, 0.55])
    times, iters, fails = [], [], 0
    first = solver.solve_with_fallback(x, route.window(0, n))
    soft = 0
    for i in range(1, n_solves + 1):
        if first.success:
            x = first.x[shift]
        solver.shift_warm_start(shift)
        r = solver.solve_with_fallback(x, route.window(i * shift, n))   # what the controller calls
        times.append(r.solve_time_s)
        iters.append(r.iterations)
        fails += not r.success
        soft += 'soft state bounds' in r.solver
        first = r
    t = np.array(times) * 1e3

    opti, (X, U, S, x0p, Vp, Dp, Bp) = _opti_problem(settings, params, n, hard=solver.hard)
    x = np.array([60.0, 0.55])
    opti_times = []
    prev = None
    for i in range(n_opti_solves + 1):
        d = route.window(i * shift, n)
        opti.set_value(x0p, x)
        opti.set_value(Vp, d.v.T)
        opti.set_value(Dp, d.delta[None, :])
        opti.set_value(Bp, [bounds.x1_min, bounds.x1_max, bounds.x2_min, bounds.x2_max])
        if prev is not None:
            opti.set_initial(prev.value_variables())
            opti.set_initial(opti.lam_g, prev.value(opti.lam_g))
        else:
            opti.set_initial(U[0, :], 0.5)
            opti.set_initial(U[1, :], 0.3)
            opti.set_initial(U[2, :], 0.3)
            opti.set_initial(X[0, :], x[0])
            opti.set_initial(X[1, :], x[1])
        t0 = time.perf_counter()
        try:
            prev = opti.solve()
        except RuntimeError:
            prev = opti.debug
        if i > 0:   # the first is the cold start
            opti_times.append(time.perf_counter() - t0)
        x = np.array(prev.value(X[:, shift])).ravel()
    ot = np.array(opti_times) * 1e3
    return {
        'horizon_s': horizon_s, 'stages': n, 'shift_s': shift_s,
        'nlp_fatrop_median_ms': float(np.median(t)), 'nlp_fatrop_p99_ms': float(np.percentile(t, 99)),
        'nlp_fatrop_max_ms': float(t.max()), 'nlp_fatrop_median_iterations': float(np.median(iters)),
        'nlp_fatrop_failed_solves': int(fails), 'nlp_fatrop_solves': len(t),
        'nlp_state_constraints': settings.solver.state_constraints, 'nlp_fatrop_soft_state_solves': int(soft),
        'opti_ipopt_mx_median_ms': float(np.median(ot)), 'opti_ipopt_mx_solves': len(ot),
        'ratio_opti_over_nlp_median': float(np.median(ot) / np.median(t)),
        'targets': {'median_ms': 20.0, 'p99_ms': 100.0, 'ratio': 10.0},
    }


if __name__ == '__main__':
    import json
    print(json.dumps(bench_controller(), indent=2))


def bench_clairvoyant_bound(stages=(1000, 3000), route: str = 'sodertalje_norrkoping') -> dict:
    """
    The whole-route bound's NLP (aux_controller.clairvoyant) on the first stages of a bundled road.

    Construction (CasADi + fatrop structure detection) and solve wall times [s], iterations, peak RSS
    [MB]: construction grows faster than linearly in the stages, the solve linearly (doc/controller.md 9.1).
    """
    import pathlib
    import resource

    import numpy as np

    from aux_bringup.closed_loop import read_road
    from aux_controller.clairvoyant import bound_settings, WholeRouteSolver
    from aux_controller.factory import load_settings
    from aux_controller.model import ControlModelParams, DEFAULT_GENERATOR_MAX_POWER_W
    road = read_road(pathlib.Path(__file__).resolve().parents[1] / 'bags' / route)
    base = load_settings(None).replace(generator_max_power_w=DEFAULT_GENERATOR_MAX_POWER_W)
    out = {}
    for n in stages:
        s = bound_settings(base, 1.0, n)
        x0 = np.array([85.0 - road.external.ambient_degc, 0.55])
        t0 = time.perf_counter()
        solver = WholeRouteSolver(s, ControlModelParams(), n_steps=n, state_constraints='hard')
        solver.solve(x0, road.external.window(0, n))   # builds the fatrop instance on first use
        t1 = time.perf_counter()
        solver.reset()
        again = solver.solve(x0, road.external.window(0, n))
        out[f'bound_{n}_construct_s'] = t1 - t0 - again.solve_time_s   # SX graph + fatrop instance
        out[f'bound_{n}_solve_s'] = again.solve_time_s
        out[f'bound_{n}_iterations'] = again.iterations
        out[f'bound_{n}_success'] = float(again.success)
        out[f'bound_{n}_peak_rss_mb'] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3
    return out
