"""
The study engine: one task against the closed loop run by hand, electrical variants, failures, the fleet figures.

And (slow) a study killed part way and restarted: only the missing tasks run, and the table equals an
uninterrupted run's.
"""
import dataclasses
import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest
import yaml

from aux_bringup import study
from aux_bringup.study_grid import expand_tasks
from aux_bringup.study_report import fleet_figures, results_table, same_results, savings
from aux_bringup.study_spec import load_spec
from aux_common.signals import Route
from aux_truck.routes import write_route_csv


def short_route_file(directory, length_m=8000.0, name='hill'):
    """A 6-minute route at 80 km/h: flat, a 4 % climb, a 5 % descent, flat (the graph tests' short route, shorter)."""
    d = np.arange(0.0, length_m + 1.0, 100.0)
    grade = np.where((d >= 1000) & (d < 3000), 0.04, np.where((d >= 4000) & (d < 6000), -0.05, 0.0))
    alt = 200.0 + np.concatenate([[0.0], np.cumsum(grade[:-1] * 100.0)])
    route = Route(name=name, distance_m=d, altitude_m=alt, grade=grade, speed_limit_mps=np.full(d.size, 80 / 3.6),
                  stop_duration_s=np.zeros(d.size), provenance='synthetic test route')
    path = pathlib.Path(directory) / f'{name}.csv'
    write_route_csv(route, path)
    return path


def write_spec(directory, **changes):
    short_route_file(directory)
    data = {'name': 'tiny', 'routes': [{'route': 'hill.csv', 'mission': 'long_haul'}],
            'ambient': {'values_degc': [10.0, 30.0]}, 'payload': ['low', 'full'], 'controllers': ['rule_based'],
            'plant': 'truth'}
    data.update(changes)
    path = pathlib.Path(directory) / 'study.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


# ------------------------------------------------------------------------------------------------
# One task

def test_task_is_the_closed_loop_at_its_mass_and_ambient(tmp_path):
    from aux_bringup.closed_loop import RoadData, run_closed_loop
    from aux_controller.factory import load_settings
    from aux_truck.routes import load_route
    from aux_truck.simulation import simulate_route
    from aux_truck.vehicle import load_vehicle
    spec = load_spec(write_spec(tmp_path, settings={'time_budget_s': 30.0}))
    tasks = expand_tasks(spec)
    task = next(t for t in tasks if t['controller'] == 'rule_based' and t['ambient_degc'] == 30.0
                and t['loading'] == 'full')
    rec = study.run_task(task, 'code', str(tmp_path / 'roads'), 'v')
    assert rec['status'] == 'ok', rec['error']
    # by hand: the route driven at the task's mass and ambient, then the closed loop
    vehicle = dataclasses.replace(load_vehicle(), mass_kg=40000.0)
    trace = simulate_route(load_route(str(tmp_path / 'hill.csv')), vehicle, ambient_temp_degc=30.0)
    run = run_closed_loop(RoadData.from_trace(trace), 'rule_based', load_settings(time_budget_s=30.0), plant='truth',
                          record=False)
    assert rec['summary']['energy_from_engine_kwh'] == run['summary']['energy_from_engine_kwh']
    assert rec['summary']['energy_from_engine_soc_corrected_kwh'] == \
        run['summary']['energy_from_engine_soc_corrected_kwh']
    assert rec['road']['gross_mass_kg'] == 40000.0 and rec['road']['ambient_degc'] == 30.0
    # the road bag is in the cache once; a second controller on the same road does not make it again
    other = next(t for t in tasks if t['controller'] == 'traditional' and t['ambient_degc'] == 30.0
                 and t['loading'] == 'full')
    assert study.road_key(other, 'code') == study.road_key(task, 'code')
    assert study.run_task(other, 'code', str(tmp_path / 'roads'), 'v')['status'] == 'ok'
    roads = [p for p in (tmp_path / 'roads').iterdir() if not p.name.startswith('.')]
    assert len(roads) == 1 and (roads[0] / 'bag' / 'metadata.yaml').is_file()
    # a lighter truck on the same road is another road, and needs less traction: less heat, no more energy
    light = next(t for t in tasks if t['controller'] == 'rule_based' and t['ambient_degc'] == 30.0
                 and t['loading'] == 'low')
    assert study.road_key(light, 'code') != study.road_key(task, 'code')


