"""
The simulation's inputs and small outputs: the ranges it accepts (edges included), what it passes on, fuel per 100 km.

Short routes (a few hundred metres), so each run costs well under a second; the expected figures are computed from
the inputs.
"""
import dataclasses
import math
import types

import numpy as np
import pytest

from aux_common.signals import Route
from aux_truck.driver import DriverOptions, VECTO_DRIVER
from aux_truck.simulation import simulate_from, simulate_route, trace_fuel_l_per_100km
from aux_truck.vehicle import load_vehicle, VECTO_DIR, VehicleError


def _route(length_m=800.0, grade=0.0, limit_kmh=60.0):
    s = np.array([0.0, length_m / 2, length_m])
    return Route(name='short', distance_m=s, altitude_m=grade * s, grade=np.full(3, grade),
                 speed_limit_mps=np.full(3, limit_kmh / 3.6), stop_duration_s=np.zeros(3))


def test_fuel_per_100km_is_the_fuel_over_the_distance_with_the_last_step_by_hand():
    veh = load_vehicle(VECTO_DIR)
    trace = types.SimpleNamespace(fuel_rate_kg_per_s=np.array([0.004, 0.006, 0.005, 0.0]), dt_s=2.0,
                                  distance_m=np.array([1000.0, 1040.0, 1090.0, 1130.0]),
                                  speed_mps=np.array([20.0, 25.0, 20.0, 15.0]))
    fuel_l = (0.004 + 0.006 + 0.005) * 2.0 / veh.fuel_density_kg_per_l
    dist_m = 1130.0 - 1000.0 + 15.0 * 2.0     # the last sample's step is driven too
    assert trace_fuel_l_per_100km(trace, veh) == pytest.approx(fuel_l / dist_m * 1e5, rel=1e-12)
    assert trace_fuel_l_per_100km(trace) == pytest.approx(fuel_l / dist_m * 1e5, rel=1e-12)   # the default truck
    other = dataclasses.replace(veh, fuel_density_kg_per_l=0.8)
    assert trace_fuel_l_per_100km(trace, other) == pytest.approx(
        (0.015 * 2.0 / 0.8) / dist_m * 1e5, rel=1e-12)


def test_the_edges_of_the_accepted_ranges_are_accepted():
    route = _route()
    assert len(simulate_from(route, 0.0, 0.0, 5.0)) == 5              # from the route's start, standing
    assert len(simulate_from(route, 400.0, 10.0, 0.5, dt_s=0.5)) == 1
    assert len(simulate_from(route, route.length_m, 0.0, 5.0)) <= 1  # at its end: accepted, nothing left to drive
    assert len(simulate_route(route, dt_s=10.0)) > 0
    for ambient in (-50.0, 60.0):
        assert np.all(simulate_route(route, ambient_temp_degc=ambient).ambient_temp_degc == ambient)
    assert len(simulate_route(route, aux_power_w=99e3)) > 0


@pytest.mark.parametrize('call, match', [
    (lambda r: simulate_from(r, -1.0, 0.0, 5.0), 'start_distance_m -1.0 outside route short'),
    (lambda r: simulate_from(r, r.length_m + 1.0, 0.0, 5.0), 'outside route short'),
    (lambda r: simulate_from(r, 10.0, -0.1, 5.0), 'start_speed_mps must be >= 0, got -0.1'),
    (lambda r: simulate_from(r, 10.0, math.nan, 5.0), 'start_speed_mps must be >= 0, got nan'),
    (lambda r: simulate_from(r, 10.0, 0.0, 0.0), 'duration_s must be > 0, got 0.0'),
    (lambda r: simulate_route(r, dt_s=10.5), r'dt_s must be in \(0, 10\] s, got 10.5'),
    (lambda r: simulate_route(r, ambient_temp_degc=-50.5), 'ambient_temp_degc must be in -50..60 degC, got -50.5'),
    (lambda r: simulate_route(r, ambient_temp_degc=60.5), 'ambient_temp_degc must be in -50..60 degC'),
    (lambda r: simulate_route(r, ambient_temp_degc=math.nan), 'ambient_temp_degc must be in -50..60 degC'),
    (lambda r: simulate_route(r, aux_power_w=100e3), 'aux_power_w must be in 0..100 kW, got 100000.0'),
    (lambda r: simulate_route(r, aux_power_w=math.inf), 'aux_power_w must be in 0..100 kW, got inf'),
])
def test_out_of_range_inputs_are_refused_with_the_value(call, match):
    with pytest.raises(VehicleError, match=match):
        call(_route())


