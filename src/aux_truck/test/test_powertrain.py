"""
Powertrain pieces by hand: driveline losses and their inversion, retarder drag, fuel map grid, charge-air heat.

Every expected figure is computed here from the vehicle's parameters (the VECTO files as read), so the tests hold
for any truck the files describe; the loss books close against the engine power.
"""
import math
import types

import numpy as np
import pytest

from aux_truck.powertrain import (charge_air_heat_w, driveline_losses_w, fuel_interpolator, gearbox_loss_coef,
                                  input_torque_for_output_nm, retarder_drag_nm, torque_loss_nm)
from aux_truck.vehicle import load_vehicle, VehicleParams

RPM = math.pi / 30.0


@pytest.fixture(scope='module')
def veh() -> VehicleParams:
    return load_vehicle()


def test_torque_loss_opposes_motion_with_the_torque_magnitude():
    c = (5.0, 0.04, 0.02)
    assert torque_loss_nm(c, 100.0, 1000.0) == pytest.approx(5.0 + 4.0 + 20.0)
    assert torque_loss_nm(c, 100.0, -1000.0) == pytest.approx(5.0 + 4.0 + 20.0)   # |T|: drag when motoring too
    assert torque_loss_nm(c, 0.0, 0.0) == pytest.approx(5.0)


@pytest.mark.parametrize('t_out', [900.0, 35.0, -2.0, -400.0])
def test_input_torque_less_its_loss_is_the_output_torque(veh, t_out):
    # driving and motoring (negative output torque: the loss on |T| flips its sign dependence)
    for c in (veh.gearbox_loss_indirect, veh.gearbox_loss_direct, veh.axle_loss, (5.0, 0.04, 0.2)):
        n = 150.0
        t_in = input_torque_for_output_nm(c, n, t_out)
        assert t_in - torque_loss_nm(c, n, t_in) == pytest.approx(t_out, abs=1e-9)
        assert t_in > t_out   # the loss is always paid by the input side


def test_input_torque_at_the_sign_change(veh):
    # An output torque of minus the torque-free loss needs zero input torque; a little less needs a negative one.
    c, n = (5.0, 0.04, 0.2), 100.0
    assert input_torque_for_output_nm(c, n, -9.0) == pytest.approx(0.0, abs=1e-12)
    assert input_torque_for_output_nm(c, n, -10.0) == pytest.approx(-1.0 / 1.2)
    assert input_torque_for_output_nm(c, n, -8.0) == pytest.approx(1.0 / 0.8)
    assert input_torque_for_output_nm(c, n, -8.8) == pytest.approx(0.2 / 0.8)    # a small positive input torque


def test_the_direct_gear_takes_the_direct_loss_map(veh):
    direct = [g for g in range(1, len(veh.gear_ratios) + 1) if veh.gear_ratios[g - 1] == 1.0]
    assert direct
    for g in range(1, len(veh.gear_ratios) + 1):
        want = veh.gearbox_loss_direct if g in direct else veh.gearbox_loss_indirect
        assert gearbox_loss_coef(veh, g) == want
    assert veh.gearbox_loss_direct != veh.gearbox_loss_indirect


def test_retarder_drag_reproduces_its_loss_map(veh):
    # The quadratic fit of Retarder.vrlm against the map's own points (rpm, N m).
    from aux_truck.vehicle import VECTO_DIR
    table = np.loadtxt(VECTO_DIR / 'Retarder.vrlm', delimiter=',', skiprows=1, encoding='utf-8-sig')
    fit = retarder_drag_nm(veh, table[:, 0] * RPM)
    np.testing.assert_allclose(fit, table[:, 1], rtol=0.01)
    # the map's own fit has no linear term (1e-16): a truck with one, by hand
    import dataclasses
    other = dataclasses.replace(veh, retarder_drag=(10.0, 0.05, 2e-4))
    assert retarder_drag_nm(other, 0.0) == pytest.approx(10.0)
    assert retarder_drag_nm(other, 200.0) == pytest.approx(10.0 + 200.0 * 0.05 + 4e4 * 2e-4)


def _trace(**fields):
    n = len(fields['gear'])
    base = {'speed_mps': np.zeros(n), 'acceleration_mps2': np.zeros(n), 'dt_s': 1.0,
            'engine_speed_rad_per_s': np.zeros(n), 'engine_torque_nm': np.zeros(n), 'retarder_power_w': np.zeros(n)}
    base.update({k: np.asarray(v, dtype=float) if k not in ('dt_s', 'gear') else v for k, v in fields.items()})
    base['gear'] = np.asarray(fields['gear'], dtype=int)
    return types.SimpleNamespace(**base)