def test_electrical_variant_files_reach_the_plant(tmp_path):
    from aux_plant.plant_params import default_params_path
    source = default_params_path('electric')
    same = tmp_path / 'plant_same.yaml'
    same.write_text(source.read_text())
    data = yaml.safe_load(source.read_text())
    # the generator is the electrical variant's (aux_common.config): a copy of it 20 % less efficient
    from aux_common.config import electrical_variant_path
    variant = yaml.safe_load(electrical_variant_path(data['electrical_variant']).read_text())
    table = variant['generator']['efficiency']['value']
    variant['generator']['efficiency']['value'] = [[0.8 * x for x in row] for row in table]
    (tmp_path / 'electrical_worse.yaml').write_text(yaml.safe_dump(variant))
    data['electrical_variant'] = str(tmp_path / 'electrical_worse.yaml')
    worse = tmp_path / 'plant_worse.yaml'
    worse.write_text(yaml.safe_dump(data))
    spec = load_spec(write_spec(tmp_path, ambient={'values_degc': [20.0]}, payload=['full'],
                                electrical=['default', 'plant_same.yaml', {'name': 'worse',
                                                                           'plant_electric': 'plant_worse.yaml'}]))
    tasks = [t for t in expand_tasks(spec) if t['controller'] == 'rule_based']
    energy = {t['electrical']: study.run_task(t, 'c', str(tmp_path / 'roads'), 'v')['summary'][
        'energy_from_engine_soc_corrected_kwh'] for t in tasks}
    assert energy['plant_same'] == energy['default']
    assert energy['worse'] > energy['default'] * 1.02     # a less efficient generator costs the engine more
    # the traditional truck drives the mechanical plant: the electric file does not touch it
    trad = [t for t in expand_tasks(spec) if t['controller'] == 'traditional']
    e_trad = {t['electrical']: study.run_task(t, 'c', str(tmp_path / 'roads'), 'v')['summary'][
        'energy_from_engine_kwh'] for t in trad}
    assert e_trad['worse'] == e_trad['default']


def test_a_failing_task_is_a_record_not_an_exception(tmp_path):
    spec = load_spec(write_spec(tmp_path, ambient={'values_degc': [21.5]}, payload=['full']))
    task = expand_tasks(spec)[0]
    (tmp_path / 'hill.csv').write_text('distance_m,altitude_m,speed_limit_kmh\n0,1,80\n')   # changed after the check
    rec = study.run_task(task, 'c', str(tmp_path / 'roads'), 'v')
    assert rec['status'] == 'failed' and rec['summary'] is None
    assert 'hill.csv: the route file changed since the study was read' in rec['error']
    assert '\n' not in rec['error']
    # an exception inside the closed loop (a setting the controller refuses at run time) is recorded alike
    bad = dict(expand_tasks(load_spec(write_spec(tmp_path, ambient={'values_degc': [21.5]}, payload=['full'])))[0])
    bad['settings'] = {'no_such_setting': 1.0}
    rec = study.run_task(bad, 'c', str(tmp_path / 'roads'), 'v')
    assert rec['status'] == 'failed' and 'no_such_setting' in rec['error']


def test_each_road_is_one_dask_task_that_its_runs_depend_on(tmp_path):
    from distributed import Client, wait
    spec = load_spec(write_spec(tmp_path, settings={'time_budget_s': 30.0}))
    keyed = {study.task_key(t, 'c'): t for t in expand_tasks(spec)}
    assert len(keyed) == 8        # 2 ambients x 2 payloads x (rule-based, traditional): 4 roads
    with Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None) as client:
        futures, roads = study._submit(client, list(keyed), keyed, {'hash': 'c', 'version': 'v'}, tmp_path / 'roads')
        wait(list(futures.values()))
        deps = client.run_on_scheduler(lambda dask_scheduler: {
            k: sorted(d.key for d in ts.dependencies) for k, ts in dask_scheduler.tasks.items()})
        records = {k: f.result() for k, f in futures.items()}
    assert sorted(roads) == sorted({study.road_key(t, 'c') for t in keyed.values()}) and len(roads) == 4
    for key, task in keyed.items():
        assert deps[key] == [study.road_key(task, 'c')]       # the run waits for its road, and only for it
        assert records[key]['status'] == 'ok', records[key]['error']
        assert records[key]['road']['road_key'] == study.road_key(task, 'c')
    assert all(deps[rk] == [] for rk in roads)
    built = list((tmp_path / 'roads').iterdir())
    assert len(built) == 4 and all((p / 'road.json').is_file() for p in built)   # no private copies left


