"""
CasADi's SQP method with the HPIPM QP solver against fatrop, on the closed loop's saved solves (doc/controller.md 16).

The four first of the 12 consecutive koblenz_trier solves in
``src/aux_controller/test/data/koblenz_trier_cold_running_solves.npz`` (1 s grid, the loop's settings), each
from the previous solve's shifted plan with its multipliers: fatrop as the controller solves them, then
``sqpmethod`` (exact Hessian, ``hpipm`` QPs, structure detected) from the same start. Prints iterations, wall
time, the QPs' share and the objectives.

    python bench/sqp_hpipm.py [--tol 1e-4] [--qpsol hpipm] [--solves 4]
"""
from __future__ import annotations

import argparse
import pathlib
import sys
import time


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--tol', type=float, default=1e-4, help="sqpmethod's tol_pr and tol_du")
    parser.add_argument('--qpsol', default='hpipm')
    parser.add_argument('--solves', type=int, default=4)
    args = parser.parse_args(argv)
    import casadi as ca
    import numpy as np
    from aux_common.signals import ExternalSeries
    from aux_controller.factory import apply_electrical, fitted_model, load_settings
    from aux_controller.nlp import NlpSolver
    case = np.load(pathlib.Path(__file__).resolve().parents[1] / 'src' / 'aux_controller' / 'test' / 'data'
                   / 'koblenz_trier_cold_running_solves.npz')
    loop = load_settings().replace(grid='uniform')   # the stored warm start is the 1 s grid's
    loop, params = apply_electrical(loop, fitted_model(), loop.problem.electrical)
    solver = NlpSolver(loop, params)
    solver.prepare()
    opts = {'expand': True, 'qpsol': args.qpsol, 'print_time': False, 'print_header': False,
            'print_iteration': False, 'print_status': False, 'max_iter': 50, 'tol_pr': args.tol, 'tol_du': args.tol,
            'hessian_approximation': 'exact', 'convexify_strategy': 'regularize', 'error_on_fail': False,
            'qpsol_options': {'error_on_fail': False, 'print_time': False}}
    t0 = time.perf_counter()
    sqp = ca.nlpsol('sqp', 'sqpmethod', solver._nlp, opts)
    print(f'sqpmethod + {args.qpsol}, tol {args.tol:g}: built in {time.perf_counter() - t0:.1f} s')
    solver._solvers['sqp'] = sqp   # beside the fatrop instances, for solve(backend='sqp')
    own = solver._solver
    solver._solver = lambda backend: sqp if backend == 'sqp' else own(backend)
    solver._warm = {'w': case['warm_w'], 'lam_g': case['warm_lam_g'], 'lam_x': case['warm_lam_x']}
    for i in range(min(args.solves, len(case['x0']))):
        data = ExternalSeries(case['v'][i], case['delta'][i], float(case['ambient_degc'][i]), case['braking_w'][i],
                              case['engine_speed_rad_per_s'][i])
        if i:
            solver.shift_warm_start(int(case['shift'][i]))
        start = {k: v.copy() for k, v in solver._warm.items()}
        r = solver.solve(case['x0'][i], data)
        after = {k: v.copy() for k, v in solver._warm.items()}
        solver._warm = start
        q = solver.solve(case['x0'][i], data, backend='sqp')
        qp_s = sqp.stats()['t_proc_QP']
        print(f'solve {i}: fatrop {r.iterations} iterations {r.solve_time_s * 1e3:.0f} ms, objective {r.objective:.6f}'
              f' | sqp {q.status} {q.iterations} iterations {q.solve_time_s * 1e3:.0f} ms (QPs {qp_s * 1e3:.0f} ms),'
              f' objective {q.objective:.6f}; first 100 s of the inputs differ by at most '
              f'{np.max(np.abs(q.u[:100] - r.u[:100])):.1e}')
        solver._warm = after   # the next solve starts from fatrop's plan, as in the loop
    with open('/proc/loadavg') as f:
        print(f'load average {f.read().split()[0]}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
