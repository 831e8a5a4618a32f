"""
The truck against VECTO's official declaration results for the generic class-5 tractor.

``Class5_Tractor_DECL.vsum`` (in ``aux_truck/data/vecto_class5_tractor/``) holds VECTO's fuel
consumption of that tractor on the Long Haul (VECTO 3.3.9 cycle, 100.185 km) and Regional Delivery
(2015 cycle, 25.836 km) missions at 0, reference and full payload. :func:`crosscheck` drives the
same cycles with the same truck (``load_vehicle('vecto_class5_tractor')`` at the vsum's mass),
VECTO's declaration driver (``driver='vecto'``) and the job's auxiliaries (their declared crank
power in the forward simulation and in the fuel), and puts our l/100 km beside VECTO's. The
method, the figures and the differences that remain: doc/truck.md ("Cross-check against VECTO").
"""
from __future__ import annotations

import csv
import dataclasses

import numpy as np

from aux_truck.audit import engine_fuel_kg_per_s, vehicle_energy_balance
from aux_truck.routes import load_route
from aux_truck.simulation import simulate_route
from aux_truck.vehicle import CLASS5_DIR, load_vehicle, vehicle_auxiliaries_w

VSUM_PATH = CLASS5_DIR / 'Class5_Tractor_DECL.vsum'
# vsum cycle -> (bundled route, mission)
CYCLES = {'LongHaul': ('vecto339_long_haul', 'long_haul'),
          'RegionalDelivery': ('vecto_regional_delivery', 'regional_delivery')}
TOLERANCE = 0.05   # the band the cross-check holds (tests: src/aux_truck/test/test_vecto_class5.py)


def read_vsum(path=VSUM_PATH) -> list[dict]:
    """The vsum's result rows, numbers as floats (column names as VECTO writes them)."""
    with open(path, encoding='utf-8-sig', newline='') as fh:
        rows = list(csv.reader(fh))
    header = [h.strip() for h in rows[0]]
    out = []
    for row in rows[1:]:
        if len(row) != len(header):
            continue
        rec = {}
        for name, cell in zip(header, row):
            try:
                rec[name] = float(cell)
            except ValueError:
                rec[name] = cell.strip()
        out.append(rec)
    return out


def _loading_name(loading_kg: float, mission: str) -> str:
    if loading_kg == 0.0:
        return 'empty'
    from aux_truck import declaration as decl
    seg = decl.segment('Tractor', '4x2', 18.0)
    low, ref = seg.payload_kg[mission]
    if abs(loading_kg - ref) < 1.0:
        return 'reference'
    return 'full' if loading_kg > ref else 'low'