def test_the_defaults_are_20_degc_and_no_auxiliary_power_and_the_given_truck_and_driver_are_used():
    route = _route(3000.0, grade=0.02, limit_kmh=80.0)
    base = simulate_route(route)
    assert np.all(base.ambient_temp_degc == 20.0)
    same = simulate_route(route, vehicle=load_vehicle(), ambient_temp_degc=20.0, aux_power_w=0.0, driver='paper')
    for name in ('speed_mps', 'engine_torque_nm', 'fuel_rate_kg_per_s', 'charge_air_heat_w'):
        np.testing.assert_array_equal(getattr(base, name), getattr(same, name))
    # 20 kW of auxiliaries off the full-load torque: a slower climb from standstill
    aux = simulate_route(route, aux_power_w=20e3)
    assert aux.time_s[-1] > base.time_s[-1]
    # a lighter truck climbs faster; the VECTO driver drives differently
    light = simulate_route(route, vehicle=load_vehicle().at_mass(20000.0))
    assert light.time_s[-1] < base.time_s[-1]
    vecto = simulate_route(route, driver='vecto')
    assert not np.array_equal(vecto.speed_mps, base.speed_mps[:len(vecto)])
    # the forecast from mid-route takes the truck and the driver too
    fc = simulate_from(route, 1000.0, 15.0, 30.0, vehicle=load_vehicle().at_mass(20000.0), driver=VECTO_DRIVER)
    ref = simulate_from(route, 1000.0, 15.0, 30.0)
    assert not np.array_equal(fc.speed_mps, ref.speed_mps)


def test_the_engine_inertia_adds_to_the_accelerated_mass_only_for_a_driver_that_asks_for_it():
    # The VECTO driver's engine inertia, (i_gear i_axle / r)^2 J on top of the mass in each gear: with a heavy flywheel
    # the truck starts slower; the paper's driver ignores it.
    route = _route(600.0, limit_kmh=60.0)
    heavy = dataclasses.replace(load_vehicle(), engine_inertia_kg_m2=20.0)
    with_j = DriverOptions(name='with_inertia', engine_inertia=True)
    assert simulate_route(route, vehicle=heavy, driver=with_j).time_s[-1] > \
        simulate_route(route, vehicle=load_vehicle(), driver=with_j).time_s[-1]
    np.testing.assert_array_equal(simulate_route(route, vehicle=heavy).speed_mps,
                                  simulate_route(route, vehicle=load_vehicle()).speed_mps)


def _hill():
    s = np.array([0.0, 700.0, 1400.0, 2000.0])
    grade = np.array([0.0, 0.04, -0.05, -0.05])
    alt = np.concatenate([[0.0], np.cumsum(np.diff(s) * grade[:-1])])
    return Route(name='hill', distance_m=s, altitude_m=alt, grade=grade, speed_limit_mps=np.full(4, 70.0 / 3.6),
                 stop_duration_s=np.zeros(4))


