"""
The fuel audit of the paper's section 2.2 (Figure 4, Table 1).

Forward simulation of the auxiliaries over a vehicle trace, backward (inverse) simulation of the
engine: the engine gives the trace's traction torque plus the auxiliary torque P_aux / omega_engine,
its fuel from the fuel map; a reference engine gives the traction torque alone. With F_aux and F_0
the fuel with and without the auxiliary, and d the distance:

    P_aux = mean crank power,   f_aux = (F_aux - F_0) / d,   r_aux = (F_aux - F_0) / F_0.

Where the trace has the fuel cut the auxiliaries are driven from the braking and cost no fuel. Per
auxiliary the other six are absent; the total has all seven at once. The method: doc/truck.md.
"""
from __future__ import annotations

import numpy as np

from aux_common.signals import Route, VehicleTrace
from aux_common.units import G_MPS2
from aux_truck.auxiliaries import AUX_NAMES, auxiliary_powers_w
from aux_truck.powertrain import driveline_losses_w
from aux_truck.routes import load_route
from aux_truck.simulation import simulate_route
from aux_truck.vehicle import load_vehicle, VehicleParams

AUX_SET_CHOICES = ('new', 'old', 'vecto', 'both')


class AuditError(ValueError):
    """Audit input that cannot be used."""


def engine_fuel_kg_per_s(vehicle: VehicleParams, trace: VehicleTrace, aux_power_w=None) -> np.ndarray:
    """
    Backward engine model: fuel rate for the trace's traction torque plus an auxiliary load [kg/s].

    Fuel from the map where fuel is injected, 0 where the trace has it cut (the auxiliaries are then
    driven from the braking). Beyond the full-load curve (full-throttle climbs, where the map ends)
    the map is extended linearly in torque with its slope over the last 100 N m, so an auxiliary
    never looks free at full load; the reference engine (``aux_power_w=None``) uses the same
    extension, so the difference is the auxiliary's alone.
    """
    w = trace.engine_speed_rad_per_s
    torque = np.asarray(trace.engine_torque_nm, dtype=float)
    if aux_power_w is not None:
        torque = torque + np.asarray(aux_power_w, dtype=float) / w
    fuel = vehicle.fuel_rate_kg_per_s(w, torque)
    t_full = vehicle.full_load_torque(w)
    over = np.maximum(torque - t_full, 0.0)
    if np.any(over > 0.0):
        slope = (vehicle.fuel_rate_kg_per_s(w, t_full) - vehicle.fuel_rate_kg_per_s(w, t_full - 100.0)) / 100.0
        fuel = fuel + over * slope
    return np.where(trace.fuel_injected > 0, fuel, 0.0)


def trace_distance_m(trace: VehicleTrace) -> float:
    return float(trace.distance_m[-1] - trace.distance_m[0])


def vehicle_energy_balance(trace: VehicleTrace, vehicle: VehicleParams | None = None) -> dict:
    """
    Energy balance of the vehicle over a trace [J]: engine work = road + braking + driveline losses.

    Each side is computed on its own. The engine side is the time integral of the trace's engine
    torque x engine speed (the simulation's engine, without auxiliaries). The road side is rebuilt
    from the motion and the route: kinetic energy change (effective mass), potential energy from the
    altitude of the route at the first and last position (not the step grades the simulation used),
    rolling and air resistance over the distance of each step, retarder and service-brake energy;
    the driveline losses are recomputed from gear and torque with the VECTO loss maps. A wrong or
    missing term leaves a residual: 1 % of rolling resistance is about 4e-3 of the engine work on
    koblenz_trier, against a residual of about 1e-4 (doc/truck.md). Returns every term, the residual
    and the residual relative to the positive engine work.
    """
    veh = vehicle or load_vehicle()
    dt = trace.dt_s
    engine_j = float(np.sum(trace.engine_torque_nm * trace.engine_speed_rad_per_s) * dt)
    v_end = trace.speed_mps[-1] + trace.acceleration_mps2[-1] * dt
    kinetic_j = 0.5 * veh.effective_mass_kg * (max(v_end, 0.0) ** 2 - trace.speed_mps[0] ** 2)
    v_mean = np.maximum(trace.speed_mps + 0.5 * trace.acceleration_mps2 * dt, 0.0)
    ds = v_mean * dt
    angle = np.arctan(trace.grade)
    potential_j = veh.mass_kg * G_MPS2 * float(trace.altitude_m[-1] - trace.altitude_m[0])
    rolling_j = float(np.sum(veh.mass_kg * G_MPS2 * veh.rolling_resistance * np.cos(angle) * ds))
    air_j = float(np.sum(0.5 * veh.air_density_kg_per_m3 * veh.cda_at(trace.speed_mps) * trace.speed_mps ** 2 * ds))
    retarder_j = float(np.sum(trace.retarder_power_w) * dt)
    brake_j = float(np.sum(trace.brake_power_w) * dt)
    losses_j = float(np.sum(driveline_losses_w(veh, trace)) * dt)
    road_j = kinetic_j + potential_j + rolling_j + air_j
    residual = engine_j - (road_j + retarder_j + brake_j + losses_j)
    positive = float(np.sum(np.maximum(trace.engine_torque_nm, 0.0) * trace.engine_speed_rad_per_s) * dt)
    return {
        'engine_work_j': engine_j, 'road_j': road_j, 'driveline_losses_j': losses_j,
        'kinetic_j': kinetic_j, 'potential_j': potential_j, 'rolling_j': rolling_j, 'air_j': air_j,
        'retarder_j': retarder_j, 'service_brakes_j': brake_j,
        'residual_j': residual, 'relative_error': abs(residual) / positive,
    }