def test_a_road_that_fails_fails_its_runs_with_its_error(tmp_path):
    spec = load_spec(write_spec(tmp_path, ambient={'values_degc': [22.5]}, payload=['full']))
    task = expand_tasks(spec)[0]
    (tmp_path / 'hill.csv').write_text('distance_m,altitude_m,speed_limit_kmh\n0,1,80\n')   # changed after the check
    road = study.build_road_task(task, 'c', str(tmp_path / 'roads'))
    assert road['path'] is None and 'the route file changed since the study was read' in road['error']
    rec = study.run_task(task, 'c', str(tmp_path / 'roads'), 'v', road)
    assert rec['status'] == 'failed' and rec['error'] == road['error']


def test_engine_config_keeps_distributeds_defaults_for_the_next_study():
    # in a fresh interpreter: distributed not imported before the first study (the bench runs two in one process)
    code = ('import dask\n'
            'from aux_bringup.study import engine_config\n'
            'for _ in range(2):\n'
            '    with engine_config():\n'
            "        assert dask.config.get('distributed.worker.profile.enabled') is False\n"
            "        dask.config.get('distributed.comm.require-encryption')\n"
            "print(dask.config.get('distributed.worker.profile.enabled'))\n")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == 'True'      # Dask's default again after the study


# ------------------------------------------------------------------------------------------------
# Fleet figures, by hand

def _record(key, controller, mission_id, energy, weight, route='r', distance=100.0, electrical='default'):
    return {'key': key, 'status': 'ok', 'error': None, 'wall_s': 1.0, 'cpu_s': 1.0, 'software_version': 'v',
            'worker': 'w',
            'inputs': {'route': route, 'mission': 'long_haul', 'ambient_label': 'a', 'ambient_degc': 20.0,
                       'loading': 'full', 'gross_mass_kg': 40000.0, 'weight': weight, 'mission_id': mission_id,
                       'vehicle': 'generic_40t', 'driver': 'paper', 'electrical': electrical,
                       'controller': controller, 'predictor': None, 'horizon_s': None, 'control_horizon_s': None,
                       'plant': 'truth', 'route_source': route, 'settings': {}, 'electrical_files': {}},
            'summary': {'duration_s': 3600.0, 'distance_km': distance, 'energy_from_engine_kwh': energy,
                        'fuel_l': energy / 4.0, 'constraint_violation_s': 0.0, 'fallback_s': 0.0, 'soc_end': 0.5,
                        'energy_from_engine_soc_corrected_kwh': energy, 'coolant_temp_c': {'min': 80, 'max': 90},
                        'soc': {'min': 0.4, 'max': 0.6}, 'solve_time_ms': {'median': None, 'p99': None, 'max': None}},
            'road': {'truck_fuel_l_per_100km': 35.0, 'table1_aux_power_kw': 8.0, 'table1_aux_fuel_l_per_100km': 2.0,
                     'table1_r_aux_percent': 5.7, 'fuel_cut_share': 0.1, 'road_key': 'k', 'road_build_s': 0.1}}


