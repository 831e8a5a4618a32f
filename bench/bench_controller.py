"""
Benchmarks of the controller (wired into ``make bench`` by the lead). No timing in tests.

``bench_controller()``: warm-started solve time of the 600 s horizon on a 1 s grid (600 stages),
receding along a synthetic route (shift of ``shift_s`` between solves), with the structure-exploiting
``nlp`` solver (fatrop, SX, built once) called as the controller calls it (``solve_with_fallback``: the
hard-state problem first, the soft one if that fails; the count of soft solves is reported), and the
same problem written with CasADi Opti, IPOPT and MX functions (no expand; hard state bounds as well),
warm-started from its previous solution, measured in the same run. With ``graded=True`` (the script
run alone, ``python bench/bench_controller.py``) beside it (``graded_*`` figures) the same solves on the
default graded grid (``grid: graded``; 242 stages), from the 1 s grid's states; ``make bench`` measures
the default graded grid once, in ``bench_controller_grid`` (``graded_200s_10s_*``).
The other benchmarks here that are about the 1 s grid pin ``grid='uniform'``.
"""
from __future__ import annotations

import time

import casadi as ca
import numpy as np

from aux_common.signals import N_U, N_X
from aux_controller import instances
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
                     horizon_s: float = 600.0, barrier_init: float | None = None, graded: bool = False) -> dict:
    # The paper's exact terminal condition in both formulations, so they solve the same problem; Opti's is
    # written on the 1 s grid, so the fatrop NLP it is compared with is too (the default grid is graded).
    settings = ControllerSettings().replace(horizon_s=horizon_s, control_horizon_s=min(100.0, horizon_s),
                                            terminal='exact', grid='uniform')
    if barrier_init is not None:
        settings = settings.replace(barrier_init=barrier_init)
    params = ControlModelParams()
    n = settings.problem.n_steps
    shift = int(round(shift_s / settings.problem.step_s))
    route = route_profile(horizon_s + shift * (n_solves + 2), settings.problem.step_s, seed=1)
    bounds = state_bounds(settings, route.ambient_degc)

    solvers = {'': settings}
    if graded:
        solvers['graded_'] = settings.replace(grid=ControllerSettings().problem.grid)   # the default grid
    built, construct = {}, {}
    for label, s in solvers.items():
        instances.clear()   # a construction, not this process's cache (aux_controller.instances)
        t_build = time.perf_counter()
        built[label] = NlpSolver(s, params)
        built[label].prepare()
        construct[label] = time.perf_counter() - t_build   # the SX graph and the fatrop instances (hard + soft twin)
    solver = built['']
    rows = {label: [] for label in built}   # (wall [s], CPU [s], iterations, cost [s], success, soft, u0)
    x = x_next = np.array([60.0, 0.55])
    for label, b in built.items():   # the cold first solve, not counted
        r = b.solve_with_fallback(x, route.window(0, n))
        if not label and r.success:
            x_next = r.x[shift]
    for i in range(1, n_solves + 1):
        x = x_next   # where the 1 s grid's last plan is after shift_s (unchanged after a failed solve)
        for label, b in built.items():   # interleaved: both grids see the same load, from the 1 s grid's states
            b.shift_warm_start(shift)
            c0 = time.process_time()
            r = b.solve_with_fallback(x, route.window(i * shift, n))   # what the controller calls
            rows[label].append((r.solve_time_s, time.process_time() - c0, r.iterations, r.cost_s, r.success,
                                'soft state bounds' in r.solver, r.u[0].copy()))
            if not label and r.success:
                x_next = r.x[shift]
    times = [q[0] for q in rows['']]
    iters = [q[2] for q in rows['']]
    costs = [q[3] for q in rows['']]
    fails = sum(not q[4] for q in rows[''])
    soft = sum(q[5] for q in rows[''])
    construct_s = construct['']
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
    out = {
        'horizon_s': horizon_s, 'stages': n, 'shift_s': shift_s, 'nlp_construct_s': construct_s,
        'nlp_fatrop_median_ms': float(np.median(t)), 'nlp_fatrop_p99_ms': float(np.percentile(t, 99)),
        'nlp_fatrop_max_ms': float(t.max()), 'nlp_fatrop_median_iterations': float(np.median(iters)),
        'nlp_fatrop_p99_iterations': float(np.percentile(iters, 99)), 'nlp_fatrop_max_iterations': int(max(iters)),
        'nlp_fatrop_total_iterations': int(sum(iters)), 'nlp_barrier_init': settings.solver.barrier_init,
        'nlp_fatrop_total_cost_s': float(np.sum(costs)),   # the summed plan costs J (paper (2)), for comparisons
        'nlp_fatrop_failed_solves': int(fails), 'nlp_fatrop_solves': len(t),
        'nlp_state_constraints': settings.solver.state_constraints, 'nlp_fatrop_soft_state_solves': int(soft),
        'opti_ipopt_mx_median_ms': float(np.median(ot)), 'opti_ipopt_mx_solves': len(ot),
        'ratio_opti_over_nlp_median': float(np.median(ot) / np.median(t)),
        # issue 17's targets for the warm solve of the 600 s horizon
        'nlp_fatrop_median_ms_target': 5.0, 'nlp_fatrop_median_ms_met': bool(np.median(t) <= 5.0),
        'nlp_fatrop_p99_ms_target': 20.0, 'nlp_fatrop_p99_ms_met': bool(np.percentile(t, 99) <= 20.0),
        'ratio_opti_over_nlp_median_target': 100.0,
        'ratio_opti_over_nlp_median_met': bool(np.median(ot) / np.median(t) >= 100.0),
        'nlp_fatrop_cpu_median_ms': float(np.median([q[1] for q in rows['']]) * 1e3),
    }
    if graded:
        out.update(_graded_figures(rows, built['graded_'], construct['graded_']))
    return out


