"""Reading results bags into arrays (pure: rosbags, no rclpy)."""
from __future__ import annotations

import numpy as np

from aux_common import bagio
from aux_common.summary import summarize_run

PLANT_FIELDS = ('coolant_temp_degc', 'soc', 'pump_speed', 'fan_speed', 'generator_power_w', 'pump_power_w',
                'fan_power_w', 'aux_power_from_engine_w', 'energy_from_engine_j', 'fallback_active',
                'heat_to_coolant_w', 'radiator_heat_w', 'fan_clutch_engagement', 'thermostat_opening')

# the vehicle's state behind the cooling need (limits_note)
VEHICLE_EXTRA_FIELDS = ('grade', 'engine_speed_rad_per_s', 'engine_heat_to_coolant_w', 'retarder_heat_w')


def load_results(path) -> dict:
    """Arrays of a results bag: plant state, commands, controller status, external variables, vehicle."""
    out = {'plant': {f: [] for f in PLANT_FIELDS + ('t_s',)}, 'command': {'t_s': [], 'pump_speed': [], 'fan_speed': [],
           'generator_power': [], 'mode': []}, 'status': {'t_s': [], 'solve_time_s': [], 'success': [], 'solved': [],
           'fallback_active': [], 'fallback_reason': [], 'predicted_cost_j': [], 'solver': [], 'controller': []},
           'external': {'t_s': [], 'fuel_injected': [], 'v1_heat_to_coolant_w': [], 'v3_vehicle_speed_mps': []},
           'vehicle': {'t_s': [], 'distance_m': [], 'altitude_m': [], 'speed_mps': [], 'fuel_injected': [],
                       'retarder_power_w': [], **{f: [] for f in VEHICLE_EXTRA_FIELDS}}}
    for topic, t_ns, msg in bagio.read_messages(path):
        topic = topic.lstrip('/')
        t = bagio.stamp_ns(msg) / 1e9 if hasattr(msg, 'header') else t_ns / 1e9
        if topic == 'plant/state':
            rec = out['plant']
        elif topic == 'controller/command':
            rec = out['command']
        elif topic == 'controller/status':
            rec = out['status']
        elif topic == 'plant/external_variables':
            rec = out['external']
        elif topic == 'vehicle/state':
            rec = out['vehicle']
        else:
            continue
        rec['t_s'].append(t)
        for key in rec:
            if key != 't_s':
                rec[key].append(getattr(msg, key))
    for group in out.values():
        for key, values in group.items():
            if values and not isinstance(values[0], str):
                group[key] = np.asarray(values)
    return out


def controller_name(res: dict, path) -> str:
    names = [n for n in res['status']['controller'] if n] if res['status']['controller'] is not None else []
    if len(names):
        return str(names[-1])
    import pathlib
    return pathlib.Path(path).name.split('_')[0]


def summary_from_results(path, inputs=None, res=None) -> dict:
    """The run summary (aux_common.summary fields) computed from a results bag."""
    res = load_results(path) if res is None else res
    plant, veh = res['plant'], res['vehicle']
    if len(plant['t_s']) < 2:
        raise ValueError(f'{path}: the results bag holds {len(plant["t_s"])} plant states; need at least 2')
    dist = np.interp(plant['t_s'], veh['t_s'], veh['distance_m']) if len(veh['t_s']) else np.zeros(len(plant['t_s']))
    solves = [s for s, solved in zip(res['status']['solve_time_s'], res['status']['solved']) if solved]
    summary = summarize_run(plant['t_s'], dist, plant['coolant_temp_degc'], plant['soc'], plant['energy_from_engine_j'],
                            plant['fallback_active'], solves, inputs=inputs, **step_powers(plant, veh))
    summary.update(soc_corrected_energies(summary, float(plant['soc'][0]), float(plant['soc'][-1]), inputs or {}))
    return summary


# The headline energy of a run: SOC-corrected, physical ledger, with the cold-running friction (soc_correction)
HEADLINE = 'energy_headline_kwh'