def marginal_fuel_kg_per_j(vehicle: VehicleParams, trace: VehicleTrace, step_nm: float = 20.0) -> np.ndarray:
    """
    The engine's marginal fuel per unit of crank work at each step [kg/J], 0 where the fuel is cut.

    Central difference of the fuel map over +-step_nm at the trace's operating point, divided by
    the engine speed: d(mdot)/dT / omega.
    """
    w = trace.engine_speed_rad_per_s
    t = np.asarray(trace.engine_torque_nm, dtype=float)
    up = engine_fuel_kg_per_s(vehicle, trace, np.full(len(trace), step_nm) * w)
    down = vehicle.fuel_rate_kg_per_s(w, np.maximum(t - step_nm, vehicle.drag_torque(w) + 1e-3))
    down = np.where(t - step_nm > vehicle.drag_torque(w), down, engine_fuel_kg_per_s(vehicle, trace))
    span = np.where(t - step_nm > vehicle.drag_torque(w), 2.0 * step_nm, step_nm)
    slope = (up - down) / span / w
    return np.where(trace.fuel_injected > 0, np.maximum(slope, 0.0), 0.0)


def aux_fuel_balance(trace: VehicleTrace, aux_power_w, vehicle: VehicleParams | None = None) -> dict:
    """
    The auxiliaries' fuel two ways [kg].

    Backward engine runs with and without them, against the auxiliary work weighted with the
    engine's marginal fuel per step (:func:`marginal_fuel_kg_per_j`).
    The two agree to the curvature of the fuel map over the auxiliary torque (about 1 % for 10 kW);
    an auxiliary counted twice, or charged while the fuel is cut, leaves a residual of its own size.
    Also returns the auxiliary work, the share of it done in fuel cut-off, the time share in cut-off
    and the fuel per auxiliary work [g/kWh] (the figures Table 1 has to be read against).
    """
    veh = vehicle or load_vehicle()
    dt = trace.dt_s
    p = np.broadcast_to(np.asarray(aux_power_w, dtype=float), (len(trace),))
    difference_kg = float(np.sum(engine_fuel_kg_per_s(veh, trace, p) - engine_fuel_kg_per_s(veh, trace)) * dt)
    marginal_kg = float(np.sum(marginal_fuel_kg_per_j(veh, trace) * p) * dt)
    work_j = float(np.sum(p) * dt)
    cut = trace.fuel_injected == 0
    return {
        'difference_kg': difference_kg, 'marginal_kg': marginal_kg,
        'relative_error': abs(difference_kg - marginal_kg) / max(marginal_kg, 1e-12),
        'aux_work_kwh': work_j / 3.6e6,
        'aux_work_in_cutoff_share': float(np.sum(p[cut]) * dt) / work_j if work_j > 0.0 else 0.0,
        'cutoff_time_share': float(np.mean(cut)),
        'g_per_kwh': 1e3 * difference_kg / (work_j / 3.6e6) if work_j > 0.0 else float('nan'),
    }