def _graded_figures(rows: dict, solver: NlpSolver, construct_s: float) -> dict:
    """The graded grid's figures of bench_controller beside the 1 s grid's (rows: label -> per-solve tuples)."""
    g, u = rows['graded_'], rows['']
    t = np.array([q[0] for q in g]) * 1e3
    cpu = np.array([q[1] for q in g]) * 1e3
    return {
        'graded_stages': solver.n_stages, 'graded_grid_fine_s': solver.settings.problem.grid_fine_s,
        'graded_grid_max_step_s': solver.settings.problem.grid_max_step_s, 'graded_nlp_construct_s': construct_s,
        'graded_nlp_fatrop_median_ms': float(np.median(t)), 'graded_nlp_fatrop_p99_ms': float(np.percentile(t, 99)),
        'graded_nlp_fatrop_max_ms': float(t.max()), 'graded_nlp_fatrop_cpu_median_ms': float(np.median(cpu)),
        'graded_nlp_fatrop_median_iterations': float(np.median([q[2] for q in g])),
        'graded_nlp_fatrop_p99_iterations': float(np.percentile([q[2] for q in g], 99)),
        'graded_nlp_fatrop_failed_solves': int(sum(not q[4] for q in g)),
        'graded_nlp_fatrop_soft_state_solves': int(sum(q[5] for q in g)),
        'graded_nlp_fatrop_total_cost_s': float(np.sum([q[3] for q in g])),
        'graded_cost_over_uniform': float(np.sum([q[3] for q in g]) / np.sum([q[3] for q in u])),
        'graded_cpu_speedup': float(np.median([q[1] for q in u]) / np.median([q[1] for q in g])),
        'graded_first_command_max_abs_diff': float(max(np.max(np.abs(a[6] - b[6])) for a, b in zip(g, u))),
    }


def _receding_solves(solver: NlpSolver, route, n_solves: int, shift: int, fallback: bool = True):
    """
    Warm solves receding along ``route``.

    Wall times [s], CPU times [s], iterations, results, and the CPU time [s] the hard fatrop instance
    spent in the NLP's functions (its t_proc_nlp_* statistics) per solve.
    """
    n = solver.n
    x = np.array([60.0, 0.55])
    solve = solver.solve_with_fallback if fallback else solver.solve
    r = solve(x, route.window(0, n))
    walls, cpus, iters, results, fn_cpus = [], [], [], [], []
    for i in range(1, n_solves + 1):
        if r.success:
            x = r.x[shift]
        solver.shift_warm_start(shift)
        c0 = time.process_time()
        r = solve(x, route.window(i * shift, n))
        cpus.append(time.process_time() - c0)
        walls.append(r.solve_time_s)
        iters.append(r.iterations)
        results.append(r)
        fn_cpus.append(_function_cpu_s(solver))
    return np.array(walls), np.array(cpus), np.array(iters), results, np.array(fn_cpus)


