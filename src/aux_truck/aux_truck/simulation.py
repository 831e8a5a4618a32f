"""
Longitudinal simulation of the truck over a route (forward, fixed time step).
Also the heat flows the cooling plant takes from it.

A simulation is a function of a route (aux_common.signals.Route), the vehicle (aux_truck.vehicle)
and the driver (aux_truck.driver): ``simulate_route`` drives a whole route, ``simulate_from`` a
forecast from a state mid-route. Forces are evaluated at the start of each step, the step is
integrated at constant acceleration, and all powers are evaluated at the step's mean speed, so work
terms close exactly (the audit's energy balance). The modelling choices are in doc/truck.md.
"""
from __future__ import annotations

import math

import numpy as np

from aux_common.signals import Route, route_at, TRACE_FIELDS, VehicleTrace
from aux_common.units import G_MPS2, RPM
from aux_truck.driver import (CREEP_MPS, CRUISE_TAU_S, DECEL_MPS2, DOWNSHIFT_RPM, driver_options, DriverOptions,
                              max_accel_mps2, MIN_CRUISE_RPM, SHIFT_HOLD_S, speed_profile, TORQUE_RESERVE,
                              UPPER_RPM, vacc_deceleration_mps2)
from aux_truck.powertrain import (charge_air_heat_w, gearbox_loss_coef, input_torque_for_output_nm, retarder_drag_nm,
                                  torque_loss_nm)
from aux_truck.vehicle import load_vehicle, VehicleError, VehicleParams


def simulate_route(route: Route, vehicle: VehicleParams | None = None, dt_s: float = 1.0,
                   ambient_temp_degc: float = 20.0, driver: DriverOptions | str | None = None,
                   aux_power_w: float = 0.0) -> VehicleTrace:
    """
    Drive a whole route from standstill at 0 m to standstill at its end.

    ``driver``: the paper's (default) or VECTO's declaration driver (aux_truck.driver). ``aux_power_w``:
    a constant auxiliary crank power the engine gives besides traction, taken off its full-load
    torque (the trace's torque stays the traction torque; the audit adds the auxiliaries).
    """
    return _simulate(route, vehicle, dt_s, ambient_temp_degc, 0.0, 0.0, None, driver, aux_power_w)


def simulate_from(route: Route, start_distance_m: float, start_speed_mps: float, duration_s: float,
                  vehicle: VehicleParams | None = None, dt_s: float = 1.0,
                  ambient_temp_degc: float = 20.0, driver: DriverOptions | str | None = None) -> VehicleTrace:
    """
    Forecast: the same driver and vehicle from a state mid-route, time from 0, for duration_s.

    The run ends earlier when the route ends.
    """
    if not 0.0 <= start_distance_m <= route.length_m:
        raise VehicleError(f'start_distance_m {start_distance_m} outside route {route.name} (0..{route.length_m} m)')
    if not start_speed_mps >= 0.0:
        raise VehicleError(f'start_speed_mps must be >= 0, got {start_speed_mps}')
    if not duration_s > 0.0:
        raise VehicleError(f'duration_s must be > 0, got {duration_s}')
    return _simulate(route, vehicle, dt_s, ambient_temp_degc, float(start_distance_m), float(start_speed_mps),
                     float(duration_s), driver)