def test_the_traces_fuel_and_heats_are_the_maps_at_its_operating_points_and_nothing_in_fuel_cut():
    # A 4 % climb at full load and a 5 % descent in fuel cut: both branches of the trace's post-processing.
    from aux_truck.powertrain import charge_air_heat_w
    veh = load_vehicle()
    tr = simulate_route(_hill(), veh, ambient_temp_degc=30.0)
    assert tr.route_name == 'hill'
    assert tr.fuel_injected.dtype.kind == 'i' and tr.gear.dtype.kind == 'i'
    on, cut = tr.fuel_injected == 1, tr.fuel_injected == 0
    assert on.sum() > 30 and cut.sum() > 30 and np.all(on | cut)
    we, te = tr.engine_speed_rad_per_s, tr.engine_torque_nm
    assert np.all(te[on] > veh.drag_torque(we[on]))
    np.testing.assert_allclose(tr.fuel_rate_kg_per_s[on], veh.fuel_rate_kg_per_s(we[on], te[on]), rtol=1e-12)
    assert np.all(tr.fuel_rate_kg_per_s[on] > 0.0) and np.all(tr.fuel_rate_kg_per_s[cut] == 0.0)
    np.testing.assert_allclose(tr.engine_heat_to_coolant_w,
                               veh.coolant_heat_fraction * veh.fuel_lhv_j_per_kg * tr.fuel_rate_kg_per_s, rtol=1e-12)
    np.testing.assert_allclose(tr.charge_air_heat_w[on], charge_air_heat_w(veh, we[on], te[on], 30.0), rtol=1e-12)
    assert np.all(tr.charge_air_heat_w[cut] == 0.0)


def test_a_forecast_from_the_start_is_the_whole_runs_first_steps_bit_for_bit():
    # simulate_route is the forecast from standstill at 0 m without an end time: the same first steps, to the bit,
    # on a climb at full load (no auxiliary power taken off the full-load torque in either).
    route = _hill()
    whole = simulate_route(route)
    assert (whole.time_s[0], whole.distance_m[0], whole.speed_mps[0]) == (0.0, 0.0, 0.0)
    fc = simulate_from(route, 0.0, 0.0, 80.0)
    assert len(fc) == 80
    for name in ('distance_m', 'speed_mps', 'engine_torque_nm', 'engine_speed_rad_per_s', 'fuel_rate_kg_per_s'):
        np.testing.assert_array_equal(getattr(fc, name), getattr(whole, name)[:80], err_msg=name)
    assert np.all(fc.ambient_temp_degc == 20.0)                # the forecast's default ambient


def test_the_forecast_takes_the_truck_and_the_driver_each_on_its_own():
    route = _route(3000.0, grade=0.02, limit_kmh=80.0)
    ref = simulate_from(route, 1000.0, 15.0, 30.0)
    light = simulate_from(route, 1000.0, 15.0, 30.0, vehicle=load_vehicle().at_mass(20000.0))
    assert light.speed_mps[-1] > ref.speed_mps[-1] + 0.1         # a lighter truck accelerates harder up the 2 %
    vecto = simulate_from(route, 1000.0, 15.0, 30.0, driver='vecto')
    assert not np.array_equal(vecto.engine_torque_nm, ref.engine_torque_nm)
    np.testing.assert_array_equal(simulate_from(route, 1000.0, 15.0, 30.0, driver='paper').speed_mps, ref.speed_mps)


@pytest.mark.parametrize('truck, inertia', [('generic_40t', False), ('vecto_class5_tractor', False),
                                            ('generic_40t', True)])
