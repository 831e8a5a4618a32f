"""
The closed loop on disturbed drives: the map predictor's variants against the oracle (doc/predictor.md, section 8).

    python bench/bench_disturbed_loop.py --bag B --variant map_no_trust [--json F] [--time-budget-s S] [--progress]
        [--no-estimate-mass] [--series F.npz]
    python bench/bench_disturbed_loop.py --table F.json [F.json ...]

Variants: ``oracle`` (the recorded future), ``map`` (traffic factor and trusted horizon, the
defaults), ``map_no_trust`` (traffic factor, every forecast trusted all the way), ``map_no_traffic``
(neither: the map forecast as before issue #18). Every map variant forecasts at the online mass
estimate once it is trusted (``run_closed_loop(estimate_mass=True)``, as the predictor node);
``--no-estimate-mass``: at the assumed vehicle's mass (the variant is then labelled ``<variant> (assumed
mass)``). The optimal controller with its default settings on
the truth plant, as ``run_route --controller optimal``; ``--time-budget-s`` replaces the 1 s budget
per solve (on a loaded machine a late solve hands the step to the fallback, so the run would measure
the load, not the prediction).

One run prints one Markdown row (energy, the SOC-corrected energy, fuel, the time outside the limits,
the fallback time, the coolant and SOC ranges, the final SOC) and, on stderr, the solver's statistics:
the solves, every attempt of the fallback chain by solver with its iterations and wall time, the
forecasts' wall time and their trusted horizons (how many were cut short of the whole horizon).
``--json`` keeps the summary with these statistics and the operating points
(coolant rise across the engine, least flow, generator power against its rating, buffer power).
``--series`` keeps the run's series in an .npz file: the loop's columns (``u1`` the pump speed as run, ``u2`` the fan,
...), the plant's outputs (prefix ``out_``), the drive (prefix ``road_``: distance, speed, engine heat, ...), the
driver of each step (``mode``), whether a solve ran at it (``solved``), and the plan's command before the coolant
guard and the guarded one (``plan_u``, ``guarded_u``).
``--table`` prints the comparison table of section 8 from such files: each map variant against the
oracle run of the same bag.
"""
from __future__ import annotations

import argparse
import collections
import json
import os
import sys
import time

VARIANTS = ('oracle', 'map', 'map_no_trust', 'map_no_traffic')