def _simulate(route, vehicle, dt_s, ambient_temp_degc, s0, v0, duration_s, driver=None,
              aux_power_w=0.0) -> VehicleTrace:
    if not (isinstance(dt_s, (int, float)) and 0.0 < dt_s <= 10.0):
        raise VehicleError(f'dt_s must be in (0, 10] s, got {dt_s!r}')
    if not math.isfinite(ambient_temp_degc) or not -50.0 <= ambient_temp_degc <= 60.0:
        raise VehicleError(f'ambient_temp_degc must be in -50..60 degC, got {ambient_temp_degc!r}')
    veh = vehicle or load_vehicle()
    drv = driver_options(driver)
    paper = drv.is_paper
    if not (math.isfinite(aux_power_w) and 0.0 <= aux_power_w < 100e3):
        raise VehicleError(f'aux_power_w must be in 0..100 kW, got {aux_power_w!r}')
    prof = speed_profile(route) if paper else speed_profile(route, driver=drv, vehicle=veh)
    length = route.length_m
    m = veh.mass_kg
    m_eff = veh.effective_mass_kg
    r = veh.wheel_radius_m
    ia = veh.axle_ratio
    ratios = veh.gear_ratios
    n_gears = len(ratios)
    crr, rho_cda = veh.rolling_resistance, 0.5 * veh.air_density_kg_per_m3 * veh.cda_m2
    # The VECTO driver's details (none of them for the paper's driver): the engine's inertia in each gear's
    # accelerated mass, traction interruptions, the overspeed rule, the cross-wind CdA, auxiliaries.
    m_eff_gear = [m_eff] + [m_eff + (veh.engine_inertia_kg_m2 * (g * ia / r) ** 2 if drv.engine_inertia else 0.0)
                            for g in ratios]
    interruption_s = veh.traction_interruption_s if drv.shift_interruption else 0.0
    cda_curve = veh.cda_curve
    half_rho = 0.5 * veh.air_density_kg_per_m3
    prof_lim = prof.limit_mps
    overspeed_mps = drv.overspeed_kmh / 3.6
    overspeed_min_mps = drv.overspeed_min_speed_kmh / 3.6
    idle = veh.idle_speed_rad_per_s
    wmax = veh.max_engine_speed_rad_per_s
    fl_w, fl_t, dr_t = (np.ascontiguousarray(a, dtype=float) for a in (
        veh.full_load_speed_rad_per_s, veh.full_load_torque_nm, veh.drag_torque_nm))
    ca = veh.axle_loss
    cgs = [gearbox_loss_coef(veh, g) for g in range(1, n_gears + 1)]
    rdc = veh.retarder_drag
    seg_s = route.distance_m
    seg_grade = route.grade
    n_seg = len(seg_s)
    prof_s, prof_c, prof_b = prof.s_m, prof.cruise_mps, prof.brake_mps
    grid = prof_s[1] - prof_s[0]
    stops = list(zip(prof.stops_m.tolist(), prof.stops_s.tolist()))
    stops = [(sm, st) for sm, st in stops if sm > s0 + 1e-9 or (s0 == 0.0 and sm == 0.0)]

    _np_interp = np.interp

    def interp(x, xs, ys):
        return float(_np_interp(x, xs, ys))

    max_steps = int((duration_s if duration_s is not None else 20.0 * length / 5.0 + 36000.0) / dt_s) + 2
    rows = {name: [] for name in ('t', 's', 'v', 'a', 'grade', 'gear', 'we', 'te', 'pret', 'pbrake', 'pdrive', 'cut')}
    s, v, t = s0, v0, 0.0
    gear = 0
    last_shift_t = -1e9
    standing = 0.0
    stop_i = 0
    if stops and stops[0][0] <= s + 1e-9:
        standing = stops[0][1]
        stop_i = 1
    seg_k = 0
    last_stop_m = s0 if v0 == 0.0 else -1e9
    interrupt_left = 0.0
    for _ in range(max_steps):
        if duration_s is not None and t >= duration_s - 1e-9:
            break
        if duration_s is None and s >= length - 1e-6 and standing <= 0.0 and v <= 1e-9:
            break
        if duration_s is not None and s >= length - 1e-6 and v <= 1e-9:
            break
        while seg_k + 1 < n_seg and seg_s[seg_k + 1] <= s:
            seg_k += 1
        grade = float(seg_grade[seg_k])
        ang = math.atan(grade)
        if cda_curve is not None:
            rho_cda = half_rho * interp(v, cda_curve[0], cda_curve[1])
        f_road = m * G_MPS2 * (math.sin(ang) + crr * math.cos(ang)) + rho_cda * v * v
        if standing > 0.0 or (s >= length - 1e-6 and v <= 1e-9):
            # Standstill: engine idles in neutral, brakes hold the truck.
            for key, val in (('t', t), ('s', s), ('v', 0.0), ('a', 0.0), ('grade', grade), ('gear', 0),
                             ('we', idle), ('te', 0.0), ('pret', 0.0), ('pbrake', 0.0), ('pdrive', 0.0),
                             ('cut', 0.0)):
                rows[key].append(val)
            standing -= dt_s
            t += dt_s
            v = 0.0
            continue
        # References at the current position.
        kk = min(int(s / grid), len(prof_s) - 2)
        frac = (s - prof_s[kk]) / grid
        v_cc = prof_c[kk] + (prof_c[kk + 1] - prof_c[kk]) * min(max(frac, 0.0), 1.0)
        v_br = prof_b[kk] + (prof_b[kk + 1] - prof_b[kk]) * min(max(frac, 0.0), 1.0)
        if drv.overspeed_downhill_only:
            lim_here = prof_lim[kk]
            if grade < 0.0 and lim_here > overspeed_min_mps and v_br >= lim_here - 1e-6:
                v_br = lim_here + overspeed_mps
        next_stop = stops[stop_i][0] if stop_i < len(stops) else length
        if s - last_stop_m < 2.0 * grid and kk + 3 < len(prof_s):
            # Leaving a stop: drive off towards the reference just beyond it.
            v_cc = max(v_cc, prof_c[kk + 3])
            v_br = max(v_br, prof_b[kk + 3])
        if next_stop - s < 50.0:
            v_cc = max(v_cc, CREEP_MPS)
            v_br = max(v_br, CREEP_MPS)
        a_max = max_accel_mps2(v)
        a_cc = min((v_cc - v) / CRUISE_TAU_S, a_max)
        a_cc = max(a_cc, -1.0)
        m_eff = m_eff_gear[gear]
        f_cc = m_eff * a_cc + f_road
        # Gear choice.
        w_wheel = v / r
        if interrupt_left > 0.0 and (v <= 0.5 or next_stop - s < 60.0):
            interrupt_left = 0.0
        if interrupt_left > 0.0:
            # Traction interruption after a shift: clutch open, the engine at its drag torque (fuel cut).
            interrupt_left -= dt_s
            m_free = m_eff_gear[0]
            v_next = max(v - f_road / m_free * dt_s, 0.0)
            s_next = min(s + 0.5 * (v + v_next) * dt_s, next_stop)
            v_mean = (s_next - s) / dt_s
            w_e = max(w_wheel * ia * ratios[gear - 1] * (v_mean / v if v > 0 else 1.0), idle)
            for key, val in (('t', t), ('s', s), ('v', v), ('a', (v_next - v) / dt_s), ('grade', grade),
                             ('gear', gear), ('we', w_e), ('te', interp(w_e, fl_w, dr_t)), ('pret', 0.0),
                             ('pbrake', 0.0), ('pdrive', (m_free * (v_next - v) / dt_s + f_road) * v_mean),
                             ('cut', 1.0)):
                rows[key].append(val)
            s, v, t = s_next, v_next, t + dt_s
            continue
        if t - last_shift_t >= SHIFT_HOLD_S or gear == 0:
            best_power, best_power_gear = -1.0, 1
            need_wheel_t = max(f_cc, 0.0) * r
            chosen = 0
            for g in range(n_gears, 0, -1):
                we_g = w_wheel * ia * ratios[g - 1]
                if we_g > wmax * 0.95:
                    continue
                t_need = need_wheel_t / (ia * ratios[g - 1]) * 1.06 + 30.0
                t_full = interp(max(we_g, idle), fl_w, fl_t)
                if aux_power_w:
                    t_full -= aux_power_w / max(we_g, idle)
                if we_g >= MIN_CRUISE_RPM * RPM and t_need <= (1.0 - TORQUE_RESERVE) * t_full:
                    chosen = g
                    break
                p_full = t_full * max(we_g, idle)
                if p_full > best_power and (we_g >= DOWNSHIFT_RPM * RPM or g == 1):
                    best_power, best_power_gear = p_full, g
            if chosen == 0:
                chosen = best_power_gear
            if gear > 0 and chosen != gear:
                we_cur = w_wheel * ia * ratios[gear - 1]
                cur_ok = (DOWNSHIFT_RPM * RPM <= we_cur <= UPPER_RPM * RPM
                          and need_wheel_t / (ia * ratios[gear - 1]) * 1.06 + 30.0
                          <= 0.95 * interp(we_cur, fl_w, fl_t))
                better = chosen > gear and we_cur > 1250 * RPM
                if not cur_ok or better or v < 3.0:
                    gear, last_shift_t = chosen, t
                    if interruption_s > 0.0 and v > 0.5 and next_stop - s >= 60.0:
                        interrupt_left = interruption_s
                        continue   # this step is the interruption's first
            elif gear == 0:
                gear, last_shift_t = chosen, t
        m_eff = m_eff_gear[gear]
        ratio = ratios[gear - 1]
        cg = cgs[gear - 1]
        w_prop = w_wheel * ia
        w_gin = w_prop * ratio
        w_e = min(max(w_gin, 700.0 * RPM if gear <= 2 and w_gin < idle * 1.25 else idle), wmax)
        t_full = interp(w_e, fl_w, fl_t)
        if aux_power_w:
            t_full -= aux_power_w / w_e
        t_drag = interp(w_e, fl_w, dr_t)
        rd = rdc[0] + rdc[1] * w_prop + rdc[2] * w_prop * w_prop
        # Engine torque that gives the cruise force.
        t_p_need = input_torque_for_output_nm(ca, w_prop, f_cc * r / ia)
        t_e_need = input_torque_for_output_nm(cg, w_gin, (t_p_need + rd) / ratio)
        slipping = w_gin < idle * 1.25 and gear <= 2
        for _pass in range(2):
            # Second pass only when full load binds: re-limit at the engine speed of the step's mean speed.
            t_ret = 0.0
            f_brake = 0.0
            if t_e_need >= t_drag:
                t_e = min(t_e_need, t_full)
            else:
                t_e = t_drag
                # Retarder/brakes hold the brake reference.
                if paper or not drv.overspeed_downhill_only or v <= v_br:
                    a_b = max(min((v_br - v) / CRUISE_TAU_S, a_max), -1.5)
                else:   # VECTO: an excess speed is braked off at the deceleration limit
                    a_b = max((v_br - v) / dt_s, -(vacc_deceleration_mps2(v) if drv.deceleration == 'vacc'
                                                   else DECEL_MPS2))
                f_need = m_eff * a_b + f_road
                t_go = (t_e - torque_loss_nm(cg, w_gin, t_e)) * ratio
                t_p0 = t_go - rd
                f_free = (t_p0 - torque_loss_nm(ca, w_prop, t_p0)) * ia / r
                if f_need < f_free:
                    t_p_need = input_torque_for_output_nm(ca, w_prop, f_need * r / ia)
                    t_ret_need = t_go - rd - t_p_need
                    t_ret_cap = min(veh.retarder_max_torque_nm, veh.retarder_max_power_w / max(w_prop, 1e-6))
                    t_ret = min(t_ret_need, t_ret_cap) if v > 2.0 else 0.0
                    t_p = t_go - rd - t_ret
                    f_after = (t_p - torque_loss_nm(ca, w_prop, t_p)) * ia / r
                    f_brake = max(f_after - f_need, 0.0)
            t_go = (t_e - torque_loss_nm(cg, w_gin, t_e)) * ratio
            t_p = t_go - rd - t_ret
            f_wheel = (t_p - torque_loss_nm(ca, w_prop, t_p)) * ia / r - f_brake
            a = (f_wheel - f_road) / m_eff
            v_next = v + a * dt_s
            step_dt = dt_s
            if v_next < 0.0:  # stop within the step (braking or a climb beyond the engine)
                v_next = 0.0
            ds = 0.5 * (v + v_next) * step_dt
            if slipping or v <= 0.0 or t_e < t_full - 1e-9:
                break
            t_full_mean = interp(min(w_gin * 0.5 * (v + v_next) / v, wmax), fl_w, fl_t)
            if aux_power_w:
                t_full_mean -= aux_power_w / w_e
            if t_full_mean >= t_full - 1e-9:
                break
            t_full = t_full_mean
        extra_brake_j = 0.0
        s_next = s + ds
        if s_next >= next_stop - 1e-9:
            # Arrive at the stop: snap onto it; the kinetic energy left goes into the service brakes.
            s_next = next_stop
            ds = s_next - s
            extra_brake_j = 0.5 * m_eff * v_next * v_next
            v_next = 0.0
            if stop_i < len(stops):
                standing = stops[stop_i][1]
                stop_i += 1
                last_stop_m = next_stop
        v_mean = ds / step_dt
        if not slipping:  # engine speed at the step's mean speed: every power below is at v_mean
            w_e = min(max(w_prop * ratio * (v_mean / v if v > 0 else 1.0), 0.0), wmax)
        a_rep = (v_next - v) / step_dt
        p_drive = (m_eff * a_rep + f_road) * v_mean
        p_ret = t_ret * w_prop * (v_mean / v if v > 0 else 0.0)
        p_brake = f_brake * v_mean + extra_brake_j / step_dt
        cut = 1.0 if t_e <= t_drag + 1e-9 else 0.0
        row_gear = gear
        if not slipping and w_e < idle:
            # Below idle in gear (braking to a stop within the step) the clutch opens: the engine idles
            # in neutral, as at a standstill, and the service brakes take what the engine and the
            # driveline took from the wheels (the audit's loss terms at this step), so the balance closes.
            w_prop_audit = 0.5 * (v + v + a_rep * step_dt) / r * ia
            p_brake += _driveline_loss_w(veh, cg, ca, ratio, w_prop_audit, t_e, p_ret) - t_e * w_prop_audit * ratio
            row_gear, w_e, t_e, cut = 0, idle, 0.0, 0.0
        for key, val in (('t', t), ('s', s), ('v', v), ('a', a_rep), ('grade', grade), ('gear', row_gear),
                         ('we', w_e), ('te', t_e), ('pret', p_ret), ('pbrake', p_brake), ('pdrive', p_drive),
                         ('cut', cut)):
            rows[key].append(val)
        s, v, t = s_next, v_next, t + step_dt
    else:
        if duration_s is None:
            raise VehicleError(f'route {route.name}: the truck did not reach the end within {max_steps} steps')
    arrays = {k: np.asarray(vals, dtype=float) for k, vals in rows.items()}
    return _finish_trace(route, veh, arrays, ambient_temp_degc)