def test_every_step_closes_its_kinematics_its_drive_power_and_its_force_chain_from_the_engine_torque(truck, inertia):
    # Each step of the 4 % climb at full load and the 5 % descent on the retarder and brakes, recomputed from the
    # trace with the truck's own parameters: the grade of the route's segment, constant acceleration over the step, the
    # drive power at the step's mean speed with the road load at its start (the class-5 tractor: its cross-wind CdA),
    # the engine speed at the mean speed, and the wheel force from the engine torque through the gearbox and axle
    # losses, the retarder's drag and torque and the service brakes (the powertrain functions tested by hand in
    # test_powertrain.py), giving the next step's speed. With the engine's inertia (3 kg m^2, a driver that counts it)
    # each gear accelerates m_eff + J (i_gear i_axle / r)^2.
    from aux_truck.powertrain import gearbox_loss_coef, retarder_drag_nm, torque_loss_nm
    veh = load_vehicle(truck)
    driver = None
    if inertia:
        veh, driver = dataclasses.replace(veh, engine_inertia_kg_m2=3.0), DriverOptions(name='j', engine_inertia=True)
    dt = 1.0
    route = _hill()
    tr = simulate_route(route, veh, dt_s=dt, driver=driver)
    v, s = tr.speed_mps, tr.distance_m
    assert tr.retarder_power_w.max() > 10e3 and tr.brake_power_w[:-1].max() > 1e3      # both branches driven
    seg = np.searchsorted(route.distance_m, s, side='right') - 1
    np.testing.assert_array_equal(tr.grade, route.grade[seg])
    r, ia = veh.wheel_radius_m, veh.axle_ratio
    m_gear = veh.effective_mass_kg + np.array(
        [0.0] + [veh.engine_inertia_kg_m2 * (g * ia / r) ** 2 if inertia else 0.0 for g in veh.gear_ratios])
    k = np.arange(len(tr) - 1)
    np.testing.assert_allclose(s[k + 1] - s[k], 0.5 * (v[k] + v[k + 1]) * dt, rtol=0, atol=1e-9)
    np.testing.assert_allclose(tr.acceleration_mps2[k], (v[k + 1] - v[k]) / dt, rtol=0, atol=1e-12)
    v_mean = (s[k + 1] - s[k]) / dt
    f_road = veh.road_load_n(v[k], tr.grade[k])
    np.testing.assert_allclose(tr.drive_power_w[k], (m_gear[tr.gear[k]] * tr.acceleration_mps2[k] + f_road)
                               * v_mean, rtol=1e-9, atol=1e-6)
    checked = 0
    for j in k[v[k] > 0.0]:
        g = int(tr.gear[j])
        ratio = veh.gear_ratios[g - 1]
        w_prop = v[j] / r * ia
        w_gin = w_prop * ratio
        if not (w_gin < 1.25 * veh.idle_speed_rad_per_s and g <= 2):       # the clutch does not slip
            assert tr.engine_speed_rad_per_s[j] == pytest.approx(
                min(w_gin * v_mean[j] / v[j], veh.max_engine_speed_rad_per_s), rel=1e-12)
        te = tr.engine_torque_nm[j]
        t_ret = tr.retarder_power_w[j] / (w_prop * v_mean[j] / v[j])
        f_brake = tr.brake_power_w[j] / v_mean[j]
        t_p = (te - torque_loss_nm(gearbox_loss_coef(veh, g), w_gin, te)) * ratio - retarder_drag_nm(veh, w_prop) \
            - t_ret
        f_wheel = (t_p - torque_loss_nm(veh.axle_loss, w_prop, t_p)) * ia / r - f_brake
        assert v[j + 1] == pytest.approx(max(v[j] + (f_wheel - f_road[j]) / m_gear[g] * dt, 0.0),
                                         rel=1e-9, abs=1e-9), j
        checked += 1
    assert checked > 100