def audit_trace(trace: VehicleTrace, aux_set: str, vehicle: VehicleParams | None = None,
                route_name: str | None = None) -> dict:
    """Table-1 figures of one trace and one auxiliary set, as ``audit --json`` writes them (doc/truck.md)."""
    veh = vehicle or load_vehicle()
    dt = trace.dt_s
    distance_m = trace_distance_m(trace)
    if distance_m <= 0.0:
        raise AuditError(f'trace {trace.route_name}: no distance travelled')
    powers = auxiliary_powers_w(trace, aux_set)
    f0 = float(np.sum(engine_fuel_kg_per_s(veh, trace)) * dt)
    l_per_100km = 1e5 / distance_m / veh.fuel_density_kg_per_l

    def measures(p):
        f_aux = float(np.sum(engine_fuel_kg_per_s(veh, trace, p)) * dt)
        return {'mean_power_kw': float(np.mean(p)) / 1e3,
                'fuel_l_per_100km': (f_aux - f0) * l_per_100km,
                'r_aux_percent': 100.0 * (f_aux - f0) / f0}, f_aux

    per = {name: measures(powers[name])[0] for name in AUX_NAMES}
    total_power = sum(powers.values())
    total, f_all = measures(total_power)
    return {
        'route': route_name or trace.route_name,
        'aux_set': str(aux_set),
        'distance_km': distance_m / 1e3,
        'duration_s': float(len(trace) * dt),
        'fuel_l_per_100km': f_all * l_per_100km,
        'mean_aux_power_kw': total['mean_power_kw'],
        'aux_fuel_l_per_100km': total['fuel_l_per_100km'],
        'r_aux_percent': total['r_aux_percent'],
        'per_auxiliary': per,
    }


# The paper's Table 1 (P_aux [kW], f_aux [l/100 km], r_aux [%]) and its per-auxiliary r_aux ranges
# (section 2.3), for the side-by-side comparison (doc/truck.md).
PAPER_TABLE1 = {('koblenz_trier', 'new'): (8.79, 1.59, 4.66), ('koblenz_trier', 'old'): (10.67, 2.03, 5.98),
                ('sodertalje_gothenburg', 'new'): (8.36, 1.79, 5.62),
                ('sodertalje_gothenburg', 'old'): (10.51, 2.32, 7.31)}
PAPER_SHARE_RANGE_PERCENT = {'koblenz_trier': (0.40, 1.40), 'sodertalje_gothenburg': (0.45, 1.7)}


def paper_comparison(trace: VehicleTrace, result: dict, vehicle: VehicleParams | None = None) -> dict:
    """
    One audit result beside the paper's Table 1 row: deviations, g/kWh and fuel cut-off shares.

    The paper gives no mean speed; its implied fuel per auxiliary work is computed at this trace's
    mean speed: g/kWh = f_aux rho v / (100 P_aux). Also lists the auxiliaries whose r_aux lies
    outside the paper's range for the route. Routes and sets the paper does not have give None.
    """
    veh = vehicle or load_vehicle()
    paper = PAPER_TABLE1.get((result['route'], result['aux_set']))
    if paper is None:
        return None
    p_aux = sum(auxiliary_powers_w(trace, result['aux_set']).values())
    bal = aux_fuel_balance(trace, p_aux, veh)
    speed_kmh = result['distance_km'] / (result['duration_s'] / 3600.0)
    rho_g_per_l = veh.fuel_density_kg_per_l * 1e3
    lo, hi = PAPER_SHARE_RANGE_PERCENT[result['route']]
    outside = {n: v['r_aux_percent'] for n, v in result['per_auxiliary'].items() if not lo <= v['r_aux_percent'] <= hi}
    ours = (result['mean_aux_power_kw'], result['aux_fuel_l_per_100km'], result['r_aux_percent'])
    return {
        'route': result['route'], 'aux_set': result['aux_set'],
        'paper': dict(zip(('mean_aux_power_kw', 'aux_fuel_l_per_100km', 'r_aux_percent'), paper)),
        'deviation_percent': dict(zip(('mean_aux_power_kw', 'aux_fuel_l_per_100km', 'r_aux_percent'),
                                      (100.0 * (o / q - 1.0) for o, q in zip(ours, paper)))),
        'f0_l_per_100km': 100.0 * result['aux_fuel_l_per_100km'] / result['r_aux_percent'],
        'paper_f0_l_per_100km': 100.0 * paper[1] / paper[2],
        'mean_speed_kmh': speed_kmh,
        'g_per_kwh': bal['g_per_kwh'],
        'paper_g_per_kwh_at_our_speed': paper[1] * rho_g_per_l * speed_kmh / (100.0 * paper[0]),
        'aux_work_in_cutoff_share': bal['aux_work_in_cutoff_share'],
        'cutoff_time_share': bal['cutoff_time_share'],
        'share_range_percent': (lo, hi),
        'outside_share_range': outside,
    }