def soc_correction(summary: dict, soc0: float, soc_end: float, buffer_capacity_j: float,
                   generator_efficiency: float) -> dict:
    """
    A run summary's energies corrected for the buffer's charge at the end (the keys to add to the summary).

    The engine energy that brings the buffer back to its initial charge, (soc0 - soc_end) E / eta, added to the
    physical and the paper's ledger and to the energy with the cold-running friction; ``soc_end`` beside them.
    With the cold-running group, ``energy_headline_kwh`` (HEADLINE): the SOC-corrected physical energy plus the
    engine's extra friction below its warm temperature, the figure the reports compare (doc/truck.md 17).
    """
    soc_fix_j = (soc0 - soc_end) * buffer_capacity_j / generator_efficiency
    out = {'soc_end': soc_end,
           'energy_from_engine_soc_corrected_kwh': summary['energy_from_engine_kwh'] + soc_fix_j / 3.6e6,
           'energy_from_engine_paper_soc_corrected_kwh': summary['energy_from_engine_paper_kwh'] + soc_fix_j / 3.6e6}
    if summary.get('cold_running'):
        cold = summary['cold_running']
        out['cold_running'] = {**cold, 'energy_soc_corrected_kwh':
                               out['energy_from_engine_soc_corrected_kwh'] + cold['extra_friction_kwh']}
        out[HEADLINE] = out['cold_running']['energy_soc_corrected_kwh']
    return out


def soc_corrected_energies(summary: dict, soc0: float, soc_end: float, inputs: dict) -> dict:
    """
    soc_correction of a run known by its stored inputs, as the in-process summary has it.

    E is the truth plant's buffer energy of the run's drive and electrical variant, eta the controller's generator
    efficiency for that variant, both from the inputs. {} when the inputs do not say enough (no settings, or the
    control model as the plant).
    """
    settings = inputs.get('settings') or {}
    eff = settings.get('generator_efficiency')
    variant = inputs.get('drive_variant')
    if variant is None and inputs.get('controller'):
        from aux_controller.factory import drive_variant
        try:
            variant = drive_variant(str(inputs['controller']))
        except (KeyError, ValueError):
            variant = None
    if not eff or variant is None or str(inputs.get('plant', '')).startswith('STAND-IN'):
        return {}
    from aux_plant.plant_params import load_plant_params
    electrical = inputs.get('electrical', settings.get('electrical')) or None
    capacity_j = load_plant_params(variant, electrical=electrical)['buffer.capacity_j']
    return soc_correction(summary, soc0, soc_end, capacity_j, eff)


def step_powers(plant: dict, veh: dict) -> dict:
    """
    Per-step aux power, fuel flag and braking power, aligned with the plant states (the physical ledger).

    A plant state stamped t_i reports the step [t_(i-1), t_i], driven by the vehicle sample of t_(i-1)
    (as the in-process loop's row i-1): row j gets the aux power of state j+1 and the vehicle's fuel
    flag and retarder power at t_j; the last row has no step after it. The road bag has no
    service-brake power, so the braking is the retarder's alone (as in-process on a road bag).
    Empty when the bag has no vehicle states.
    """
    t = np.asarray(plant['t_s'], dtype=float)
    if not len(veh['t_s']) or len(t) < 2:
        return {}
    aux = np.append(np.nan_to_num(np.asarray(plant['aux_power_from_engine_w'], dtype=float)[1:]), 0.0)
    idx = np.clip(np.searchsorted(veh['t_s'], t + 1e-6, side='right') - 1, 0, len(veh['t_s']) - 1)
    out = {'aux_power_w': aux, 'fuel_injected': np.asarray(veh['fuel_injected'], dtype=float)[idx],
           'braking_power_w': np.asarray(veh['retarder_power_w'], dtype=float)[idx]}
    speed = veh.get('engine_speed_rad_per_s')
    if speed is not None and len(speed) == len(veh['t_s']):
        from aux_truck.cold_running import summary_arguments
        out.update(summary_arguments(np.asarray(speed, dtype=float)[idx],
                                     np.asarray(plant['coolant_temp_degc'], dtype=float)))
    return out