def _driveline_loss_w(veh, cg, ca, ratio, w_prop, t_e, p_ret) -> float:
    """Gearbox, retarder drag and axle loss power of one step in gear [W], as the audit recomputes it."""
    w_gin = w_prop * ratio
    t_go = (t_e - torque_loss_nm(cg, w_gin, t_e)) * ratio
    rd = retarder_drag_nm(veh, w_prop)
    t_p = t_go - (p_ret / w_prop if w_prop > 0.0 else 0.0) - rd
    return torque_loss_nm(cg, w_gin, t_e) * w_gin + rd * w_prop + torque_loss_nm(ca, w_prop, t_p) * w_prop


def _finish_trace(route, veh, arr, ambient_temp_degc) -> VehicleTrace:
    """Vectorised post-processing: fuel map lookup, heat flows, altitude, electrical load."""
    from aux_truck.auxiliaries import default_electrical_load_w
    n = len(arr['t'])
    we, te = arr['we'], arr['te']
    injected = arr['cut'] < 0.5
    fuel = np.where(injected, veh.fuel_rate_kg_per_s(we, np.maximum(te, veh.drag_torque(we) + 1e-3)), 0.0)
    where = route_at(route, arr['s'])
    fuel_power = fuel * veh.fuel_lhv_j_per_kg
    ambient = np.full(n, float(ambient_temp_degc))
    trace = VehicleTrace(
        route_name=route.name,
        time_s=arr['t'],
        distance_m=arr['s'],
        speed_mps=arr['v'],
        acceleration_mps2=arr['a'],
        grade=arr['grade'],
        altitude_m=where['altitude_m'],
        gear=arr['gear'].astype(int),
        engine_speed_rad_per_s=we,
        engine_torque_nm=te,
        fuel_rate_kg_per_s=fuel,
        fuel_injected=injected.astype(int),
        drive_power_w=arr['pdrive'],
        retarder_power_w=arr['pret'],
        brake_power_w=arr['pbrake'],
        engine_heat_to_coolant_w=veh.coolant_heat_fraction * fuel_power,
        retarder_heat_w=arr['pret'].copy(),
        charge_air_heat_w=np.where(injected, charge_air_heat_w(veh, we, te, ambient_temp_degc), 0.0),
        ambient_temp_degc=ambient,
        electrical_load_w=default_electrical_load_w(arr['t'], ambient),
    )
    assert set(TRACE_FIELDS) <= set(trace.as_dict())
    return trace


def trace_fuel_l_per_100km(trace: VehicleTrace, vehicle: VehicleParams | None = None) -> float:
    """Whole-truck fuel consumption over a trace [l/100 km] (without auxiliaries)."""
    veh = vehicle or load_vehicle()
    fuel_kg = float(np.sum(trace.fuel_rate_kg_per_s) * trace.dt_s)
    dist = float(trace.distance_m[-1] - trace.distance_m[0] + trace.speed_mps[-1] * trace.dt_s)
    return fuel_kg / veh.fuel_density_kg_per_l / (dist / 1e5)