def test_fleet_saving_is_weighted_by_the_missions():
    recs = [_record('a', 'traditional', 'm1', 10.0, 0.75), _record('b', 'optimal', 'm1', 8.0, 0.75),
            _record('c', 'traditional', 'm2', 20.0, 0.25), _record('d', 'optimal', 'm2', 19.0, 0.25)]
    sv = savings(results_table(recs), 'traditional')
    assert sorted(sv['saving_percent'].round(6)) == [5.0, 20.0]
    fleet = fleet_figures(sv)
    assert len(fleet) == 1
    # (0.75 x 2 + 0.25 x 1) / (0.75 x 10 + 0.25 x 20) = 1.75 / 12.5
    assert fleet[0]['saving_percent_of_aux_energy'] == pytest.approx(100.0 * 1.75 / 12.5)


def _with_headline(rec, headline_kwh):
    rec['summary']['energy_headline_kwh'] = headline_kwh
    return rec


def test_savings_use_the_headline_when_every_run_has_it_and_fall_back_as_a_whole_otherwise(tmp_path):
    import types
    from aux_bringup.study_report import energy_column, write_report
    recs = [_with_headline(_record('a', 'traditional', 'm1', 10.0, 1.0), 12.0),
            _with_headline(_record('b', 'optimal', 'm1', 8.0, 1.0), 9.0)]
    table = results_table(recs)
    assert energy_column(table) == 'energy_headline_kwh'
    assert list(savings(table, 'traditional')['saving_percent']) == [pytest.approx(25.0)]     # 1 - 9 / 12
    spec = types.SimpleNamespace(name='hand', description='', baseline='traditional', vehicle='generic_40t',
                                 driver='paper', plant='truth')
    text = write_report(table, tmp_path / 'h', spec, crosscheck=False).read_text()
    assert "plus the engine's extra friction" in text and '| without cold running [%] |' in text
    assert '| optimal | 1 | 25.0 | 20.0 |' in text                                          # 1 - 8 / 10 without
    del recs[1]['summary']['energy_headline_kwh']                        # a run without the cold-running group
    table = results_table(recs)
    assert energy_column(table) == 'energy_from_engine_soc_corrected_kwh'
    assert list(savings(table, 'traditional')['saving_percent']) == [pytest.approx(20.0)]
    text = write_report(table, tmp_path / 'f', spec, crosscheck=False).read_text()
    assert 'cold-running friction is not in it: 1 of the 2 runs' in text and 'without cold running' not in text
    assert '| optimal | 1 | 20.0 |' in text


def test_same_results_ignores_timings_and_order_only():
    recs = [_record('a', 'traditional', 'm1', 10.0, 1.0), _record('b', 'optimal', 'm1', 8.0, 1.0)]
    t1 = results_table(recs)
    t2 = results_table(list(reversed(recs)))
    t2['wall_s'] = 99.0
    assert same_results(t1, t2)
    t3 = results_table([recs[0], _record('b', 'optimal', 'm1', 8.5, 1.0)])
    assert not same_results(t1, t3)


# ------------------------------------------------------------------------------------------------
# The operating points behind the figures

def _optimal_pair(tmp_path):
    spec = load_spec(write_spec(tmp_path, ambient={'values_degc': [10.0, 30.0]}, payload=['full'],
                                controllers=['optimal'], horizons=[{'horizon_s': 120.0, 'control_horizon_s': 20.0}],
                                settings={'time_budget_s': 60.0}))
    tasks = [t for t in expand_tasks(spec) if t['controller'] == 'optimal']
    assert len(tasks) == 2
    return tasks, str(tmp_path / 'roads')


def _fresh_process_state():
    from aux_bringup import study_task
    from aux_controller import factory, instances
    instances.clear()
    factory._SOLVERS.clear()
    study_task._ROADS.clear()


_TIMINGS = ['wall_s', 'cpu_s', 'thread_cpu_s', 'solve_time_ms_median', 'solve_time_ms_p99', 'solve_time_ms_max',
            'worker']


