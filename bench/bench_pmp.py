"""
The paper's method (``pmp``) against ``nlp`` on the same states, warm solves (doc/controller.md, section 10).

``bench_pmp()``: the bench problem of ``bench_controller`` (600 s horizon, exact terminal condition,
``route_profile(seed=1)``, receding by ``shift_s`` along pmp's own plans); each state is solved warm by
pmp, then by nlp on the same 1 s grid (600 stages) and by nlp on the default graded grid, interleaved
so that all three see the same load; medians of wall and CPU time and the ratios.
``bench_pmp_closed_loop()`` (not in ``make bench``: it runs a closed loop first): the same on the pmp
solves of the closed loop of section 10, recorded and replayed warm with the loop's shifts.
``python bench/bench_pmp.py [--closed-loop] [--profile]``: the figures, or a cProfile of pmp's solves.
"""
from __future__ import annotations

import argparse
import cProfile
import pathlib
import pstats
import time
from unittest import mock

import numpy as np

from aux_controller.nlp import NlpSolver
from aux_controller.pmp import PmpSolver
from aux_controller.scenarios import route_profile
from aux_controller.settings import ControllerSettings

BAGS = pathlib.Path(__file__).resolve().parents[1] / 'bags'
X0 = np.array([60.0, 0.55])   # (coolant - ambient [K], SOC) of the bench problem's first solve


def pmp_bench_problem(horizon_s: float = 600.0, n_solves: int = 12, shift_s: float = 10.0):
    """bench_controller's problem: pmp's settings, its states [(shift, x0, data)] and the first (cold) one's."""
    settings = ControllerSettings().replace(horizon_s=horizon_s, control_horizon_s=min(100.0, horizon_s),
                                            terminal='exact', grid='uniform', solver='pmp')
    shift = int(round(shift_s / settings.problem.step_s))
    n = settings.problem.n_steps
    route = route_profile(horizon_s + shift * (n_solves + 2), settings.problem.step_s, seed=1)
    return settings, shift, n, route


def closed_loop_states(start_s: int = 4200, end_s: int = 4800, route: str = 'sodertalje_norrkoping'):
    """
    The pmp solves of the closed loop of doc/controller.md section 10, for replaying.

    run_closed_loop on the bundled bag sliced to its samples [start_s, end_s) (1 s apart), solver pmp,
    shipped settings, truth plant, time budget 120 s. Returns (settings, params, [(shift, x0, data)],
    summary): the controller's settings and model constants (its variant, fitted to the truth plant).
    """
    from aux_bringup.closed_loop import read_road, run_closed_loop
    from aux_controller import pmp
    from aux_controller.factory import load_settings
    calls, shift, built = [], [0], {}

    class Recording(PmpSolver):

        def shift_warm_start(self, n_shift):
            shift[0] = n_shift
            super().shift_warm_start(n_shift)

        def solve(self, x0, data):
            built.update(settings=self.settings, params=self.params)
            calls.append((shift[0], np.array(x0, dtype=float), data))
            shift[0] = 0
            return super().solve(x0, data)
        solve_with_fallback = solve

    settings = load_settings(None).replace(solver='pmp', time_budget_s=120.0)
    with mock.patch.object(pmp, 'PmpSolver', Recording):   # the controller builds aux_controller.pmp's PmpSolver
        out = run_closed_loop(read_road(BAGS / route).slice(start_s, end_s), 'optimal', settings, plant='truth')
    return built['settings'], built['params'], calls, out['summary']


def _timed(solve, x0, data):
    c0 = time.process_time()
    r = solve(x0, data)
    return r, r.solve_time_s, time.process_time() - c0


def _figures(rows: dict) -> dict:
    """Medians and ratios from rows: label -> [(result, wall [s], CPU [s])]."""
    out = {}
    for label, rs in rows.items():
        out[f'{label}_median_ms'] = float(np.median([q[1] for q in rs]) * 1e3)
        out[f'{label}_cpu_median_ms'] = float(np.median([q[2] for q in rs]) * 1e3)
        out[f'{label}_failed_solves'] = int(sum(not q[0].success for q in rs))
        out[f'{label}_total_cost_s'] = float(sum(q[0].cost_s for q in rs))
    for label in rows:
        if label != 'pmp':
            out[f'ratio_pmp_over_{label}_median'] = out['pmp_median_ms'] / out[f'{label}_median_ms']
            out[f'ratio_pmp_over_{label}_cpu_median'] = out['pmp_cpu_median_ms'] / out[f'{label}_cpu_median_ms']
    return out


def _nlps(settings: ControllerSettings, params) -> dict:
    nlp = settings.replace(solver='nlp')
    solvers = {'nlp_uniform': NlpSolver(nlp.replace(grid='uniform'), params),
               'nlp_graded': NlpSolver(nlp.replace(grid='graded'), params)}
    for solver in solvers.values():
        solver.prepare()
    return solvers