def comparison_markdown(rows: list[dict]) -> str:
    """The side-by-side table of ``audit --compare-paper`` (ours / paper, deviation)."""
    lines = ['| Drive cycle | Aux. | P_aux [kW] ours / paper | f_aux [l/100 km] ours / paper | '
             'r_aux [%] ours / paper | F0 [l/100 km] ours / paper | g/kWh ours / paper at our speed | '
             "aux work in cut-off | time in cut-off | mean speed [km/h] | outside the paper's r_aux range |",
             '|---|---|---|---|---|---|---|---:|---:|---:|---|']
    for c in rows:
        d, q = c['deviation_percent'], c['paper']
        ours_p = q['mean_aux_power_kw'] * (1 + d['mean_aux_power_kw'] / 100)
        ours_f = q['aux_fuel_l_per_100km'] * (1 + d['aux_fuel_l_per_100km'] / 100)
        ours_r = q['r_aux_percent'] * (1 + d['r_aux_percent'] / 100)
        lo, hi = c['share_range_percent']
        outside = ', '.join(f'{n} {v:.2f} %' for n, v in c['outside_share_range'].items()) or 'none'
        lines.append(
            f"| {c['route']} | {c['aux_set']} | {ours_p:.2f} / {q['mean_aux_power_kw']:.2f} "
            f"({d['mean_aux_power_kw']:+.1f} %) | {ours_f:.2f} / {q['aux_fuel_l_per_100km']:.2f} "
            f"({d['aux_fuel_l_per_100km']:+.1f} %) | {ours_r:.2f} / {q['r_aux_percent']:.2f} "
            f"({d['r_aux_percent']:+.1f} %) | {c['f0_l_per_100km']:.1f} / {c['paper_f0_l_per_100km']:.1f} | "
            f"{c['g_per_kwh']:.0f} / {c['paper_g_per_kwh_at_our_speed']:.0f} | "
            f"{100 * c['aux_work_in_cutoff_share']:.1f} % | {100 * c['cutoff_time_share']:.1f} % | "
            f"{c['mean_speed_kmh']:.1f} | {outside} (range {lo:.2f}-{hi:.2f} %) |")
    return '\n'.join(lines)


# VECTO's declaration values for a class-5 tractor on the long-haul mission [W at the crank], with the
# technology the vecto set models and the table it comes from (doc/sources.md, section 5). VECTO
# counts the water and oil pumps inside the engine map, so they have no entry.
VECTO_TABLES_W = {
    'cooling_fan': (618.0, 'VAUX/Fan-Tech.csv (VECTO 3.0.1): crankshaft mounted, electronically controlled visco '
                           'clutch, long haul'),
    'power_steering_pump': (720.0, 'VAUX/SP-Table.csv: class 5, long haul, 270/330/120/0 W (U/F/B/S, 3.0.1) = '
                                   '600/120/0 W (current); fixed displacement, SP-Tech factor 1'),
    'generator': (1200.0 / 0.7, 'VAUX/ES-Tech.csv (current): standard technology, long haul, 1200 W electrical; '
                                'VAUX/ALT-Tech.csv: 0.7'),
    'air_compressor': (1600.0, 'VAUX/PS-Table.csv (current): medium supply 1-stage, long haul'),
    'ac_compressor': (350.0, 'VAUX/HVAC-Table.csv: class 5, long haul, default'),
}


def vecto_comparison(result: dict) -> list[dict]:
    """Each auxiliary of an audit result beside its VECTO declaration value (ours, VECTO, deviation %)."""
    rows = []
    for name, (vecto_w, table) in VECTO_TABLES_W.items():
        ours_w = 1e3 * result['per_auxiliary'][name]['mean_power_kw']
        rows.append({'auxiliary': name, 'ours_w': ours_w, 'vecto_w': vecto_w,
                     'deviation_percent': 100.0 * (ours_w / vecto_w - 1.0), 'table': table})
    return rows