def test_a_worker_that_ran_other_tasks_first_gives_the_results_of_a_fresh_one_on_new_instances(tmp_path):
    """
    A task after another on the reused solver object with new instances gives the task's results alone.

    Optimal tasks one after the other in one process, the second on the solver object the first used (its
    warm start reset) but on new fatrop instances, against the second alone in a fresh state: the same row
    but for the timings. The 30 degC task's hard solves fail often (instances retired and built again).
    """
    from aux_controller import factory, instances
    tasks, roads = _optimal_pair(tmp_path)
    _fresh_process_state()
    first = study.run_task(tasks[0], 'code', roads, 'v')
    instances.clear()
    for solver in factory._SOLVERS.values():       # the solver objects kept, their instances new
        for s in (solver, solver._soft_states):
            if s is not None:
                s._solvers.clear()
    after = study.run_task(tasks[1], 'code', roads, 'v')
    _fresh_process_state()
    alone = study.run_task(tasks[1], 'code', roads, 'v')
    assert all(r['status'] == 'ok' for r in (first, after, alone))
    assert same_results(results_table([after]), results_table([alone]), ignore=_TIMINGS)
    assert first['summary']['energy_from_engine_kwh'] != after['summary']['energy_from_engine_kwh']


def test_a_worker_that_ran_other_tasks_first_on_shared_instances_gives_the_results_of_a_fresh_one(tmp_path):
    """
    The same as above on the instances the first task used (this process's cache, aux_controller.instances).

    Failed (-0.18 % of energy) while an engine stop fixed u3 at 0 and so made CasADi rebuild the fatrop solver
    without its options for every later solve (doc/controller.md, section 6); nlp.U3_OPEN keeps the structure.
    """
    from aux_controller import instances
    tasks, roads = _optimal_pair(tmp_path)
    with instances.enabled():   # on by default; on here also where AUX_SOLVER_CACHE=0
        _fresh_process_state()
        study.run_task(tasks[0], 'code', roads, 'v')
        after = study.run_task(tasks[1], 'code', roads, 'v')
        _fresh_process_state()
        alone = study.run_task(tasks[1], 'code', roads, 'v')
    assert same_results(results_table([after]), results_table([alone]), ignore=_TIMINGS)


def test_the_table_carries_the_operating_points_of_the_run_summaries(tmp_path):
    """
    A task's row has run_route's coolant-side and electrical figures.

    Those of its record's summary, and those of the same closed loop run by hand as run_route runs it.
    """
    from aux_bringup.closed_loop import RoadData, run_closed_loop
    from aux_bringup.study_report import OPERATING_POINTS, operating_point_rows
    from aux_controller.factory import load_settings
    from aux_truck.routes import load_route
    from aux_truck.simulation import simulate_route
    from aux_truck.vehicle import load_vehicle
    spec = load_spec(write_spec(tmp_path, ambient={'values_degc': [30.0]}, payload=['full'],
                                settings={'time_budget_s': 30.0}))
    task = next(t for t in expand_tasks(spec) if t['controller'] == 'rule_based')
    rec = study.run_task(task, 'code', str(tmp_path / 'roads'), 'v')
    assert rec['status'] == 'ok', rec['error']
    row = results_table([rec]).iloc[0]
    s = rec['summary']
    cs, el = s['coolant_side'], s['electrical']
    assert cs['known']
    assert row['coolant_rise_k_max'] == cs['rise_k']['max'] and row['coolant_rise_limit_k'] == cs['rise_limit_k']
    assert row['time_above_rise_limit_s'] == cs['time_above_rise_limit_s']
    assert row['coolant_flow_kg_per_s_min'] == cs['flow_kg_per_s']['min']
    assert row['time_below_flow_floor_s'] == cs['time_below_flow_floor_s']
    assert row['retarder_energy_refused_kwh'] == cs['retarder_energy_refused_kwh']
    assert row['generator_power_kw_max'] == pytest.approx(el['generator_power_w']['max'] / 1e3, rel=1e-15)
    assert row['generator_max_power_kw'] == pytest.approx(el['generator_max_power_w'] / 1e3, rel=1e-15)
    assert row['generator_current_a_max'] == el['generator_current_a']['max']
    assert row['buffer_power_kw_max'] == pytest.approx(el['buffer_power_w']['max'] / 1e3, rel=1e-15)
    assert row['buffer_power_kw_min'] == pytest.approx(el['buffer_power_w']['min'] / 1e3, rel=1e-15)
    assert row['buffer_charge_limit_kw'] == pytest.approx(el['buffer_power_w']['charge_limit'] / 1e3, rel=1e-15)
    assert row['buffer_at_power_limit_s'] == el['buffer_at_power_limit_s']
    assert (row['limits_coolant_min_degc'], row['limits_coolant_max_degc']) == (70.0, 95.0)
    assert all(c in row.index for c, *_ in OPERATING_POINTS)
    # the operating points are physical: a rise of a few kelvin, a flow, a generator within its rating
    assert 0.0 < row['coolant_rise_k_max'] < 30.0 and row['coolant_flow_kg_per_s_min'] > 0.0
    assert 0.0 < row['generator_power_kw_max'] <= row['generator_max_power_kw'] + 1e-9
    # the same figures as run_route's summary of the same closed loop
    vehicle = dataclasses.replace(load_vehicle(), mass_kg=40000.0)
    trace = simulate_route(load_route(str(tmp_path / 'hill.csv')), vehicle, ambient_temp_degc=30.0)
    by_hand = run_closed_loop(RoadData.from_trace(trace), 'rule_based', load_settings(time_budget_s=30.0),
                              plant='truth', record=True)['summary']
    assert by_hand['coolant_side'] == cs and by_hand['electrical'] == el
    ops = operating_point_rows(results_table([rec]))
    assert ops[0]['rise_max'] == cs['rise_k']['max'] and ops[0]['rise_limit'] == '10'