def _hand_losses(veh, gear, v_mean, w_e, t_e, p_ret):
    ratio = veh.gear_ratios[gear - 1]
    cg = veh.gearbox_loss_direct if ratio == 1.0 else veh.gearbox_loss_indirect
    w_wheel = v_mean / veh.wheel_radius_m
    w_prop = w_wheel * veh.axle_ratio
    w_gin = w_prop * ratio
    gb_t = cg[0] + cg[1] * w_gin + cg[2] * abs(t_e)
    d = veh.retarder_drag
    rd_t = d[0] + d[1] * w_prop + d[2] * w_prop ** 2
    t_p = (t_e - gb_t) * ratio - p_ret / w_prop - rd_t
    ca = veh.axle_loss
    ax_t = ca[0] + ca[1] * w_prop + ca[2] * abs(t_p)
    parts = {'slip': t_e * (w_e - w_gin), 'gearbox': gb_t * w_gin, 'retarder': rd_t * w_prop, 'axle': ax_t * w_prop}
    wheel_w = (t_p - ax_t) * veh.axle_ratio * w_wheel
    return parts, wheel_w


def test_driveline_losses_by_hand_and_the_power_books_close(veh):
    # Four steps: top (direct) gear with slip and acceleration, an indirect gear with the retarder braking while
    # motoring, creeping in first with a little retarder power, and neutral (no driveline loss). The bundled maps'
    # fits have no speed term in the axle and retarder losses (1e-16): a truck with one, so that a sign shows.
    import dataclasses
    veh = dataclasses.replace(veh, axle_loss=(40.0, 0.03, 0.015), retarder_drag=(10.0, 0.02, 2e-4))
    top = len(veh.gear_ratios)
    creep = 0.5 * veh.wheel_radius_m / veh.axle_ratio       # a propeller shaft at 0.5 rad/s
    tr = _trace(gear=[top, 3, 1, 0], speed_mps=[20.0, 8.0, creep, 5.0], acceleration_mps2=[0.4, -0.5, 0.0, 0.0],
                dt_s=0.5, engine_speed_rad_per_s=[0.0, 0.0, 0.0, 90.0], engine_torque_nm=[1200.0, -150.0, 20.0, 300.0],
                retarder_power_w=[0.0, 60e3, 100.0, 0.0])
    v_mean = [20.0 + 0.5 * 0.4 * 0.5, 8.0 - 0.5 * 0.5 * 0.5, creep]
    w_gin = [v / veh.wheel_radius_m * veh.axle_ratio * veh.gear_ratios[g - 1] for v, g in zip(v_mean, (top, 3, 1))]
    tr.engine_speed_rad_per_s[:3] = [w_gin[0] + 4.0, w_gin[1], w_gin[2]]   # 4 rad/s of clutch slip in the first
    got = driveline_losses_w(veh, tr)
    for k, (g, p_ret) in enumerate([(top, 0.0), (3, 60e3), (1, 100.0)]):
        parts, wheel_w = _hand_losses(veh, g, v_mean[k], tr.engine_speed_rad_per_s[k], tr.engine_torque_nm[k], p_ret)
        assert got[k] == pytest.approx(sum(parts.values()), rel=1e-12)
        # engine power = driveline losses + retarder power + power at the wheels
        engine_w = tr.engine_torque_nm[k] * tr.engine_speed_rad_per_s[k]
        assert engine_w == pytest.approx(got[k] + p_ret + wheel_w, rel=1e-9)
    assert parts['axle'] > 0.0 and parts['retarder'] > 0.0
    assert got[0] > 4.0 * 1200.0    # the slip term is in
    assert got[3] == 0.0


def test_driveline_losses_take_the_mean_speed_over_the_step_never_below_standstill(veh):
    # Braking to standstill within the step: the mean speed is clipped at 0 and the losses are the torque-free
    # slip only.
    tr = _trace(gear=[1], speed_mps=[0.5], acceleration_mps2=[-2.0], dt_s=1.0, engine_speed_rad_per_s=[60.0],
                engine_torque_nm=[100.0])
    assert driveline_losses_w(veh, tr)[0] == pytest.approx(100.0 * 60.0)