class SolveLog:
    """Every NLP attempt and every forecast of a run, by wrapping the solver's and the forecaster's calls."""

    def __init__(self):
        self.attempts = []     # (solver, instance, success, iterations, wall s, status)
        self.solves = []       # (solver of the result, success, iterations, wall s of all attempts, n attempts)
        self.forecast_s = []
        self.trusted_s = []    # each forecast's trusted horizon (inf: all of it)

    def install(self):
        from aux_controller import nlp
        from aux_predictor.forecast import MapForecaster
        log = self
        solve, chain, forecast = nlp.NlpSolver.solve, nlp.NlpSolver.solve_with_fallback, MapForecaster.forecast

        def logged_solve(self, x0, data, backend=None, guess=None):
            r = solve(self, x0, data, backend=backend, guess=guess)
            warm = 'warm' if self._warm_started else 'cold'
            log.attempts.append((r.solver, f'{"hard" if self.hard else "soft"} {warm}', r.success, r.iterations,
                                 r.solve_time_s, r.status))
            return r

        def logged_chain(self, x0, data):
            n = len(log.attempts)
            r = chain(self, x0, data)
            log.solves.append((r.solver, r.success, r.iterations, r.solve_time_s, len(log.attempts) - n))
            return r

        def logged_forecast(self, *args, **kwargs):
            t0 = time.perf_counter()
            try:
                fc = forecast(self, *args, **kwargs)
                log.trusted_s.append(float(fc.trusted_horizon_s))
                return fc
            finally:
                log.forecast_s.append(time.perf_counter() - t0)

        nlp.NlpSolver.solve = logged_solve
        nlp.NlpSolver.solve_with_fallback = logged_chain
        MapForecaster.forecast = logged_forecast

    def statistics(self) -> dict:
        by = collections.defaultdict(lambda: {'n': 0, 'failed': 0, 'iterations': 0, 'max_iterations': 0,
                                              'wall_s': 0.0, 'max_wall_s': 0.0})
        statuses = collections.Counter()
        for solver, kind, success, iters, wall, status in self.attempts:
            b = by[f'{solver} {kind}']
            b['n'] += 1
            b['failed'] += not success
            b['iterations'] += max(iters, 0)
            b['max_iterations'] = max(b['max_iterations'], iters)
            b['wall_s'] += wall
            b['max_wall_s'] = max(b['max_wall_s'], wall)
            if not success:
                statuses[f'{solver}: {status}'] += 1
        walls = sorted(s[3] for s in self.solves)
        return {
            'solves': len(self.solves), 'solves_failed': sum(not s[1] for s in self.solves),
            'solves_with_retries': sum(s[4] > 1 for s in self.solves),
            'solve_wall_s': {'total': sum(walls), 'median': walls[len(walls) // 2] if walls else None,
                             'max': walls[-1] if walls else None},
            'attempts': dict(by), 'failed_statuses': dict(statuses),
            'forecasts': len(self.forecast_s), 'forecast_wall_s': {'total': sum(self.forecast_s),
                                                                   'max': max(self.forecast_s, default=None)},
            'trusted_horizon_s': _trusted(self.trusted_s),
        }


def _trusted(values) -> dict:
    """The forecasts' trusted horizons: how many were cut short, and the shortest and median of those."""
    import math
    cut = sorted(v for v in values if math.isfinite(v))
    return {'forecasts': len(values), 'cut_short': len(cut), 'min': cut[0] if cut else None,
            'median': cut[len(cut) // 2] if cut else None}


class GuardLog:
    """The plan's command before the coolant guard and the guarded one, per step, by wrapping CoolantGuard.apply."""

    def __init__(self):
        self.plan, self.guarded = {}, {}

    def install(self):
        from aux_controller import guard
        log, apply = self, guard.CoolantGuard.apply

        def logged_apply(self, t_s, coolant_temp_degc, u):
            out = apply(self, t_s, coolant_temp_degc, u)
            log.plan[t_s], log.guarded[t_s] = tuple(u), tuple(out)
            return out

        guard.CoolantGuard.apply = logged_apply

    def arrays(self, time_s) -> dict:
        """(n, 3) arrays of u1, u2, u3 on the steps' times; NaN where the guard did not act (the fallback)."""
        nan = (float('nan'),) * 3
        return {'plan_u': [self.plan.get(t, nan) for t in time_s],
                'guarded_u': [self.guarded.get(t, nan) for t in time_s]}


class _Progress:
    """The steps done, the wall time and the load on stderr, at most every 30 s."""

    def __init__(self):
        self._t0, self._last = time.monotonic(), -1.0

    def __call__(self, done, total, t_s):
        now = time.monotonic()
        if now - self._last >= 30.0 or done == total:
            self._last = now
            print(f'[bench_disturbed_loop] {done}/{total} steps, {now - self._t0:.0f} s wall, '
                  f'load {os.getloadavg()[0]:.1f}', file=sys.stderr, flush=True)


def run(bag: str, variant: str, time_budget_s: float | None = None, progress: bool = False,
        estimate_mass: bool = True, series: str | None = None) -> dict:
    from aux_bringup.closed_loop import read_road, run_closed_loop
    from aux_common.road_bag import read_road_bag
    from aux_controller.factory import load_settings
    from aux_predictor.forecast import MapForecaster
    log = SolveLog()
    log.install()
    guard_log = GuardLog()
    if series:
        guard_log.install()
    settings = load_settings(None)
    if time_budget_s is not None:
        settings = settings.replace(time_budget_s=time_budget_s)
    road = read_road(bag, settings.problem.step_s)
    forecaster, route = None, None
    if variant != 'oracle':
        route = read_road_bag(bag, require_route=True).route
        options = {'map': {}, 'map_no_trust': {'trust': None},
                   'map_no_traffic': {'trust': None, 'traffic': None}}[variant]
        forecaster = MapForecaster(route, dt_s=settings.problem.step_s, **options)
    t0, cpu0 = time.monotonic(), time.process_time()
    out = run_closed_loop(road, 'optimal', settings, predictor='oracle' if variant == 'oracle' else 'map',
                          plant='truth', map_route=route, forecaster=forecaster,
                          progress=_Progress() if progress else None, estimate_mass=estimate_mass)
    if series:
        save_series(series, out, guard_log)
    summary = out['summary']
    summary['final_soc'] = float(out['series']['soc'][-1])
    summary['bench'] = {'bag': bag, 'variant': variant, 'estimate_mass': variant != 'oracle' and estimate_mass,
                        'time_budget_s': settings.supervision.time_budget_s,
                        'wall_s': time.monotonic() - t0, 'cpu_s': time.process_time() - cpu0,
                        'load_average_end': os.getloadavg()[0], **log.statistics()}
    return summary


def series_arrays(out: dict, guard_log: GuardLog | None = None) -> dict:
    """
    The run's columns, the plant's numeric outputs (``out_``) and the drive's samples (``road_``) as arrays.
    Also the driver of each step (``mode``), whether a solve ran at it (``solved``) and, with a guard log, the
    plan's and the guarded command (``plan_u``, ``guarded_u``: (n, 3), NaN where the guard did not act).
    """
    import dataclasses
    import numpy as np
    arrays = {k: np.asarray(v, dtype=float) for k, v in out['series'].items()}
    arrays.update({f'out_{k}': np.asarray(v, dtype=float) for k, v in out['outputs'].items()
                   if k not in ('drive_variant', 'fallback_reason')})
    trace = out['road'].trace
    arrays.update({f'road_{f.name}': np.asarray(getattr(trace, f.name), dtype=float)
                   for f in dataclasses.fields(trace) if f.name != 'route_name'})
    arrays.update(mode=np.asarray(out['modes']), solved=np.asarray([st['solved'] for st in out['statuses']]))
    if guard_log is not None:
        time_s = [float(t) for t in out['series']['time_s']]
        arrays.update({k: np.asarray(v, dtype=float) for k, v in guard_log.arrays(time_s).items()})
    return arrays


def save_series(path: str, out: dict, guard_log: GuardLog | None = None) -> None:
    """series_arrays in one compressed .npz."""
    import numpy as np
    np.savez_compressed(path, **series_arrays(out, guard_log))


def _label(b: dict) -> str:
    """The variant, marked when a map variant forecast at the assumed mass (runs before the estimate had no flag)."""
    return b['variant'] if b['variant'] == 'oracle' or b.get('estimate_mass') else f"{b['variant']} (assumed mass)"


def _mass(s: dict) -> str:
    """The mass the forecasts used: the estimate at the end and from where on, or the assumed one."""
    m = s.get('mass_estimate')
    if s['bench']['variant'] == 'oracle':
        return '-'
    if not m or m['in_use_kg'] is None:
        return 'assumed'
    return f"{m['mass_kg'] / 1e3:.1f} t from {m['in_use_from_m'] / 1e3:.1f} km"


def _soft(b: dict) -> str:
    """Soft solver attempts: count, mean / max iterations."""
    soft = [a for name, a in b['attempts'].items() if ' soft ' in f' {name} ']
    n = sum(a['n'] for a in soft)
    if n == 0:
        return '0'
    return f"{n}, {sum(a['iterations'] for a in soft) / n:.0f} / {max(a['max_iterations'] for a in soft)}"


def _row(s: dict) -> str:
    b = s['bench']
    return (f"| {b['bag'].rstrip('/').split('/')[-1]} | {_label(b)} | {s['energy_from_engine_kwh']:.3f} | "
            f"{s['energy_from_engine_soc_corrected_kwh']:.3f} | {s['fuel_l']:.2f} | "
            f"{s['constraint_violation_s']:.0f} | "
            f"{s['fallback_s']:.0f} | {s['coolant_temp_c']['min']:.1f}-{s['coolant_temp_c']['max']:.1f} | "
            f"{s['soc']['min']:.2f}-{s['soc']['max']:.2f} | {s['final_soc']:.2f} |")


def table(paths) -> str:
    """Each map variant against the oracle run of the same bag: SOC-corrected energy, limits, operating points."""
    runs = [json.load(open(p)) for p in paths]
    oracle = {r['bench']['bag'].rstrip('/').split('/')[-1]: r for r in runs if r['bench']['variant'] == 'oracle'}
    lines = ['| drive | variant | energy, SOC-corrected [kWh] | vs oracle [%] | outside limits [s] | fallback [s] | '
             'coolant [degC] | SOC [-] | rise max [K] | flow min [kg/s] | generator max / rating [kW] | '
             'buffer power min / max [kW] | solves (failed) | soft attempts, iterations mean / max | '
             'forecast mass | solve wall total [s] |',
             '|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|']
    for r in sorted(runs, key=lambda r: (r['bench']['bag'], VARIANTS.index(r['bench']['variant']),
                                         bool(r['bench'].get('estimate_mass')))):
        name = r['bench']['bag'].rstrip('/').split('/')[-1]
        e = r['energy_from_engine_soc_corrected_kwh']
        ref = oracle.get(name)
        diff = ('-' if ref is None or r is ref else
                f"{100.0 * (e / ref['energy_from_engine_soc_corrected_kwh'] - 1.0):+.1f}")
        side, el, b = r.get('coolant_side', {}), r.get('electrical', {}), r['bench']
        rise = f"{side['rise_k']['max']:.1f}" if side.get('known') else '-'
        flow = f"{side['flow_kg_per_s']['min']:.2f}" if side.get('known') else '-'
        gen = (f"{el['generator_power_w']['max'] / 1e3:.1f} / {el['generator_max_power_w'] / 1e3:.1f}"
               if el else '-')
        buf = (f"{el['buffer_power_w']['min'] / 1e3:.1f} / {el['buffer_power_w']['max'] / 1e3:.1f}" if el else '-')
        lines.append(f"| {name} | {_label(b)} | {e:.3f} | {diff} | {r['constraint_violation_s']:.0f} | "
                     f"{r['fallback_s']:.0f} | {r['coolant_temp_c']['min']:.1f}-{r['coolant_temp_c']['max']:.1f} | "
                     f"{r['soc']['min']:.2f}-{r['soc']['max']:.2f} | {rise} | {flow} | {gen} | {buf} | "
                     f"{b['solves']} ({b['solves_failed']}) | {_soft(b)} | {_mass(r)} | "
                     f"{b['solve_wall_s']['total']:.0f} |")
    return '\n'.join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--bag')
    ap.add_argument('--variant', choices=VARIANTS)
    ap.add_argument('--json', default=None)
    ap.add_argument('--time-budget-s', type=float, default=None,
                    help='wall-time budget per solve [s] (default: the controller config, 1 s)')
    ap.add_argument('--progress', action='store_true', help='steps, wall time and load on stderr every 30 s')
    ap.add_argument('--no-estimate-mass', dest='estimate_mass', action='store_false',
                    help='map variants: forecast at the assumed mass (default: the online estimate once trusted)')
    ap.add_argument('--series', default=None, metavar='F.npz',
                    help='keep the per-step series of the run (loop columns, plant outputs, road, driver, solves, '
                         'the command of the plan and the guarded one) in this .npz file')
    ap.add_argument('--table', nargs='+', metavar='JSON', help='print the comparison table of these runs')
    args = ap.parse_args(argv)
    if args.table:
        print(table(args.table))
        return 0
    if not args.bag or not args.variant:
        ap.error('--bag and --variant are needed (or --table)')
    from aux_common.bagio import BagError
    try:
        s = run(args.bag, args.variant, args.time_budget_s, args.progress, args.estimate_mass, args.series)
    except (ValueError, OSError, BagError) as exc:
        print(f'bench_disturbed_loop: error: {exc}', file=sys.stderr)
        return 2
    if args.json:
        with open(args.json, 'w') as f:
            json.dump(s, f, indent=2, default=float)
    b = s['bench']
    print(f"[bench_disturbed_loop] {b['solves']} solves ({b['solves_failed']} failed, {b['solves_with_retries']} "
          f"with retries), solve wall {b['solve_wall_s']['total']:.0f} s, forecasts {b['forecasts']} in "
          f"{b['forecast_wall_s']['total']:.0f} s ({b['trusted_horizon_s']['cut_short']} trusted less than the "
          f"horizon), run {b['wall_s']:.0f} s wall / {b['cpu_s']:.0f} s CPU, "
          f"load {b['load_average_end']:.1f}", file=sys.stderr)
    for name, a in sorted(b['attempts'].items()):
        print(f"[bench_disturbed_loop]   {name}: {a['n']} ({a['failed']} failed), iterations max "
              f"{a['max_iterations']}, wall {a['wall_s']:.0f} s (max {a['max_wall_s']:.1f})", file=sys.stderr)
    print(_row(s))
    return 0


if __name__ == '__main__':
    sys.exit(main())