def results_from_run(run: dict, name: str | None = None) -> dict:
    """
    The load_results arrays of an in-process run (aux_bringup.closed_loop.run_closed_loop).
    Without going through a bag: what write_run_bag would write and load_results read back.
    """
    c, o, road = run['series'], run['outputs'], run['road']
    t = np.asarray(c['time_s'], dtype=float)
    h = float(t[1] - t[0]) if len(t) > 1 else 1.0
    nan = np.array([np.nan])
    plant = {'t_s': np.concatenate([[t[0]], t + h])}
    for f in PLANT_FIELDS:
        first = {'coolant_temp_degc': run['initial_state'][0], 'soc': run['initial_state'][1],
                 'energy_from_engine_j': 0.0, 'fallback_active': False}.get(f, nan[0])
        plant[f] = np.concatenate([[first], np.asarray(o[f], dtype=float if f != 'fallback_active' else bool)])
    v = road.external.v
    return {'plant': plant,
            'command': {'t_s': t, 'pump_speed': c['command_u1'], 'fan_speed': c['command_u2'],
                        'generator_power': c['command_u3'],
                        'mode': list(run['modes'])},
            'status': {key: [s[key] for s in run['statuses']] for key in
                       ('solve_time_s', 'success', 'solved', 'fallback_active', 'fallback_reason', 'predicted_cost_j',
                        'solver', 'controller')} | {'t_s': t},
            'external': {'t_s': t, 'fuel_injected': c['delta'] > 0.5, 'v1_heat_to_coolant_w': v[:, 0],
                         'v3_vehicle_speed_mps': v[:, 2]},
            'vehicle': {'t_s': t, 'distance_m': road.distance_m, 'altitude_m': np.asarray(road.trace.altitude_m),
                        'speed_mps': np.asarray(road.trace.speed_mps), 'fuel_injected': c['delta'] > 0.5,
                        'retarder_power_w': np.asarray(road.trace.retarder_power_w),
                        **{f: np.asarray(getattr(road.trace, f), dtype=float) for f in VEHICLE_EXTRA_FIELDS}},
            'name': name or run['summary']['inputs']['controller']}


def software_version() -> str:
    """``git describe`` of the source tree when it is a git checkout, else the installed package version."""
    import pathlib
    import subprocess
    here = pathlib.Path(__file__).resolve().parent
    try:
        out = subprocess.run(['git', 'describe', '--always', '--dirty', '--tags'], cwd=here, capture_output=True,
                             text=True, timeout=10)
        if out.returncode == 0 and out.stdout.strip():
            return out.stdout.strip()
    except (OSError, subprocess.SubprocessError):
        pass
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version('aux_bringup')
    except PackageNotFoundError:
        return 'unknown'


def run_provenance(road_bag=None, route=None) -> dict:
    """What a summary names besides the figures: the route (name, length), the software version."""
    if route is None and road_bag is not None:
        from aux_common.road_bag import read_route_profile
        route = read_route_profile(road_bag)
    out = {'software_version': software_version()}
    if route is not None:
        out.update(route=route.name, route_length_km=float(route.distance_m[-1] - route.distance_m[0]) / 1e3)
    return out


RUN_INPUTS_KEY = 'aux_stack.run_inputs'   # the results bag's custom_data entry with the run's inputs (JSON)


def store_run_inputs(bag, inputs: dict) -> None:
    """Keep a run's inputs (route, length, settings, software version) in its results bag's metadata."""
    import json
    bagio.set_custom_data(bag, {RUN_INPUTS_KEY: json.dumps(inputs, default=float)})


def stored_run_inputs(bag) -> dict:
    """The inputs store_run_inputs kept with a results bag ({} for a bag recorded otherwise)."""
    import json
    text = bagio.custom_data(bag).get(RUN_INPUTS_KEY)
    if not text:
        return {}
    try:
        out = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f'{bag}/metadata.yaml: custom_data {RUN_INPUTS_KEY} is not JSON ({exc})') from None
    return out if isinstance(out, dict) else {}


MECHANICAL_DRIVES = ('mechanical pump at engine speed, viscous-clutch fan and wax thermostat, '
                     'generator under its voltage regulator')


# A run whose optimal controller drove more than this share of the route on its fallback after late solves
# gets a note (run_route prints it on stderr and keeps it in the summary).
LATE_FALLBACK_NOTE_SHARE = 0.05


def late_fallback_note(summary: dict, fallback_reasons, step_s: float, time_budget_s: float) -> str:
    """
    One line when late solves handed a large share of the route to the fallback ('' otherwise).

    ``fallback_reasons``: the controller's fallback reason per step ('' while the plan drives). A solve
    later than the wall-time budget is a property of the machine's load, not of the
    controller: the figures are then partly the rule-based fallback's.
    """
    duration = float(summary.get('duration_s') or 0.0)
    late_s = step_s * sum(1 for r in fallback_reasons if str(r).startswith('solve late'))
    if duration <= 0.0 or late_s <= LATE_FALLBACK_NOTE_SHARE * duration:
        return ''
    share = 100 * late_s / duration
    return (f'the optimal controller drove {late_s:.0f} s of the {duration:.0f} s route ({share:.0f} %) '
            f'on its rule-based fallback after solves later than the {time_budget_s:g} s budget, so these figures are '
            "partly the fallback's; on a loaded machine pass --time-budget-s 30 for the plan's own "
            '(doc/controller.md, section 7)')