def crosscheck_case(row: dict) -> dict:
    """One vsum row driven by our truck: our figures beside VECTO's."""
    route_name, mission = CYCLES[row['Cycle [-]'].replace('.vdri', '')]
    base = load_vehicle('vecto_class5_tractor')
    mass_kg = row['Mass [kg]'] + row['Loading [kg]']
    veh = base.at_mass(mass_kg, mission)
    aux = vehicle_auxiliaries_w('vecto_class5_tractor', mission)
    aux_w = float(sum(aux.values()))
    trace = simulate_route(load_route(route_name), veh, driver='vecto', aux_power_w=aux_w)
    dt = trace.dt_s
    aux_series = np.full(len(trace), aux_w)
    fuel_kg = float(np.sum(engine_fuel_kg_per_s(veh, trace, aux_series)) * dt)
    distance_km = float(trace.distance_m[-1] - trace.distance_m[0] + trace.speed_mps[-1] * dt) / 1e3
    ours = fuel_kg / veh.fuel_density_kg_per_l / distance_km * 100.0
    vecto = row['FC-Final [l/100km]']
    balance = vehicle_energy_balance(trace, veh)   # the road-side terms (independent of the auxiliaries)
    kwh = 1.0 / 3.6e6
    positive_kwh = float(np.sum(np.maximum(trace.engine_torque_nm * trace.engine_speed_rad_per_s + aux_series, 0.0)
                                * (trace.fuel_injected > 0)) * dt) * kwh
    return {
        'cycle': row['Cycle [-]'].replace('.vdri', ''), 'route': route_name, 'mission': mission,
        'loading': _loading_name(row['Loading [kg]'], mission), 'payload_kg': row['Loading [kg]'],
        'gross_mass_kg': mass_kg, 'rolling_resistance': veh.rolling_resistance, 'aux_power_w': aux_w,
        'vecto_l_per_100km': vecto, 'ours_l_per_100km': ours, 'difference': ours / vecto - 1.0,
        'vecto_time_s': row['time [s]'], 'ours_time_s': float(len(trace) * dt),
        'vecto_speed_kmh': row['speed [km/h]'], 'ours_speed_kmh': distance_km / (len(trace) * dt) * 3600.0,
        'vecto_positive_work_kwh': row['E_fcmap_pos [kWh]'], 'ours_positive_work_kwh': positive_kwh,
        'vecto_brake_kwh': row['E_brake [kWh]'] + row['E_ret_loss [kWh]'],
        'ours_brake_kwh': (balance['service_brakes_j'] + balance['retarder_j']) * kwh,
        'vecto_air_kwh': row['E_air [kWh]'], 'ours_air_kwh': balance['air_j'] * kwh,
        'vecto_roll_kwh': row['E_roll [kWh]'], 'ours_roll_kwh': balance['rolling_j'] * kwh,
        'vecto_driveline_loss_kwh': row['E_gbx_axl_loss [kWh]'],
        'ours_driveline_loss_kwh': balance['driveline_losses_j'] * kwh,
    }


def crosscheck(rows: list[dict] | None = None) -> list[dict]:
    """Every row of the vsum (Long Haul and Regional Delivery at 0 / reference / full payload)."""
    return [crosscheck_case(r) for r in (rows if rows is not None else read_vsum())]


def baseline_case(row: dict) -> dict:
    """The starting point: the generic 40 t truck, the paper's driver, no auxiliaries, at the vsum's mass."""
    route_name, _ = CYCLES[row['Cycle [-]'].replace('.vdri', '')]
    veh = dataclasses.replace(load_vehicle(), mass_kg=row['Mass [kg]'] + row['Loading [kg]'])
    trace = simulate_route(load_route(route_name), veh)
    fuel_kg = float(np.sum(trace.fuel_rate_kg_per_s) * trace.dt_s)
    distance_km = float(trace.distance_m[-1] - trace.distance_m[0]) / 1e3
    return {'baseline_l_per_100km': fuel_kg / veh.fuel_density_kg_per_l / distance_km * 100.0}


def table_markdown(results: list[dict], baselines: list[dict] | None = None) -> str:
    """The cross-check as a Markdown table."""
    head = ('| cycle | loading | gross mass [t] | VECTO [l/100 km] | ours [l/100 km] | difference | '
            'time VECTO / ours [s] | positive work VECTO / ours [kWh] | brakes VECTO / ours [kWh] |')
    sep = '|---|---|---:|---:|---:|---:|---:|---:|---:|'
    if baselines is not None:
        head += ' generic truck, paper driver, no aux [l/100 km] |'
        sep += '---:|'
    lines = [head, sep]
    for k, r in enumerate(results):
        line = (f"| {r['cycle']} | {r['loading']} | {r['gross_mass_kg'] / 1e3:.1f} | {r['vecto_l_per_100km']:.2f} | "
                f"{r['ours_l_per_100km']:.2f} | {100 * r['difference']:+.1f} % | "
                f"{r['vecto_time_s']:.0f} / {r['ours_time_s']:.0f} | "
                f"{r['vecto_positive_work_kwh']:.1f} / {r['ours_positive_work_kwh']:.1f} | "
                f"{r['vecto_brake_kwh']:.1f} / {r['ours_brake_kwh']:.1f} |")
        if baselines is not None:
            line += f" {baselines[k]['baseline_l_per_100km']:.2f} |"
        lines.append(line)
    return '\n'.join(lines)
