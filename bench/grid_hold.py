"""
Why the graded grid lets the coolant go low: the 1 s grid with some inputs held over the graded grid's stages.

A diagnostic for doc/controller.md 17. ``--hold u3`` (or ``u1,u2``, ``u1,u2,u3``) holds those inputs of the 1 s
grid constant over each stage of the graded grid (move blocking: in the NLP every held input of a stage's later
steps is replaced by its first step's, the states and bounds stay on the 1 s grid). The NLP is then no longer of
fatrop's stage structure: ``--backend ipopt`` for all variants of a comparison. Runs the closed loop on the bag
(truth plant, oracle, time budget 60 s as bench/grid_routes.py) and prints one JSON line, or with ``--solve-at T
--state-from RUN.npz`` one solve from that run's state at T s (the plan's coolant ahead).

    nice -n 10 python bench/grid_hold.py --bag bags/koblenz_trier --grid uniform --backend ipopt --hold u3
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

import casadi as ca
import numpy as np

from aux_controller import nlp, receding_horizon
from aux_controller.settings import ControllerSettings, default_config_path

_BASE = nlp.NlpSolver
# The inputs held and the blocks (grid steps) they are held over; cap: (x1 [K above ambient], grid step), an upper
# bound on the planned coolant there (--cap-degc).
HOLD: dict = {'inputs': (), 'blocks': None, 'cap': None}


class HeldInputsSolver(_BASE):
    """NlpSolver with HOLD['inputs'] held over HOLD['blocks'] (on a uniform grid of as many steps)."""

    def _build(self):
        super()._build()
        blocks, held = HOLD['blocks'], HOLD['inputs']
        self._held = None
        if not held or not self.grid.uniform or blocks is None or int(np.sum(blocks)) != self.n:
            return
        starts = np.repeat(np.concatenate([[0], np.cumsum(blocks)[:-1]]), blocks)   # block start per step
        later = np.flatnonzero(starts != np.arange(self.n))
        old = [self._w[int(self._iw[k, i])] for k in later for i in held]
        new = [self._w[int(self._iw[starts[k], i])] for k in later for i in held]
        f, g = ca.substitute([self._nlp['f'], self._nlp['g']], [ca.vertcat(*old)], [ca.vertcat(*new)])
        self._nlp = {'x': self._w, 'p': self._P, 'f': f, 'g': g}
        jp = ca.substitute([self._paper_cost(self._w, self._P)], [ca.vertcat(*old)], [ca.vertcat(*new)])[0]
        self._paper_cost = ca.Function('J', [self._w, self._P], [jp])
        self._held = (starts, list(held))

    def _bounds(self, *args, **kwargs):
        lbx, ubx, lbg, ubg = super()._bounds(*args, **kwargs)
        if HOLD['cap'] is not None:
            x1, step = HOLD['cap']
            ubx[self._ix[int(np.searchsorted(self.grid.nodes, step)), 0]] = x1 / self._xs[0]
        return lbx, ubx, lbg, ubg

    def unpack_stages(self, w):
        x, u = super().unpack_stages(w)
        if getattr(self, '_held', None) is not None:
            starts, held = self._held
            u = u.copy()
            u[:, held] = u[starts][:, held]
        return x, u

    def _formulation(self) -> str:
        return super()._formulation() + f'|held {HOLD["inputs"]} over {HOLD["blocks"]}'


def settings_for(grid: str, backend: str, changes: dict | None = None) -> ControllerSettings:
    return ControllerSettings.from_yaml(default_config_path()).replace(grid=grid, nlp_backend=backend,
                                                                       time_budget_s=60.0, **(changes or {}))


def _value(text: str):
    if text.lower() in ('true', 'false'):
        return text.lower() == 'true'
    try:
        return float(text)
    except ValueError:
        return text


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--bag', required=True)
    parser.add_argument('--grid', default='uniform', choices=['uniform', 'graded'])
    parser.add_argument('--backend', default='fatrop', choices=['fatrop', 'ipopt'])
    parser.add_argument('--hold', default='', help='inputs held over the graded stages: u1,u2,u3 or a part')
    parser.add_argument('--series', help='write the run series (npz) here')
    parser.add_argument('--solve-at', type=float, help='one solve at this time [s] instead of a closed loop')
    parser.add_argument('--state-from', help='with --solve-at: the run series (npz) whose state to start from')
    parser.add_argument('--average-data', action='store_true',
                        help='with --solve-at: the external variables as their means over the graded stages')
    parser.add_argument('--cap-degc', type=float,
                        help='with --solve-at: the planned coolant at most this at --cap-at-s (the price of cooling)')
    parser.add_argument('--cap-at-s', type=float, default=100.0, help='(default 100 s ahead)')
    parser.add_argument('--coarse-s', type=float,
                        help='with --solve-at: 1 s stages over grid_fine_s, then stages of this length')
    parser.add_argument('--no-backoff', action='store_true',
                        help="with --solve-at: the graded grid's coolant back-off off (StageGrid.excursion 0)")
    parser.add_argument('--set', nargs='*', default=[], metavar='NAME=VALUE', help='other settings by flat name')
    args = parser.parse_args(argv)
    names = [h for h in args.hold.split(',') if h]
    if any(h not in ('u1', 'u2', 'u3') for h in names):
        print(f'grid_hold: --hold {args.hold!r}: inputs are u1, u2, u3', file=sys.stderr)
        return 2
    if names and (args.grid != 'uniform' or args.backend != 'ipopt'):
        print('grid_hold: --hold needs --grid uniform --backend ipopt', file=sys.stderr)
        return 2
    changes = {name: _value(value) for name, _, value in (item.partition('=') for item in args.set)}
    settings = settings_for(args.grid, args.backend, changes)
    HOLD['inputs'] = tuple(int(h[1]) - 1 for h in names)
    HOLD['blocks'] = np.array(settings.replace(grid='graded').problem.stage_steps)
    nlp.NlpSolver = receding_horizon.NlpSolver = HeldInputsSolver
    from aux_bringup.closed_loop import read_road, run_closed_loop
    road = read_road(args.bag, settings.problem.step_s)
    if args.solve_at is not None:
        return solve_once(road, settings, args)
    load0 = os.getloadavg()[0]
    c0 = time.process_time()
    out = run_closed_loop(road, 'optimal', settings, plant='truth')
    s = out['summary']
    series = out['series']
    if args.series:
        np.savez(args.series, **series)
    solved = [st for st in out['statuses'] if st['solved']]
    times = np.array([st['solve_time_s'] for st in solved]) * 1e3
    iters = np.array([st['iterations'] for st in solved])
    side, el = s.get('coolant_side', {}), s.get('electrical', {})
    print(json.dumps({'bag': os.path.basename(args.bag.rstrip('/')), 'grid': args.grid, 'backend': args.backend,
                      'hold': names, 'set': changes, 'energy_kwh': s['energy_from_engine_kwh'],
                      'energy_soc_corrected_kwh': s['energy_from_engine_soc_corrected_kwh'],
                      'outside_s': s['constraint_violation_s'],
                      'coolant_min_degc': float(np.min(series['coolant_temp_degc'])),
                      'outside_by_side_s': {k: v for k, v in s['time_outside_s'].items() if v > 0},
                      'coolant_side': side, 'generator_power_w': el.get('generator_power_w'),
                      'generator_at_rating_s': el.get('generator_at_rating_s'),
                      'buffer_power_w': el.get('buffer_power_w'),
                      'buffer_at_power_limit_s': el.get('buffer_at_power_limit_s'),
                      'unserved_energy_kwh': el.get('unserved_energy_kwh'),
                      'cold_running': s.get('cold_running'),
                      'fallback_s': float(np.sum(series['fallback'])), 'solves': len(solved),
                      'solve_median_ms': float(np.median(times)), 'solve_p99_ms': float(np.percentile(times, 99)),
                      'iterations_median': float(np.median(iters)), 'iterations_p99': float(np.percentile(iters, 99)),
                      'run_cpu_s': time.process_time() - c0, 'load_start': load0, 'load_end': os.getloadavg()[0]}))
    return 0


def solve_once(road, settings, args) -> int:
    from aux_controller.factory import apply_electrical, fitted_model
    from aux_controller.problem import pump_floor
    z = np.load(args.state_from)
    k = int(round(args.solve_at / settings.problem.step_s))
    s, params = apply_electrical(settings, fitted_model())
    steps = None
    if args.coarse_s:
        fine = int(round(s.problem.grid_fine_s / s.problem.step_s))
        coarse = int(round(args.coarse_s / s.problem.step_s))
        rest = s.problem.n_steps - fine
        steps = [1] * fine + [coarse] * (rest // coarse) + ([rest % coarse] if rest % coarse else [])
    solver = nlp.NlpSolver(s, params, stage_steps=steps)
    data = road.external.window(k, s.problem.n_steps, pad_delta=1.0)
    if args.average_data:
        from aux_common.signals import ExternalSeries
        from aux_controller.discretisation import StageGrid
        grid = StageGrid(HOLD['blocks'], s.problem.step_s)
        m = grid.average(data)
        data = ExternalSeries(*(None if a is None else np.repeat(a, grid.steps, axis=0)
                                for a in (m.v, m.delta)), data.ambient_degc,
                              *(None if a is None else np.repeat(a, grid.steps, axis=0)
                                for a in (m.braking_w, m.engine_speed_rad_per_s)))
    x0 = np.array([z['coolant_temp_degc'][k] - data.ambient_degc, z['soc'][k]])
    if args.no_backoff:
        from aux_controller.discretisation import StageGrid
        StageGrid.excursion = lambda self, values: (np.zeros(self.n_stages), np.zeros(self.n_stages))
    if args.cap_degc is not None:
        HOLD['cap'] = (args.cap_degc - data.ambient_degc, int(round(args.cap_at_s / s.problem.step_s)))
    c0 = time.process_time()
    r = solver.solve_with_fallback(x0, data)
    coolant = r.x[:, 0] + data.ambient_degc
    floor = pump_floor(s, data.v[:s.problem.n_steps, 0])
    ahead = {str(t): round(float(coolant[t]), 2) for t in (0, 30, 60, 90, 100, 150, 200, 250, 300)}
    print(json.dumps({'grid': args.grid, 'backend': args.backend, 'hold': args.hold, 'average_data': args.average_data,
                      'cap_degc': args.cap_degc, 'coarse_s': args.coarse_s,
                      'no_backoff': args.no_backoff, 'set': vars(args)['set'], 'at_s': args.solve_at,
                      'solver': r.solver, 'success': r.success, 'cost_s': r.cost_s,
                      'objective': r.objective, 'cpu_s': time.process_time() - c0, 'coolant_ahead_degc': ahead,
                      'coolant_min_degc': float(coolant.min()), 'u1_first100': float(r.u[:100, 0].mean()),
                      'u2_first100': float(r.u[:100, 1].mean()), 'u3_first100': float(r.u[:100, 2].mean()),
                      'u1_below_pump_floor_share': float(np.mean(r.u[:, 0] < floor - 1e-3))}))
    return 0


if __name__ == '__main__':
    sys.exit(main())
