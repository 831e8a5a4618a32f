"""Benchmarks of the whole graph (wired into `make bench` by bench/run.py)."""
from __future__ import annotations

import argparse
import pathlib
import tempfile
import time

import numpy as np


def _bag(name):
    root = pathlib.Path(__file__).resolve()
    for parent in root.parents:
        if (parent / 'bags' / name / 'metadata.yaml').is_file():
            return parent / 'bags' / name
    raise FileNotFoundError(f'bags/{name} not found above {root}')


def _graph_run(bag, controller):
    from aux_bringup.graph import LOCKSTEP_WAIT_S, run_graph
    with tempfile.TemporaryDirectory() as tmp:
        args = argparse.Namespace(bag=str(bag), controller=controller, solver='nlp', predictor='oracle',
                                  horizon_s=600.0, control_horizon_s=100.0, output=tmp, no_progress=True,
                                  initial_coolant_temp_degc=85.0, initial_soc=0.55, time_budget_s=None,
                                  lockstep_wait_s=LOCKSTEP_WAIT_S, param=[], json=None)
        t0 = time.perf_counter()
        summary = run_graph(args)
        return summary, time.perf_counter() - t0


def bench_graph(route: str = 'koblenz_trier') -> dict:
    """
    Wall time of the whole graph in lockstep over a bundled road bag, and its ratio to sim time.
    run_graph's wall_s: from starting the five processes to the last one stopped, with the results
    bag closed; the same plus reading the results bag back for the JSON summary; and the graph with
    the rule_based controller, which solves nothing: the floor set by the processes and DDS alone.
    """
    bag = _bag(route)
    summary, wall_total = _graph_run(bag, 'optimal')
    wall = summary['wall_s']
    ratio = summary['duration_s'] / wall
    rb, _ = _graph_run(bag, 'rule_based')
    return {'route': route, 'sim_time_s': summary['duration_s'], 'graph_wall_s': wall,
            'graph_speedup_over_real_time': ratio, 'graph_speedup_target': 300.0,
            'graph_speedup_met': ratio >= 300.0,
            'graph_wall_with_summary_s': wall_total,
            **{f'graph_{k}_s': v for k, v in summary.get('wall_phases_s', {}).items()},
            'graph_energy_from_engine_kwh': summary['energy_from_engine_kwh'],
            'graph_rule_based_wall_s': rb['wall_s'],
            'graph_rule_based_speedup_over_real_time': summary['duration_s'] / rb['wall_s']}


def bench_in_process(route: str = 'koblenz_trier') -> dict:
    """
    Wall time of the in-process closed loop, and how much of it the solves took.
    run_route's loop (truth plant, optimal nlp, oracle) with the controller's construction; and the
    same loop with rule_based and traditional. The modules the loop imports are imported first and
    timed apart (``in_process_imports_s``, in none of the three walls), as a process pays them once.
    """
    t0 = time.perf_counter()
    from aux_bringup.closed_loop import read_road, run_closed_loop
    # What run_closed_loop imports on its first call, here, so that the first controller timed does not pay it alone.
    import aux_bringup.results  # noqa: F401
    import aux_controller.factory  # noqa: F401
    import aux_plant.plant  # noqa: F401
    import aux_plant.plant_params  # noqa: F401
    import aux_truck.cold_running  # noqa: F401
    from aux_controller.settings import ControllerSettings, default_config_path
    imports_s = time.perf_counter() - t0
    settings = ControllerSettings.from_yaml(default_config_path()).replace(time_budget_s=30.0)
    road = read_road(_bag(route), settings.problem.step_s)
    t0 = time.perf_counter()
    run = run_closed_loop(road, 'optimal', settings, plant='truth', record=False)
    wall = time.perf_counter() - t0
    ratio = run['summary']['duration_s'] / wall
    solves = run['solve_times_s']
    solve_total_s = float(sum(solves))
    out = {'route': route, 'sim_time_s': run['summary']['duration_s'], 'in_process_wall_s': wall,
           'in_process_speedup_over_real_time': ratio, 'in_process_speedup_target': 2000.0,
           'in_process_speedup_met': ratio >= 2000.0,
           'in_process_solves': len(solves), 'in_process_solve_total_s': solve_total_s,
           'in_process_wall_without_solves_s': wall - solve_total_s,
           # issue 17's targets for the warm solve of the 600 s horizon, here in the closed loop
           'in_process_solve_median_ms': float(np.median(solves) * 1e3), 'in_process_solve_median_ms_target': 5.0,
           'in_process_solve_p99_ms': float(np.percentile(solves, 99) * 1e3), 'in_process_solve_p99_ms_target': 20.0,
           'energy_from_engine_kwh': run['summary']['energy_from_engine_kwh'],
           'in_process_imports_s': imports_s}
    # The same loop with the baselines, which solve nothing: what the plant and the loop cost alone.
    for name in ('rule_based', 'traditional'):
        t0 = time.perf_counter()
        other = run_closed_loop(road, name, settings, plant='truth', record=False)
        out[f'in_process_{name}_wall_s'] = time.perf_counter() - t0
        out[f'in_process_{name}_speedup_over_real_time'] = (other['summary']['duration_s']
                                                            / out[f'in_process_{name}_wall_s'])
    return out