def test_a_known_violation_shows_in_the_columns_and_the_report(tmp_path):
    """
    Known violations of a hand-made trace show in the columns, the report's rows, its Markdown and the report.

    A hand-made 100 s trace: the coolant rise at 12 K for 30 s (limit 10 K), the flow 0.3 kg/s for 20 s below
    its 0.5 kg/s floor, the generator at 9 kW for 15 s, the buffer at its 20 kW charge limit for 10 s.
    Through run_route's own summaries into the table, the report's rows and its Markdown.
    """
    import types
    from aux_bringup.closed_loop import electrical_operating_points
    from aux_bringup.study_report import operating_point_rows, operating_points_markdown
    from aux_common.summary import summarize_coolant_side
    from aux_plant.plant import Plant
    from aux_plant.plant_params import load_plant_params
    n = 100
    dt = np.ones(n)
    rise = np.full(n, 8.0)
    rise[10:40] = 12.0
    flow = np.full(n, 1.0)
    flow[50:70] = 0.3
    coolant = summarize_coolant_side(dt, rise, 10.0, flow, np.full(n, 0.5), np.zeros(n), np.zeros(n))
    plant = Plant(load_plant_params('electric'))     # 48 V: 20 kW charge, 15 kW discharge
    gen = np.full(n, 2000.0)
    gen[60:75] = 9000.0
    buf = np.zeros(n)
    buf[80:90] = 20000.0
    buf[90:95] = -5000.0
    outputs = {'generator_power_w': gen, 'buffer_power_w': buf, 'pump_power_w': np.full(n, 500.0),
               'fan_power_w': np.full(n, 300.0), 'generator_overridden': np.zeros(n, bool),
               'unserved_power_w': np.zeros(n)}
    road = types.SimpleNamespace(trace=types.SimpleNamespace(engine_speed_rad_per_s=np.full(n, 150.0)))
    electrical = electrical_operating_points(plant, road, outputs, 1.0)
    rec = _record('x', 'optimal', 'm1', 5.0, 1.0)
    rec['summary'].update(coolant_side=coolant, electrical=electrical,
                          limits={'coolant_min_degc': 70.0, 'coolant_max_degc': 95.0, 'soc_min': 0.2, 'soc_max': 0.9})
    row = results_table([rec]).iloc[0]
    assert (row['coolant_rise_k_max'], row['time_above_rise_limit_s']) == (12.0, 30.0)
    assert (row['coolant_flow_kg_per_s_min'], row['time_below_flow_floor_s']) == (0.3, 20.0)
    assert row['generator_power_kw_max'] == 9.0 and row['generator_max_power_kw'] == 6.0
    assert row['generator_current_a_max'] == pytest.approx(9000.0 / 48.0)
    assert row['buffer_power_kw_max'] == 20.0 and row['buffer_charge_limit_kw'] == 20.0
    assert row['buffer_power_kw_min'] == -5.0 and row['buffer_discharge_limit_kw'] == -15.0
    assert row['buffer_at_power_limit_s'] == 10.0
    ops = operating_point_rows(results_table([rec, _record('y', 'traditional', 'm1', 9.0, 1.0)]))
    assert [r['config'] for r in ops] == ['optimal', 'traditional']
    assert (ops[0]['rise_max'], ops[0]['rise_limit'], ops[0]['above_rise_s']) == (12.0, '10', 30.0)
    assert (ops[0]['gen_max'], ops[0]['gen_rating']) == (9.0, '6.0')
    assert ops[1]['rise_max'] is None                 # a run without the figures: none invented
    md = operating_points_markdown(ops).splitlines()
    assert md[2].startswith('| optimal | 1 | 80.0-90.0 | 70 / 95 | 0.40-0.60 | 0.2 / 0.9 | 0 | 12.0 | 10 | 30 | '
                            '0.30 | 20 | 0.00 | 9.0 | 6.0 | 188 | 20.0 | 20.0 | -5.0 | -15.0 | 10 |')
    assert md[3].startswith('| traditional | 1 | 80.0-90.0 | - / - |')
    # and in the study's report, with the fleet figures
    from aux_bringup.study_report import write_report
    spec = types.SimpleNamespace(name='hand', description='', baseline='traditional', vehicle='generic_40t',
                                 driver='paper', plant='truth')
    report = write_report(results_table([rec, _record('y', 'traditional', 'm1', 9.0, 1.0)]), tmp_path, spec,
                          crosscheck=False).read_text()
    assert '## Operating points behind the figures' in report and md[2] in report
    assert json.loads((tmp_path / 'report' / 'fleet.json').read_text())['operating_points'][0]['rise_max'] == 12.0