def test_a_scheduled_stop_is_reached_exactly_and_stood_out_at_idle_in_neutral():
    veh = load_vehicle()
    route = dataclasses.replace(_route(800.0), stop_duration_s=np.array([0.0, 30.0, 0.0]))
    tr = simulate_route(route, veh)
    standing = tr.gear == 0
    assert standing.sum() == 30                                       # 30 s at 1 s steps
    idx = np.flatnonzero(standing)
    assert np.array_equal(idx, np.arange(idx[0], idx[0] + 30))        # in one piece
    assert np.all(tr.distance_m[idx] == 400.0) and tr.distance_m[idx[-1] + 1] == 400.0   # moves off from there
    assert np.all(tr.speed_mps[idx] == 0.0) and np.all(tr.engine_speed_rad_per_s[idx] == veh.idle_speed_rad_per_s)
    for name in ('engine_torque_nm', 'drive_power_w', 'retarder_power_w', 'brake_power_w', 'acceleration_mps2'):
        assert np.all(getattr(tr, name)[idx] == 0.0), name
    assert np.all(tr.fuel_injected[idx] == 1)                         # the engine idles
    np.testing.assert_allclose(tr.fuel_rate_kg_per_s[idx], veh.fuel_rate_kg_per_s(veh.idle_speed_rad_per_s, 0.0).item(),
                               rtol=1e-12)
    assert tr.distance_m[idx[0] - 1] < 400.0 and tr.speed_mps[idx[0] - 1] > 0.0     # the step that arrives


def test_a_forecast_stands_a_stop_ahead_of_it_and_at_the_start_of_the_route_but_not_one_it_starts_on():
    veh = load_vehicle()
    route = dataclasses.replace(_route(800.0), stop_duration_s=np.array([10.0, 30.0, 0.0]))
    on = simulate_from(route, 400.0, 0.0, 20.0, vehicle=veh)          # on the stop: it moves off at once
    assert np.all(on.gear[:20] > 0) and on.distance_m[-1] > 400.0
    for gap_m in (10.0, 1.0, 0.5):                                  # before it: it creeps there and stands
        before = simulate_from(route, 400.0 - gap_m, 0.0, 80.0, vehicle=veh)
        stood = (before.gear == 0) & (before.speed_mps == 0.0)     # (a step braked to a stop idles in neutral too)
        assert stood.sum() == 30 and np.all(before.distance_m[stood] == 400.0), gap_m
    start = simulate_route(route, veh)                                # the route's first stop is at 0 m: stood first
    assert np.all(start.gear[:10] == 0) and np.all(start.distance_m[:10] == 0.0) and start.gear[10] > 0
    assert (start.gear == 0).sum() == 40


def test_after_a_shift_the_vecto_driver_rolls_a_step_without_traction_on_the_engines_drag():
    # traction_interruption_s = 1 s at 1 s steps: the step after each shift while moving has the clutch open, so the
    # truck decelerates by its road load alone (-F_road / m_eff), the engine at its drag torque, no fuel, and no
    # drive power (m_eff a + F_road = 0).
    veh = dataclasses.replace(load_vehicle(), traction_interruption_s=1.0)
    driver = DriverOptions(name='interrupting', shift_interruption=True)
    tr = simulate_route(_route(1500.0, grade=0.01, limit_kmh=80.0), vehicle=veh, driver=driver)
    g = tr.gear
    k = np.flatnonzero((g[1:] != g[:-1]) & (g[:-1] > 0) & (tr.speed_mps[1:] > 0.5)) + 1
    k = k[tr.distance_m[k] <= 1500.0 - 60.0]     # none within 60 m of a stop or the end (the downshifts braking there)
    assert len(k) >= 3
    f_road = veh.road_load_n(tr.speed_mps[k], tr.grade[k])
    np.testing.assert_allclose(tr.acceleration_mps2[k], -f_road / veh.effective_mass_kg, rtol=1e-9)
    np.testing.assert_allclose(tr.engine_torque_nm[k], veh.drag_torque(tr.engine_speed_rad_per_s[k]), rtol=1e-12)
    assert np.all(tr.fuel_injected[k] == 0) and np.all(tr.fuel_rate_kg_per_s[k] == 0.0)
    np.testing.assert_allclose(tr.drive_power_w[k], 0.0, atol=1e-6)
    plain = simulate_route(_route(1500.0, grade=0.01, limit_kmh=80.0), vehicle=veh)   # the paper's driver: none
    pk = np.flatnonzero((plain.gear[1:] > plain.gear[:-1]) & (plain.gear[:-1] > 0)) + 1      # its upshifts: driven
    assert len(pk) >= 3 and np.all(plain.fuel_injected[pk] == 1) and np.all(plain.acceleration_mps2[pk] > 0.0)