def limits_note(res: dict, summary: dict, controller: str) -> str:
    """
    One paragraph on the time a run spent outside the coolant and SOC limits ('' when none).

    Says how long on which side, and what the cooling did meanwhile (thermostat opening, fan clutch
    engagement, pump and fan speed, heat into the coolant against heat out of the radiator, the
    road's grade, engine speed, heat from the retarder and from combustion), from the run's own
    arrays (load_results or results_from_run). For the traditional truck it says why: its drives
    turn with the engine and cannot cool harder.
    """
    out = summary.get('time_outside_s') or {}
    lim = summary.get('limits') or {}
    if not out or summary.get('constraint_violation_s', 0.0) <= 0.0:
        return ''
    parts = []
    names = {'coolant_above_max': ('above the coolant maximum', f"{lim.get('coolant_max_degc', float('nan')):g} degC"),
             'coolant_below_min': ('below the coolant minimum', f"{lim.get('coolant_min_degc', float('nan')):g} degC"),
             'soc_below_min': ('below the SOC minimum', f"{lim.get('soc_min', float('nan')):g}"),
             'soc_above_max': ('above the SOC maximum', f"{lim.get('soc_max', float('nan')):g}")}
    for key, (words, value) in names.items():
        if out.get(key, 0.0) > 0.0:
            parts.append(f'{out[key]:.0f} s {words} {value}')
    text = f'{controller}: ' + ', '.join(parts) + f" (coolant peak {summary['coolant_temp_c']['max']:.1f} degC)"
    p = res['plant']
    temp = np.asarray(p['coolant_temp_degc'], dtype=float)
    hot = temp > lim.get('coolant_max_degc', np.inf) + 0.05
    if hot.any():
        def mean(group, field, where, scale=1.0):
            values = np.asarray(group.get(field, []), dtype=float)
            return float(np.nanmean(values[where]) * scale) if values.size == where.size and \
                np.isfinite(values[where]).any() else float('nan')
        clutch = mean(p, 'fan_clutch_engagement', hot, 100.0)   # NaN for an electric fan: no clutch to report
        facts = [f'pump {mean(p, "pump_speed", hot):.2f} and fan {mean(p, "fan_speed", hot):.2f} of full speed',
                 f'thermostat {mean(p, "thermostat_opening", hot, 100.0):.0f} % open',
                 *([f'fan clutch {clutch:.0f} % engaged'] if np.isfinite(clutch) else []),
                 f'{mean(p, "heat_to_coolant_w", hot, 1e-3):.0f} kW into the coolant against '
                 f'{mean(p, "radiator_heat_w", hot, 1e-3):.0f} kW out of the radiator']
        veh = res['vehicle']
        braking = False
        if len(veh['t_s']) > 1:
            t = np.asarray(p['t_s'], dtype=float)
            # a plant state stamped t reports the step driven by the vehicle sample before it
            idx = np.clip(np.searchsorted(veh['t_s'], t[hot], side='left') - 1, 0, len(veh['t_s']) - 1)
            sel = np.zeros(len(veh['t_s']), dtype=bool)
            sel[idx] = True
            retarder_kw = mean(veh, 'retarder_heat_w', sel, 1e-3)
            engine_kw = mean(veh, 'engine_heat_to_coolant_w', sel, 1e-3)
            braking = retarder_kw > engine_kw
            facts.append(f'grade {mean(veh, "grade", sel, 100.0):+.1f} %, engine '
                         f'{mean(veh, "engine_speed_rad_per_s", sel, 30.0 / np.pi):.0f} rpm, fuel injected '
                         f'{mean(veh, "fuel_injected", sel, 100.0):.0f} % of the time, heat from the retarder '
                         f'{retarder_kw:.0f} kW and from combustion {engine_kw:.0f} kW')
            km = np.interp(t[hot], veh['t_s'], veh['distance_m']) / 1e3
            facts.append(f'between km {km.min():.0f} and {km.max():.0f}')
        text += '; meanwhile (means over those seconds) ' + ', '.join(facts)
        if controller == 'traditional':
            where = ('on the steep descents, where the retarder brakes the truck and puts its heat into the coolant'
                     if braking else 'under full load on the climbs')
            text += ('. This is the reference truck (' + MECHANICAL_DRIVES + '): ' + where + ', its pump and fan '
                     'turn with the engine, the thermostat is open and the fan clutch engaged, so it cannot cool '
                     'harder; electric pump and fan can run at full speed there. The limits bind the controllers, '
                     'not the reference')
    text += '.'
    return text
