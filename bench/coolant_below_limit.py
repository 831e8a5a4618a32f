"""
Where along a closed-loop run the coolant falls below its lower limit, and whether any command could have held it.

    python bench/coolant_below_limit.py --bag B --series RUN.npz [RUN.npz ...] [--lead-s 600] [--hold-from-km KM]
        [--json F]

RUN.npz: ``bench/bench_disturbed_loop.py --series`` of a run on the road bag B (doc/predictor.md, section 8). For each
stretch below ``coolant_min_degc`` (70 degC): its time, distance, the road (speed, grade, fuel), and the means over it
of the engine's heat into the coolant, the radiator's heat, the coolant flow against its floor, the radiator flow
(as a share of the pump's full flow: the commanded u1 of the electric variant, doc/plant.md), the fan and the ambient.
At the point where the coolant enters the stretch: the heat balance of the coolant and the radiator's heat at the same
state with u1 at the controller's least (``pump_min``) and at 0, the fan at ``fan_min``. Then the truth plant is driven
again, to the stretch's end, with the most heat-keeping commands the controller may give (u1 = pump_min, fan =
fan_min) from the run's state ``--lead-s`` before the stretch and from its entry, and with u1 = 0 (all of the pump's
flow through the bypass, below the controller's bound) from its entry: if the coolant still falls below the limit
with u1 = pump_min from before the stretch, no plan within the controller's bounds could have held it.
``--hold-from-km``: one more such run with u1 = pump_min, from where the drive reaches that distance (a
disturbance's start). ``min_commands_since_s``: since when the run itself held u1 and the fan at their least
without a break (to within 0.0005 and 0.005).
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np


def _stretches(below: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) index pairs of the runs of True."""
    edges = np.diff(np.concatenate([[0], below.astype(int), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))


def _plant_at(plant, z, k: int):
    """The plant's thermal state set to the run's state at the start of step k (the end of step k - 1)."""
    plant.reset(float(z['out_coolant_temp_degc'][k - 1]), float(z['out_soc'][k - 1]),
                float(z['out_ambient_temp_degc'][k - 1]))
    plant.x[1] = z['out_engine_block_temp_degc'][k - 1]
    plant.x[2] = z['out_retarder_temp_degc'][k - 1]
    plant.x[3] = z['out_radiator_temp_degc'][k - 1]
    return plant


def _hold(plant, z, road, k0: int, k1: int, u1: float, u2: float, limit_degc: float, max_degc: float) -> dict:
    """Drive the plant from step k0 to k1 with (u1, u2, generator 0) held; the coolant's range and time outside."""
    _plant_at(plant, z, k0)
    temps = np.array([plant.step(1.0, road.sample(k), (u1, u2, 0.0)).coolant_temp_degc for k in range(k0, k1)])
    return {'u1': u1, 'fan': u2, 'coolant_min_degc': float(temps.min()), 'coolant_max_degc': float(temps.max()),
            'below_limit_s': int(np.sum(temps < limit_degc)), 'above_limit_s': int(np.sum(temps > max_degc))}


def analyse(bag: str, series_path: str, lead_s: float = 600.0, hold_from_km: float | None = None) -> dict:
    from aux_bringup.closed_loop import read_road
    from aux_controller.factory import load_settings
    from aux_plant import cooling
    from aux_plant.plant import Plant
    from aux_plant.plant_params import load_plant_params
    settings = load_settings(None)
    p = settings.problem
    if p.step_s != 1.0:
        raise ValueError(f'the controller step is {p.step_s} s: this check assumes the 1 s grid of the series')
    z = dict(np.load(series_path))
    road = read_road(bag, p.step_s)
    if len(road) != len(z['coolant_temp_degc']):
        raise ValueError(f'{series_path}: {len(z["coolant_temp_degc"])} steps, the bag {bag} {len(road)}')
    plant = Plant(load_plant_params('electric', electrical=settings.problem.electrical or None))
    cm = plant.cooling
    out_full = np.asarray(cm.outputs(plant.x, _inputs(plant, road, 0, 1.0, 1.0))).ravel()
    m_full = float(out_full[cooling.OUT['radiator_coolant_flow_kg_per_s']])   # u1 = 1: all of the full flow
    temp = z['out_coolant_temp_degc']
    limit = p.coolant_min_degc
    trace = road.trace
    km = np.asarray(road.distance_m) / 1e3
    at_min = ((z['out_radiator_coolant_flow_kg_per_s'] / m_full <= p.pump_min + 5e-4)
              & (z['out_fan_speed'] <= p.fan_min + 5e-3))
    rows = []
    for a, b in _stretches(temp < limit):
        sl = slice(a, b)
        entry = {}
        _plant_at(plant, z, int(a))
        for name, (u1, u2) in (('u1_min_fan_min', (p.pump_min, p.fan_min)), ('u1_zero_fan_min', (0.0, p.fan_min))):
            o = np.asarray(cm.outputs(plant.x, _inputs(plant, road, int(a), u1, u2))).ravel()
            entry[f'radiator_heat_w_{name}'] = float(o[cooling.OUT['radiator_heat_w']])
        entry.update({
            'time_s': float(a), 'distance_km': float(km[a]), 'coolant_degc': float(temp[a]),
            'engine_heat_to_coolant_w': float(trace.engine_heat_to_coolant_w[a]),
            'heat_into_coolant_w': float(z['out_heat_to_coolant_w'][a]),
            'radiator_heat_w': float(z['out_radiator_heat_w'][a]),
            'coolant_flow_kg_per_s': float(z['out_coolant_flow_kg_per_s'][a]),
            'flow_floor_kg_per_s': float(z['out_coolant_flow_floor_kg_per_s'][a]),
            'radiator_flow_kg_per_s': float(z['out_radiator_coolant_flow_kg_per_s'][a]),
            'radiator_share_u1': float(z['out_radiator_coolant_flow_kg_per_s'][a]) / m_full,
            'fan': float(z['out_fan_speed'][a]), 'air_flow_kg_per_s': float(z['out_air_flow_kg_per_s'][a]),
            'ambient_degc': float(z['out_ambient_temp_degc'][a]), 'speed_kmh': float(trace.speed_mps[a]) * 3.6,
            'engine_speed_rpm': float(trace.engine_speed_rad_per_s[a]) * 30 / np.pi,
            'fuel_injected': bool(trace.fuel_injected[a] > 0.5)})
        k0, k1 = max(1, int(a - lead_s)), int(b)
        held = [dict(_hold(plant, z, road, k, k1, u1, p.fan_min, limit, p.coolant_max_degc), from_s=float(k))
                for k, u1 in ((k0, p.pump_min), (int(a), p.pump_min), (int(a), 0.0))]
        if hold_from_km is not None:
            k = max(1, int(np.searchsorted(km, hold_from_km)))
            if k < a:
                held.append(dict(_hold(plant, z, road, k, k1, p.pump_min, p.fan_min, limit, p.coolant_max_degc),
                                 from_s=float(k)))
        since = int(a)
        while since > 0 and at_min[since - 1]:
            since -= 1
        rows.append({
            'from_s': float(a), 'to_s': float(b), 'duration_s': float(b - a),
            'from_km': float(km[a]), 'to_km': float(km[b - 1]), 'coolant_min_degc': float(temp[sl].min()),
            'speed_kmh_mean': float(np.mean(trace.speed_mps[sl])) * 3.6,
            'grade_mean': float(np.mean(trace.grade[sl])), 'fuel_share': float(np.mean(trace.fuel_injected[sl] > 0.5)),
            'engine_heat_to_coolant_w_mean': float(np.mean(trace.engine_heat_to_coolant_w[sl])),
            'heat_into_coolant_w_mean': float(np.mean(z['out_heat_to_coolant_w'][sl])),
            'radiator_heat_w_mean': float(np.mean(z['out_radiator_heat_w'][sl])),
            'coolant_flow_kg_per_s_mean': float(np.mean(z['out_coolant_flow_kg_per_s'][sl])),
            'flow_floor_kg_per_s_mean': float(np.mean(z['out_coolant_flow_floor_kg_per_s'][sl])),
            'radiator_share_u1_mean': float(np.mean(z['out_radiator_coolant_flow_kg_per_s'][sl])) / m_full,
            'fan_mean': float(np.mean(z['out_fan_speed'][sl])),
            'ambient_degc_mean': float(np.mean(z['out_ambient_temp_degc'][sl])),
            'entry': entry, 'min_commands_since_s': float(since), 'min_commands_since_km': float(km[since]),
            'coolant_at_min_commands_since_degc': float(temp[since - 1]) if since > 0 else None,
            'held_to_s': float(k1), 'held': held,
        })
    return {'series': series_path, 'bag': bag, 'limit_degc': limit, 'below_s': int(np.sum(temp < limit)),
            'pump_full_flow_kg_per_s': m_full, 'pump_min': p.pump_min, 'fan_min': p.fan_min, 'stretches': rows}


def _inputs(plant, road, k: int, u1: float, u2: float) -> np.ndarray:
    return plant.cooling_inputs(road.sample(k), (u1, u2, 0.0))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--bag', required=True)
    ap.add_argument('--series', nargs='+', required=True, metavar='RUN.npz')
    ap.add_argument('--lead-s', type=float, default=600.0,
                    help='the held commands start this long before each stretch [s] (default 600, the horizon)')
    ap.add_argument('--hold-from-km', type=float, default=None,
                    help='also hold u1 = pump_min from where the drive reaches this distance [km]')
    ap.add_argument('--json', default=None)
    args = ap.parse_args(argv)
    try:
        result = [analyse(args.bag, s, args.lead_s, args.hold_from_km) for s in args.series]
    except (ValueError, OSError, KeyError) as exc:
        print(f'coolant_below_limit: error: {exc}', file=sys.stderr)
        return 2
    text = json.dumps(result, indent=2)
    if args.json:
        with open(args.json, 'w') as f:
            f.write(text)
    print(text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