@pytest.mark.parametrize('limit_kmh, held_kmh', [(70.0, 75.0), (40.0, 40.0)])
def test_down_a_long_hill_the_vecto_driver_overspeeds_by_5_kmh_only_above_50_kmh(limit_kmh, held_kmh):
    s = np.array([0.0, 500.0, 6000.0])
    route = Route(name='descent', distance_m=s, altitude_m=np.array([0.0, 0.0, -275.0]),
                  grade=np.array([0.0, -0.05, -0.05]), speed_limit_mps=np.full(3, limit_kmh / 3.6),
                  stop_duration_s=np.zeros(3))
    tr = simulate_route(route, driver='vecto')
    mid = (tr.distance_m > 2500.0) & (tr.distance_m < 4500.0)
    np.testing.assert_allclose(tr.speed_mps[mid] * 3.6, held_kmh, atol=0.15)
    paper = simulate_route(route)
    np.testing.assert_allclose(paper.speed_mps[(paper.distance_m > 2500.0) & (paper.distance_m < 4500.0)] * 3.6,
                               limit_kmh + 6.0, atol=0.15)


def test_a_truck_that_cannot_reach_the_end_is_stopped_after_four_seconds_a_metre_and_ten_hours():
    # A 40 % wall 50 m into a 100 m route: the truck stands at its foot; the run gives up after
    # (4 s/m * 100 m + 36000 s) / dt + 2 steps and says so.
    s = np.array([0.0, 50.0, 100.0])
    wall = Route(name='wall', distance_m=s, altitude_m=np.array([0.0, 0.0, 20.0]), grade=np.array([0.0, 0.4, 0.4]),
                 speed_limit_mps=np.full(3, 10.0), stop_duration_s=np.zeros(3))
    steps = int((20.0 * 100.0 / 5.0 + 36000.0) / 2.0) + 2                 # at 2 s steps (a shorter run than at 1 s)
    with pytest.raises(VehicleError) as exc:
        simulate_route(wall, dt_s=2.0)
    assert str(exc.value) == f'route wall: the truck did not reach the end within {steps} steps'


def test_a_step_braked_below_idle_in_gear_idles_in_neutral_and_the_engine_never_runs_below_idle():
    # VECTO Urban Delivery brakes to many stops; in 17 of its steps the step's mean speed in the gear held put the
    # engine below idle (down to 6.5 rpm) before the clutch opened there.
    from aux_truck.audit import vehicle_energy_balance
    from aux_truck.routes import load_route
    veh = load_vehicle()
    tr = simulate_route(load_route('vecto_urban_delivery'), veh)
    idle = veh.idle_speed_rad_per_s
    assert tr.engine_speed_rad_per_s.min() >= idle - 1e-9
    opened = (tr.gear == 0) & (tr.speed_mps > 0.0)
    standing = (tr.gear == 0) & (tr.speed_mps == 0.0)
    assert opened.sum() >= 10 and standing.sum() > 0
    assert np.all(tr.acceleration_mps2[opened] < 0.0)            # braking, not driving off
    assert np.all(tr.engine_torque_nm[opened] == 0.0)
    assert np.all(tr.fuel_injected[opened] == 1)
    # the engine idles as it does standing: the same fuel rate
    np.testing.assert_allclose(tr.fuel_rate_kg_per_s[opened], tr.fuel_rate_kg_per_s[standing][0], rtol=1e-12)
    # the service brakes took what the engine's drag took before, so the energy balance still closes
    assert vehicle_energy_balance(tr, veh)['relative_error'] < 0.01