def test_fuel_map_grid_holds_the_nodes_extends_above_full_load_and_cuts_below_drag(veh):
    # A copy of the map: the truck's own interpolator, built here (not one cached by an earlier test)
    import dataclasses
    fmap = veh.fuel_map.copy()
    f = fuel_interpolator(dataclasses.replace(veh, fuel_map=fmap))
    speeds = np.unique(fmap[:, 0])
    torques = np.unique(fmap[:, 1])
    np.testing.assert_allclose(f(fmap[:, :2]), fmap[:, 2], rtol=1e-12, atol=1e-15)
    # the speed line that ends lowest in torque: continued with its last slope above, zero below its first point
    ends = [fmap[np.isclose(fmap[:, 0], w), 1].max() for w in speeds]
    i = int(np.argmin(ends))
    line = fmap[np.isclose(fmap[:, 0], speeds[i])]
    line = line[np.argsort(line[:, 1])]
    above = torques[torques > line[-1, 1]]
    assert above.size
    slope = (line[-1, 2] - line[-2, 2]) / (line[-1, 1] - line[-2, 1])
    got = f(np.column_stack([np.full(above.size, speeds[i]), above]))
    np.testing.assert_allclose(got, line[-1, 2] + slope * (above - line[-1, 1]), rtol=1e-12)
    starts = [fmap[np.isclose(fmap[:, 0], w), 1].min() for w in speeds]
    j = int(np.argmax(starts))
    below = torques[torques < starts[j]]
    assert below.size
    assert np.all(f(np.column_stack([np.full(below.size, speeds[j]), below])) == 0.0)
    # bilinear between two speed lines at a torque both hold
    t = fmap[np.isclose(fmap[:, 0], speeds[1]), 1]
    t = t[np.isin(t, fmap[np.isclose(fmap[:, 0], speeds[2]), 1])][-1]
    lo = fmap[np.isclose(fmap[:, 0], speeds[1]) & (fmap[:, 1] == t), 2][0]
    hi = fmap[np.isclose(fmap[:, 0], speeds[2]) & (fmap[:, 1] == t), 2][0]
    mid = 0.25 * speeds[1] + 0.75 * speeds[2]
    assert float(f([[mid, t]])[0]) == pytest.approx(0.25 * lo + 0.75 * hi, rel=1e-12)
    # outside the grid the interpolator extrapolates linearly instead of refusing (the callers clip first)
    top = [[speeds[-1], torques[-1]], [speeds[-1], torques[-1] + 100.0], [speeds[-1] + 10.0, torques[-1]]]
    out = f(top)
    assert np.all(np.isfinite(out)) and out[1] > out[0]


def _hand_charge_air_w(veh, w, t, ambient_degc):
    load = min(max(t / np.max(veh.full_load_torque_nm), 0.0), 1.0)
    pr = 1.0 + 2.0 * load
    t1 = ambient_degc + 273.15
    t2 = t1 * (1.0 + (pr ** (0.4 / 1.4) - 1.0) / 0.75)
    t_im = t1 + 15.0
    m_air = 0.92 * pr * 101325.0 / (287.0 * t_im) * veh.displacement_m3 * w / (4.0 * math.pi)
    return max(m_air * 1005.0 * (t2 - t_im), 0.0)


def test_charge_air_heat_by_hand_and_its_bounds(veh):
    t_max = float(np.max(veh.full_load_torque_nm))
    w = np.array([140.0, 140.0, 200.0, 140.0, 0.0, 140.0])
    t = np.array([0.5 * t_max, t_max, t_max, 2.0 * t_max, t_max, -300.0])
    got = charge_air_heat_w(veh, w, t, 25.0)
    want = [_hand_charge_air_w(veh, wi, ti, 25.0) for wi, ti in zip(w, t)]
    np.testing.assert_allclose(got, want, rtol=1e-12)
    assert got[0] > 0.0 and got[1] > got[0] and got[2] > got[1]    # more load, more speed: more heat
    assert got[3] == got[1]          # the load is capped at full load
    assert got[4] == 0.0 and got[5] == 0.0   # no air flow; no boost (the cooler outlet is above the intake)
    # a warmer day: the same compression from a warmer intake, more heat
    assert float(charge_air_heat_w(veh, 140.0, t_max, 35.0)) > got[1]


def test_each_fuel_map_gets_its_own_interpolator_after_others_are_gone(veh):
    # Trucks loaded and dropped one after another (a study over trucks): each one's fuel is its own map's, never the
    # interpolator of an earlier map whose memory (and id) the new one happens to reuse.
    import dataclasses
    for k in range(1, 12):
        fmap = veh.fuel_map.copy()
        fmap[:, 2] *= k
        truck = dataclasses.replace(veh, fuel_map=fmap)
        np.testing.assert_allclose(fuel_interpolator(truck)(fmap[:, :2]), fmap[:, 2], rtol=1e-12, atol=1e-15)
        del truck, fmap