def vecto_markdown(result: dict) -> str:
    """The table of ``audit --compare-vecto``."""
    lines = [f"VECTO declaration values against the {result['aux_set']} set on {result['route']}:", '',
             '| auxiliary | ours [W] | VECTO [W] | deviation | VECTO table |', '|---|---:|---:|---:|---|']
    for r in vecto_comparison(result):
        lines.append(f"| {r['auxiliary']} | {r['ours_w']:.0f} | {r['vecto_w']:.0f} | {r['deviation_percent']:+.1f} % | "
                     f"{r['table']} |")
    return '\n'.join(lines)


def expand_aux_sets(aux_set: str) -> list[str]:
    if aux_set == 'both':
        return ['new', 'old']
    return [aux_set]


def run_audit(route_name_or_path: str | Route, aux_set: str = 'new', ambient_temp_degc: float = 20.0,
              trace: VehicleTrace | None = None) -> dict | list[dict]:
    """
    Audit one route with one auxiliary set: the Table-1 object of the JSON layout (a dict).

    ``aux_set`` is ``new``, ``old`` or ``vecto`` (or a parameter YAML path); ``both`` gives the list
    [new, old] as the JSON file holds it. A precomputed trace of the route may be passed.
    """
    results = run_audits(route_name_or_path, aux_set, ambient_temp_degc, trace)
    return results if aux_set == 'both' else results[0]


def run_audits(route_name_or_path: str | Route, aux_set: str = 'both', ambient_temp_degc: float = 20.0,
               trace: VehicleTrace | None = None) -> list[dict]:
    """Audit one route: always a list with one Table-1 object per auxiliary set (``both`` = new, old)."""
    route = route_name_or_path if isinstance(route_name_or_path, Route) else load_route(route_name_or_path)
    veh = load_vehicle()
    tr = trace if trace is not None else simulate_route(route, veh, ambient_temp_degc=ambient_temp_degc)
    return [audit_trace(tr, s, veh, route.name) for s in expand_aux_sets(aux_set)]


def table_markdown(results: list[dict]) -> str:
    """The paper's Table 1 layout (route x auxiliary set) as Markdown."""
    lines = ['| Drive cycle | Aux. | P_aux [kW] | f_aux [l/100 km] | r_aux [%] | truck fuel [l/100 km] | '
             'distance [km] |',
             '|---|---|---:|---:|---:|---:|---:|']
    last = None
    for r in results:
        name = r['route'] if r['route'] != last else ''
        last = r['route']
        lines.append(f"| {name} | {r['aux_set']} | {r['mean_aux_power_kw']:.2f} | {r['aux_fuel_l_per_100km']:.2f} | "
                     f"{r['r_aux_percent']:.2f} | {r['fuel_l_per_100km']:.1f} | {r['distance_km']:.1f} |")
    return '\n'.join(lines)


def per_auxiliary_markdown(results: list[dict]) -> str:
    lines = ['| Drive cycle | Aux. | ' + ' | '.join(AUX_NAMES) + ' |', '|---|---|' + '---:|' * len(AUX_NAMES)]
    for r in results:
        cells = [f"{r['per_auxiliary'][n]['mean_power_kw']:.2f} kW / {r['per_auxiliary'][n]['r_aux_percent']:.2f} %"
                 for n in AUX_NAMES]
        lines.append(f"| {r['route']} | {r['aux_set']} | " + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def route_figure(trace: VehicleTrace, path, title: str = '') -> None:
    """Altitude (upper), speed and drive power (lower) over distance, as the paper's Figures 2-3 (PNG)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    km = trace.distance_m / 1e3
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    ax1.plot(km, trace.altitude_m, color='k', lw=1.2)
    ax1.set_ylabel('altitude [m]')
    ax1.set_title(title or trace.route_name)
    ax1.grid(alpha=0.3)
    ax2.plot(km, trace.drive_power_w / 1e3, color='0.55', lw=0.5, label='drive power [kW]')
    ax2.set_ylabel('drive power [kW]')
    ax3 = ax2.twinx()
    ax3.plot(km, trace.speed_mps * 3.6, color='k', lw=1.8, label='speed [km/h]')
    ax3.set_ylabel('speed [km/h]')
    ax3.set_ylim(0, 110)
    ax2.set_xlabel('distance [km]')
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