# ------------------------------------------------------------------------------------------------
# A study killed part way and restarted

def _study_cmd(spec, out, workers=2):
    return [sys.executable, '-m', 'aux_bringup.study', '--spec', str(spec), '--output', str(out),
            '--workers', str(workers), '--no-progress', '--no-report']


@pytest.mark.slow
def test_killed_study_restarts_with_the_missing_tasks_only(tmp_path):
    spec = write_spec(tmp_path, ambient={'values_degc': [5.0, 15.0, 25.0, 35.0]}, payload=['low', 'full'])
    n_tasks = len(expand_tasks(load_spec(spec)))
    assert n_tasks == 16
    # the uninterrupted run
    full = subprocess.run(_study_cmd(spec, tmp_path / 'full'), capture_output=True, text=True, timeout=600)
    assert full.returncode == 0, full.stderr
    # the same study, killed (SIGKILL, with its local cluster) once a few tasks are written
    out = tmp_path / 'killed'
    proc = subprocess.Popen(_study_cmd(spec, out), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline:
            done = list((out / 'tasks').glob('task-*.json')) if (out / 'tasks').is_dir() else []
            if len(done) >= 4 or proc.poll() is not None:
                break
            time.sleep(0.05)
        assert proc.poll() is None, 'the study ended before it could be killed'
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    before = {p.name for p in (out / 'tasks').glob('task-*.json')}
    assert 4 <= len(before) < n_tasks
    # restarted: only the missing tasks run
    again = subprocess.run(_study_cmd(spec, out), capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    assert f'{n_tasks} tasks, {len(before)} done before, {n_tasks - len(before)} to run' in again.stdout
    assert f'({n_tasks - len(before)} run now, {len(before)} from earlier runs)' in again.stdout
    for name in before:   # the results kept from the killed run were not written again
        assert json.loads((out / 'tasks' / name).read_text())['key'] + '.json' == name
    a = pd.read_parquet(tmp_path / 'full' / 'results.parquet')
    b = pd.read_parquet(out / 'results.parquet')
    assert len(b) == n_tasks and b['task_key'].is_unique and (b['status'] == 'ok').all()
    assert same_results(a, b)