def _interleaved(pmp: PmpSolver, nlps: dict, states, follow=None) -> dict:
    """Each state by pmp, then by each nlp (warm from its own last solve); follow(result) gives the next state."""
    rows = {'pmp': [], **{label: [] for label in nlps}}
    for shift, x0, data in states:
        if follow is not None and rows['pmp']:
            x0 = follow(rows['pmp'][-1][0], x0)
        for label, solver in (('pmp', pmp), *nlps.items()):
            solver.shift_warm_start(shift)
            solve = solver.solve if label == 'pmp' else solver.solve_with_fallback
            rows[label].append(_timed(solve, x0, data))
    return rows


def bench_pmp(n_solves: int = 12, shift_s: float = 10.0, horizon_s: float = 600.0) -> dict:
    """The paper's method against nlp (1 s grid and graded) on the bench problem, along pmp's plans."""
    settings, shift, n, route = pmp_bench_problem(horizon_s, n_solves, shift_s)
    pmp, nlps = PmpSolver(settings), _nlps(settings, None)
    first = pmp.solve(X0, route.window(0, n))   # the cold first solves, not counted
    for solver in nlps.values():
        solver.solve_with_fallback(X0, route.window(0, n))
    x0 = first.x[shift] if first.success else X0
    states = [(shift, None, route.window(i * shift, n)) for i in range(1, n_solves + 1)]
    rows = _interleaved(pmp, nlps, [(shift, x0, states[0][2])] + states[1:],
                        follow=lambda r, x: r.x[shift] if r.success else x)
    out = {'stages': pmp.n, 'nlp_graded_stages': nlps['nlp_graded'].n_stages, 'solves': len(rows['pmp']),
           **_figures(rows), 'ratio_pmp_over_nlp_uniform_median_target': 5.0}
    out['ratio_pmp_over_nlp_uniform_median_met'] = out['ratio_pmp_over_nlp_uniform_median'] <= 5.0
    return out


def closed_loop_figures() -> dict:
    """The closed loop's pmp solves replayed on pmp, nlp on the 1 s grid and nlp on the default graded grid."""
    settings, params, calls, summary = closed_loop_states()
    pmp, nlps = PmpSolver(settings, params), _nlps(settings, params)
    rows = _interleaved(pmp, nlps, calls)
    return {'solves': len(calls), 'loop_energy_headline_kwh': summary['energy_headline_kwh'],
            'loop_energy_from_engine_kwh': summary['energy_from_engine_kwh'],
            'loop_solve_median_ms': summary['solve_time_ms']['median'],
            'pmp_arc_steps': [q[0].extra['arc_steps'] for q in rows['pmp']], **_figures(rows)}


def profile_pmp(closed_loop: bool = False, n_solves: int = 12, top: int = 25) -> None:
    """Profile pmp's warm solves of the bench problem (or of the closed loop, replayed): counts and times."""
    if closed_loop:
        settings, params, calls, _ = closed_loop_states()
    else:
        settings, shift, n, route = pmp_bench_problem(n_solves=n_solves)
        params = None
    t0 = time.perf_counter()
    pmp = PmpSolver(settings, params)
    print(f'construction (the cooling NLP and its fatrop instance): {time.perf_counter() - t0:.2f} s')
    if not closed_loop:
        first = pmp.solve(X0, route.window(0, n))
    prof = cProfile.Profile()
    prof.enable()
    results = []
    if closed_loop:
        for shift_k, x0, data in calls:
            pmp.shift_warm_start(shift_k)
            results.append(pmp.solve(x0, data))
    else:
        r = first
        x = X0
        for i in range(1, n_solves + 1):
            x = r.x[shift] if r.success else x
            pmp.shift_warm_start(shift)
            r = pmp.solve(x, route.window(i * shift, n))
            results.append(r)
    prof.disable()
    t = np.array([r.solve_time_s for r in results])
    print(f'{len(results)} warm solves under the profiler: median {np.median(t) * 1e3:.0f} ms')
    print('statuses:', sorted({r.status for r in results}))
    print('outer iterations (a history lengths):', [len(r.extra['a_history']) for r in results])
    print('arc steps:', [r.extra['arc_steps'] for r in results])
    pstats.Stats(prof).sort_stats('cumulative').print_stats(top)
    pstats.Stats(prof).sort_stats('tottime').print_stats(top)


if __name__ == '__main__':
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--profile', action='store_true', help='cProfile of the pmp solves instead of the figures')
    parser.add_argument('--closed-loop', action='store_true',
                        help='the closed loop of doc/controller.md section 10 (its solves replayed)')
    args = parser.parse_args()
    if args.profile:
        profile_pmp(args.closed_loop)
    else:
        figures = closed_loop_figures() if args.closed_loop else bench_pmp()
        for key, value in figures.items():
            print(f'{key}: {value}')