def _function_cpu_s(solver: NlpSolver) -> float:
    """CPU time [s] of the hard warm fatrop instance's last solve in the NLP's functions; nan without one."""
    try:
        stats = solver._solver('fatrop_warm').stats() if solver.hard else {}
    except RuntimeError:    # the warm instance has not solved yet: every solve of this size was a cold one
        return float('nan')
    return sum(v for k, v in stats.items() if k.startswith('t_proc_nlp'))


def bench_controller_compiled(n_solves: int = 30, shift_s: float = 10.0) -> dict:
    """
    Compiled stage functions (``compiled_functions``) against the SX NLP on the bench problem.

    Construction (NlpSolver + prepare: the hard instance and its soft twin) uncompiled, compiled with
    an empty cache (a fresh clone's first run: code generation and the C compiler included) and with
    the cache warm; then warm solves of both, interleaved so that both see the same machine load, with
    wall and CPU medians and the summed cost of both runs (the same problem: equal within solver
    tolerance). Timings beside the load average.
    """
    import os
    import tempfile

    from aux_controller import compiled
    settings = ControllerSettings().replace(terminal='exact', grid='uniform')   # the bench problem on the 1 s grid
    params = ControlModelParams()
    shift = int(round(shift_s / settings.problem.step_s))
    route = route_profile(settings.problem.horizon_s + shift * (n_solves + 2), settings.problem.step_s, seed=1)
    out = {'load_avg_1min_start': os.getloadavg()[0]}
    old = os.environ.get('AUX_ENERGY_CACHE')
    with tempfile.TemporaryDirectory(prefix='aux-energy-cache-') as tmp:
        os.environ['AUX_ENERGY_CACHE'] = tmp
        try:
            solvers = {}
            for label, flag in (('sx', False), ('compiled_cache_cold', True), ('compiled_cache_warm', True)):
                instances.clear()   # the compiled library's cache only, not the built instances'
                t0 = time.perf_counter()
                solver = NlpSolver(settings.replace(compiled_functions=flag), params)
                solver.prepare()
                out[f'construct_{label}_s'] = time.perf_counter() - t0
                solvers['compiled' if flag else 'sx'] = solver
            out['compiled_in_use'] = bool(solvers['compiled'].compiled)
            out['compile_s'] = compiled.STATS['compile_s']
        finally:
            if old is None:
                os.environ.pop('AUX_ENERGY_CACHE')
            else:
                os.environ['AUX_ENERGY_CACHE'] = old
    runs = {}
    for rep in range(2):   # sx, compiled, sx, compiled: the halves of each see similar load
        for label, solver in solvers.items():
            solver.reset()
            runs.setdefault(label, []).append(_receding_solves(solver, route, n_solves // 2, shift))
    for label in solvers:
        walls = np.concatenate([r[0] for r in runs[label]]) * 1e3
        cpus = np.concatenate([r[1] for r in runs[label]]) * 1e3
        iters = np.concatenate([r[2] for r in runs[label]])
        costs = [res.cost_s for r in runs[label] for res in r[3]]
        fn = np.concatenate([r[4] for r in runs[label]]) * 1e3
        out[f'{label}_function_cpu_median_ms'] = float(np.median(fn))   # the part in the NLP's functions
        out[f'{label}_median_ms'] = float(np.median(walls))
        out[f'{label}_p99_ms'] = float(np.percentile(walls, 99))
        out[f'{label}_cpu_median_ms'] = float(np.median(cpus))
        out[f'{label}_median_iterations'] = float(np.median(iters))
        out[f'{label}_cost_sum_s'] = float(np.sum(costs))
    out['compiled_over_sx_cpu_median'] = out['compiled_cpu_median_ms'] / out['sx_cpu_median_ms']
    out['load_avg_1min_end'] = os.getloadavg()[0]
    return out


def bench_controller_construction(horizon_s: float = 600.0, repeats: int = 2) -> dict:
    """
    Building the optimal controller's solver for a first and a second controller of one formulation.

    NlpSolver + prepare (the SX graph, the hard fatrop instance and its soft twin's) for a first controller,
    on an empty instance cache, against a second controller of the same formulation in the same process
    (aux_controller.instances: the instances reused, the graph built again); ``repeats`` pairs, medians,
    beside the load average.
    """
    import os
    settings = ControllerSettings().replace(horizon_s=horizon_s, control_horizon_s=min(100.0, horizon_s),
                                            grid='uniform')   # the 1 s grid (doc/controller.md 19)
    params = ControlModelParams()
    out = {'stages': settings.problem.n_steps, 'load_avg_1min_start': os.getloadavg()[0]}
    first, second = [], []
    for _ in range(repeats):
        with instances.enabled():   # on by default; on here also where AUX_SOLVER_CACHE=0
            instances.clear()
            built = instances.STATS['built']
            for times in (first, second):
                t0 = time.perf_counter()
                NlpSolver(settings, params).prepare()
                times.append(time.perf_counter() - t0)
            out['instances_per_controller'] = instances.STATS['built'] - built
    out['first_controller_s'] = float(np.median(first))
    out['second_controller_s'] = float(np.median(second))
    out['first_over_second'] = out['first_controller_s'] / out['second_controller_s']
    out['load_avg_1min_end'] = os.getloadavg()[0]
    return out


def _cold_running_pairs(solvers: dict, problems, shifts, warm=None) -> dict:
    """
    Warm solves of each solver of ``solvers`` (label -> NlpSolver) over ``problems`` ((x0, data) pairs), interleaved.

    Before problem i every solver shifts its own last solution by ``shifts[i]`` (the first solve starts from
    ``warm``, a stored warm start, or cold). Per label: wall and CPU [ms], iterations, and the CPU time in the
    NLP's functions per iteration of the hard instance (its t_proc_nlp_* statistics) [ms].
    """
    rows = {label: [] for label in solvers}
    for i, (x0, data) in enumerate(problems):
        for label, solver in solvers.items():
            if i == 0:
                solver.reset()
                if warm is not None:
                    solver._warm = {k: v.copy() for k, v in warm.items()}
            else:
                solver.shift_warm_start(int(shifts[i]))
            c0 = time.process_time()
            r = solver.solve_with_fallback(x0, data)
            cpu = time.process_time() - c0
            try:
                stats = solver._solver('fatrop_warm').stats()
            except RuntimeError:   # the hard instance not called (the solve went straight to the soft problem)
                stats = {}
            fn = sum(v for k, v in stats.items() if k.startswith('t_proc_nlp'))
            rows[label].append((r.solve_time_s * 1e3, cpu * 1e3, r.iterations,
                                fn * 1e3 / max(int(stats.get('iter_count', 0)), 1), r.success, r.cost_s))
    return rows


def _cold_running_figures(out: dict, prefix: str, rows: dict) -> None:
    for label, rs in rows.items():
        a = np.array(rs, dtype=float)
        out[f'{prefix}_{label}_median_ms'] = float(np.median(a[:, 0]))
        out[f'{prefix}_{label}_p99_ms'] = float(np.percentile(a[:, 0], 99))
        out[f'{prefix}_{label}_cpu_median_ms'] = float(np.median(a[:, 1]))
        out[f'{prefix}_{label}_median_iterations'] = float(np.median(a[:, 2]))
        out[f'{prefix}_{label}_mean_iterations'] = float(np.mean(a[:, 2]))
        out[f'{prefix}_{label}_cpu_per_iteration_median_ms'] = float(np.median(a[:, 1] / np.maximum(a[:, 2], 1)))
        out[f'{prefix}_{label}_function_cpu_per_iteration_median_ms'] = float(np.median(a[:, 3]))
        out[f'{prefix}_{label}_solved'] = f'{int(a[:, 4].sum())}/{len(a)}'
    out[f'{prefix}_on_over_off_cpu_median'] = out[f'{prefix}_on_cpu_median_ms'] / out[f'{prefix}_off_cpu_median_ms']


def bench_controller_cold_running(n_solves: int = 20, shift_s: float = 10.0) -> dict:
    """
    The cost of the cold-running term (``cold_running``): the same solves with the term off and on.

    Two sets of problems, each solved by a term-off and a term-on solver, interleaved (off, on per problem,
    so that both see the same load), each warm from its own shifted solution:

    - ``bench``: the bench problem (exact terminal condition, 85 degC start), ``n_solves`` warm solves receding
      by ``shift_s`` from the states of the term-off plans;
    - ``loop``: 12 consecutive solves of the in-process koblenz_trier optimal loop with the term on (oracle,
      truth plant, shipped settings), saved with their starts, predictions and shifts and the first one's warm
      start (``src/aux_controller/test/data/koblenz_trier_cold_running_solves.npz``), with the loop's settings.

    Per set and term: wall median and p99, CPU median, iterations, CPU per iteration and in the NLP's functions
    per iteration; beside the load average (doc/controller.md, section 18).
    """
    import os
    import pathlib

    from aux_common.signals import ExternalSeries
    from aux_controller.factory import apply_electrical, fitted_model, load_settings
    out = {'load_avg_1min_start': os.getloadavg()[0]}
    base = ControllerSettings().replace(terminal='exact', grid='uniform')   # both sets on the 1 s grid (section 18)
    params = ControlModelParams()
    shift = int(round(shift_s / base.problem.step_s))
    route = route_profile(base.problem.horizon_s + shift * (n_solves + 2), base.problem.step_s, seed=1)
    n = base.problem.n_steps
    solvers = {'off': NlpSolver(base, params), 'on': NlpSolver(base.replace(cold_running=True), params)}
    for solver in solvers.values():
        solver.prepare()
    # The bench problem: the term-off plans give the states (the first solve, cold, is not counted).
    off = solvers['off']
    x = np.array([60.0, 0.55])
    problems = []
    for i in range(n_solves + 1):
        problems.append((x, route.window(i * shift, n)))
        r = off.solve_with_fallback(x, problems[-1][1])
        off.shift_warm_start(shift)
        x = r.x[shift] if r.success else x
    rows = _cold_running_pairs(solvers, problems, [shift] * len(problems))
    _cold_running_figures(out, 'bench', {k: v[1:] for k, v in rows.items()})
    # The closed loop's solves.
    case = np.load(pathlib.Path(__file__).resolve().parents[1] / 'src' / 'aux_controller' / 'test' / 'data'
                   / 'koblenz_trier_cold_running_solves.npz')
    loop = load_settings().replace(grid='uniform')   # the stored warm start is the 1 s grid's
    loop, loop_params = apply_electrical(loop, fitted_model(), loop.problem.electrical)
    solvers = {'off': NlpSolver(loop.replace(cold_running=False), loop_params),
               'on': NlpSolver(loop.replace(cold_running=True), loop_params)}
    for solver in solvers.values():
        solver.prepare()
    problems = [(case['x0'][i], ExternalSeries(case['v'][i], case['delta'][i], float(case['ambient_degc'][i]),
                                               case['braking_w'][i], case['engine_speed_rad_per_s'][i]))
                for i in range(len(case['x0']))]
    warm = {'w': case['warm_w'], 'lam_g': case['warm_lam_g'], 'lam_x': case['warm_lam_x']}
    _cold_running_figures(out, 'loop', _cold_running_pairs(solvers, problems, case['shift'], warm))
    out['load_avg_1min_end'] = os.getloadavg()[0]
    return out


GRID_VARIANTS = (('uniform', {}), ('graded_10s', {'grid_fine_s': 100.0, 'grid_max_step_s': 10.0}),
                 ('graded_20s', {'grid_fine_s': 100.0, 'grid_max_step_s': 20.0}),
                 ('graded_50s', {'grid_fine_s': 100.0, 'grid_max_step_s': 50.0}),
                 ('graded_200s_10s', {'grid_fine_s': 200.0, 'grid_max_step_s': 10.0}))   # the default


def bench_controller_grid(n_solves: int = 20, shift_s: float = 10.0, variants=GRID_VARIANTS) -> dict:
    """
    The graded grid (``grid: graded``, growth 2) in four variants beside the 1 s grid.

    The variants: fine 100 s with longest stage 10, 20 and 50 s, and the default, fine 200 s with longest stage 10 s.

    The bench problem (exact terminal condition), solved as the controller solves it
    (``solve_with_fallback``, warm, shifted by ``shift_s``) from the same states: those the 1 s grid's
    plans reach, so every grid solves the same problems. Per grid: stages, construction (NlpSolver +
    prepare), solve wall median and p99, CPU median, iterations, the summed plan cost against the 1 s
    grid's and the first second's command off the 1 s grid's (largest over the solves). The solves of
    the grids interleaved, so all see the same load; timings beside the load average.
    """
    import os
    base = ControllerSettings().replace(terminal='exact', grid='uniform')
    params = ControlModelParams()
    shift = int(round(shift_s / base.problem.step_s))
    route = route_profile(base.problem.horizon_s + shift * (n_solves + 2), base.problem.step_s, seed=1)
    out = {'load_avg_1min_start': os.getloadavg()[0]}
    solvers = {}
    for label, changes in variants:
        settings = base.replace(grid='graded', **changes) if changes else base
        t0 = time.perf_counter()
        solver = NlpSolver(settings, params)
        solver.prepare()
        out[f'{label}_construct_s'] = time.perf_counter() - t0
        out[f'{label}_stages'] = solver.n_stages
        solvers[label] = solver
    n = base.problem.n_steps
    rows = {label: [] for label in solvers}
    x = x_next = np.array([60.0, 0.55])
    for i in range(n_solves + 1):
        data = route.window(i * shift, n)
        for label, solver in solvers.items():
            if i:
                solver.shift_warm_start(shift)
            c0 = time.process_time()
            r = solver.solve_with_fallback(x, data)
            rows[label].append((r.solve_time_s, time.process_time() - c0, r.iterations, r.cost_s, r.u[0].copy(),
                                r.success))
            if label == variants[0][0] and r.success:
                x_next = r.x[shift]   # the 1 s grid's plan: where every grid starts the next solve
        x = x_next
    out = _grid_figures(out, rows, variants[0][0])
    default = 'graded_200s_10s'   # the shipped grid: issue 17's targets for the warm solve of the 600 s horizon
    if f'{default}_median_ms' in out:
        out[f'{default}_median_ms_target'], out[f'{default}_p99_ms_target'] = 5.0, 20.0
        out[f'{default}_median_ms_met'] = out[f'{default}_median_ms'] <= 5.0
        out[f'{default}_p99_ms_met'] = out[f'{default}_p99_ms'] <= 20.0
    return out


def _grid_figures(out: dict, rows: dict, ref: str) -> dict:
    import os
    for label, rs in rows.items():
        rs = rs[1:]   # the first solve is cold
        walls = np.array([r[0] for r in rs]) * 1e3
        out[f'{label}_median_ms'] = float(np.median(walls))
        out[f'{label}_p99_ms'] = float(np.percentile(walls, 99))
        out[f'{label}_cpu_median_ms'] = float(np.median([r[1] for r in rs]) * 1e3)
        out[f'{label}_median_iterations'] = float(np.median([r[2] for r in rs]))
        out[f'{label}_solved'] = f'{sum(r[5] for r in rs)}/{len(rs)}'
        out[f'{label}_cost_sum_s'] = float(np.sum([r[3] for r in rs]))
        out[f'{label}_first_command_max_abs_diff'] = float(max(np.max(np.abs(r[4] - q[4]))
                                                               for r, q in zip(rs, rows[ref][1:])))
    for label in rows:
        out[f'{label}_cost_over_uniform'] = out[f'{label}_cost_sum_s'] / out[f'{ref}_cost_sum_s']
        out[f'{label}_cpu_speedup'] = out[f'{ref}_cpu_median_ms'] / out[f'{label}_cpu_median_ms']
    out['load_avg_1min_end'] = os.getloadavg()[0]
    return out


SCALING_STAGES = (60, 150, 600, 1500, 6000)


def bench_controller_scaling(stages=SCALING_STAGES, shift_s: float = 10.0) -> dict:
    """
    Solve time against stages: horizons of 60, 150, 600, 1500 and 6000 s on the 1 s grid.

    The hard-state NLP of the bench problem (exact terminal condition), one fatrop instance per size:
    its construction (SX graph + fatrop structure detection) and its warm solves receding along the
    synthetic route (fewer for the long horizons), median wall and CPU time, iterations, time per
    stage and iteration; the slopes of log(median CPU time per solve and per iteration) against
    log(stages) over the sizes whose solves all converged, and of log(construction) over all (1:
    linear). Timings beside the load average.
    """
    import os
    out = {'load_avg_1min_start': os.getloadavg()[0]}
    params = ControlModelParams()
    cpu_medians, builds, per_iteration, solved = [], [], [], []
    for n in stages:
        settings = ControllerSettings().replace(horizon_s=float(n), control_horizon_s=min(100.0, float(n)),
                                                terminal='exact', grid='uniform')
        shift = int(round(shift_s / settings.problem.step_s))
        n_solves = 10 if n <= 600 else (5 if n <= 1500 else 3)
        route = route_profile(float(n) + shift * (n_solves + 2), settings.problem.step_s, seed=1)
        instances.clear()   # a construction, not a reuse of another benchmark's instance
        t0 = time.perf_counter()
        solver = NlpSolver(settings, params, state_constraints='hard')
        solver._solver('fatrop_warm')
        build = time.perf_counter() - t0
        walls, cpus, iters, results, fn_cpus = _receding_solves(solver, route, n_solves, shift, fallback=False)
        ok = [r.success for r in results]
        out[f'stages_{n}_construct_s'] = build
        out[f'stages_{n}_median_ms'] = float(np.median(walls) * 1e3)
        out[f'stages_{n}_cpu_median_ms'] = float(np.median(cpus) * 1e3)
        out[f'stages_{n}_function_cpu_median_ms'] = float(np.median(fn_cpus) * 1e3)
        out[f'stages_{n}_median_iterations'] = float(np.median(iters))
        out[f'stages_{n}_us_per_stage_iteration'] = float(np.median(cpus / np.maximum(iters, 1)) / n * 1e6)
        out[f'stages_{n}_solved'] = f'{sum(ok)}/{len(ok)}'
        failed = sorted({r.status for r in results if not r.success})
        if failed:
            out[f'stages_{n}_failed_status'] = ', '.join(failed)[:120]
        cpu_medians.append(np.median(cpus))
        per_iteration.append(np.median(cpus / np.maximum(iters, 1)))
        solved.append(all(ok))
        builds.append(build)
        del solver
    # The slopes over the sizes whose solves all converged (a failed solve runs to its limit).
    ok = np.array(solved, dtype=bool)
    logn = np.log(np.asarray(stages, dtype=float))
    if ok.sum() >= 2:
        out['slope_log_solve_vs_log_stages'] = float(np.polyfit(logn[ok], np.log(np.array(cpu_medians)[ok]), 1)[0])
        out['slope_log_iteration_vs_log_stages'] = float(np.polyfit(logn[ok], np.log(np.array(per_iteration)[ok]),
                                                                    1)[0])
        out['slope_stages_fitted'] = ' '.join(str(n) for n, good in zip(stages, ok) if good)
    if len(stages) >= 2:
        out['slope_log_construct_vs_log_stages'] = float(np.polyfit(logn, np.log(builds), 1)[0])
    out['load_avg_1min_end'] = os.getloadavg()[0]
    return out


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


if __name__ == '__main__':
    import argparse
    import json
    ap = argparse.ArgumentParser(description='The warm-solve benchmark (bench_controller) alone; JSON on stdout.')
    ap.add_argument('--solves', type=int, default=50, help='warm solves (default 50)')
    ap.add_argument('--barrier-init', type=float, default=None,
                    help="fatrop's initial barrier parameter for the hard problem (default: the settings default)")
    ap.add_argument('--uniform-only', action='store_true',
                    help='the 1 s grid alone (default: the default graded grid beside it, graded_* figures)')
    cli = ap.parse_args()
    if cli.solves < 1:
        ap.error(f'--solves must be at least 1, got {cli.solves}')
    try:
        figures = bench_controller(n_solves=cli.solves, barrier_init=cli.barrier_init, graded=not cli.uniform_only)
    except ValueError as exc:
        ap.error(str(exc))
    print(json.dumps(figures, indent=2))
