"""Auxiliary models: hand cases at fixed operating points, states (tank, A/C, clutch), parameter files."""
import dataclasses
import math

import numpy as np
import pytest

from aux_common.signals import TRACE_FIELDS, VehicleTrace
from aux_truck import auxiliaries as aux
from aux_truck.components import ViscousClutch

RPM = 2 * math.pi / 60


def constant_trace(n=3600, rpm=1400.0, speed_mps=20.0, heat_w=80e3, retarder_w=0.0, brake_w=0.0, ambient=20.0):
    values = {name: np.zeros(n) for name in TRACE_FIELDS}
    values.update(time_s=np.arange(n, dtype=float), engine_speed_rad_per_s=np.full(n, rpm * RPM),
                  speed_mps=np.full(n, speed_mps), engine_heat_to_coolant_w=np.full(n, heat_w),
                  retarder_heat_w=np.full(n, retarder_w), retarder_power_w=np.full(n, retarder_w),
                  brake_power_w=np.full(n, brake_w), ambient_temp_degc=np.full(n, ambient),
                  fuel_injected=np.ones(n), gear=np.full(n, 12), electrical_load_w=np.full(n, 1500.0))
    return VehicleTrace(route_name='const', **values)


@pytest.mark.parametrize('aux_set', ['new', 'old', 'vecto'])
def test_parameter_sets_load_with_sources(aux_set):
    params = aux.load_aux_params(aux_set)
    assert set(aux.AUX_NAMES) <= set(params)
    pump, fan, clutch = aux.water_pump(aux_set), aux.cooling_fan(aux_set), aux.fan_clutch(aux_set)
    assert pump.design_power_w > 0 and fan.design_power_w > 0 and isinstance(clutch, ViscousClutch)


def test_parameter_without_source_rejected(tmp_path):
    text = (aux.config_dir() / 'auxiliaries_new.yaml').read_text()
    bad = text.replace('cop: {value: 2.0, source: "estimate: R134a cab system at 20-30 C ambient"}',
                       'cop: {value: 2.0}')
    assert bad != text
    path = tmp_path / 'bad.yaml'
    path.write_text(bad)
    with pytest.raises(aux.AuxParamsError, match='ac_compressor.cop: no source given'):
        aux.load_aux_params(str(path))
    with pytest.raises(aux.AuxParamsError, match='unknown auxiliary set'):
        aux.load_aux_params('newest')


def test_water_pump_power_hand_case():
    # new set: 2550 W at 2250 rpm pump speed, belt 1.25: at 1400 rpm engine the pump turns 1750 rpm.
    tr = constant_trace(rpm=1400.0)
    p = aux.water_pump_power_w(tr, aux.load_aux_params('new')['water_pump'])
    np.testing.assert_allclose(p, 2550.0 * (1750.0 / 2250.0) ** 3, rtol=1e-5)
    lo, hi = aux.aux_min_max_power_at_1400rpm('new')['water_pump']
    assert lo == hi == pytest.approx(2550.0 * (1750.0 / 2250.0) ** 3, rel=1e-5)


def test_oil_pump_power_hand_case():
    tr = constant_trace(rpm=1400.0)
    p = aux.oil_pump_power_w(tr, aux.load_aux_params('new')['oil_pump'])
    hand = 5e5 * 7.5e-5 * (1400.0 * 1.1 / 60.0) / 0.6     # dp V n / eta
    np.testing.assert_allclose(p, hand)


def test_generator_power_is_electrical_over_efficiency():
    tr = constant_trace(n=2400)
    g = aux.load_aux_params('vecto')['generator']
    np.testing.assert_allclose(aux.generator_power_w(tr, g), 1200.0 / 0.7)
    g_new = aux.load_aux_params('new')['generator']
    load = aux.electrical_load_w(tr.time_s, g_new)
    assert np.mean(load) == pytest.approx(1200.0)         # VECTO's standard electric system, no fridge
    np.testing.assert_allclose(aux.generator_power_w(tr, g_new), load / 0.7)
    # the fridge model: base + fridge at 50 % duty over 2 periods
    with_fridge = dict(g_new, fridge_power_w=120.0)
    assert np.mean(aux.electrical_load_w(tr.time_s, with_fridge)) == pytest.approx(1200.0 + 0.5 * 120.0)


def test_compressor_duty_cycle_and_governor():
    tr = constant_trace(n=20000, rpm=1400.0)
    c = dict(aux.load_aux_params('new')['air_compressor'])
    res = aux.simulate_air_compressor(tr, c)
    # Steady cycling: delivered air = consumed air, so duty = consumption / delivery at 1400 rpm.
    assert res.duty_cycle == pytest.approx(c['base_consumption_nl_per_s'] / c['delivery_nl_per_s_at_1400rpm'], rel=0.02)
    assert res.tank_pressure_bar.min() >= c['cut_in_bar'] - 0.05
    assert res.tank_pressure_bar.max() <= c['cut_out_bar'] + 0.05
    mean = res.duty_cycle * c['loaded_power_w_at_1400rpm'] + (1 - res.duty_cycle) * c['unloaded_power_w_at_1400rpm']
    assert np.mean(res.power_w) == pytest.approx(mean)
    # Braking uses air: more brake applications, higher duty.
    brake = np.zeros(20000)
    brake[::60] = 50e3
    res_b = aux.simulate_air_compressor(dataclasses.replace(tr, brake_power_w=brake), c)
    extra = c['brake_application_nl'] / 60.0
    duty = (c['base_consumption_nl_per_s'] + extra) / c['delivery_nl_per_s_at_1400rpm']
    assert res_b.duty_cycle == pytest.approx(duty, rel=0.02)


def test_ac_cycling_duty_equals_load_over_capacity():
    tr = constant_trace(n=20000, ambient=30.0)
    a = aux.load_aux_params('new')['ac_compressor']
    power, on = aux.simulate_ac_compressor(tr, a)
    load = 100.0 * (30.0 - 22.0) + 1000.0 + 100.0
    assert np.mean(on) == pytest.approx(load / 5000.0, rel=0.02)
    assert np.mean(power) == pytest.approx(load / 2.0, rel=0.02)      # mean shaft power = load / COP
    assert np.count_nonzero(np.diff(on.astype(int)) == 1) > 10         # it cycles


def test_fan_clutch_engages_with_first_order_lag():
    params = aux.load_aux_params('new')['cooling_fan']
    clutch = aux.fan_clutch('new')
    fan = aux.cooling_fan('new')
    cool = constant_trace(heat_w=50e3)
    hot = constant_trace(heat_w=50e3, retarder_w=350e3)
    t_cool = aux.coolant_temperature_proxy_degc(cool, params['proxy'])
    t_hot = aux.coolant_temperature_proxy_degc(hot, params['proxy'])
    np.testing.assert_allclose(t_cool, 85.0)                            # ram air copes: thermostat regulates
    assert t_hot[-1] > 95.0
    # A step of the sensed temperature to full engagement: e(t) = 1 - exp(-t / tau).
    sensed = np.full(len(cool), 100.0)
    sensed[0] = 80.0
    e = aux.fan_engagement(cool, clutch, sensed)
    assert e[0] == 0.0
    assert e[1 + int(clutch.time_constant_s)] == pytest.approx(1.0 - math.exp(-1.0), abs=1e-9)
    # Engaged fan at 1400 rpm: fan at 0.95 x 1400 rpm, input power = fan power / speed ratio.
    p_cool = aux.cooling_fan_power_w(cool, params)
    p_hot = aux.cooling_fan_power_w(hot, params)
    fan_power = 41000.0 * (0.95 * 1400.0 / 2000.0) ** 3
    assert p_hot[-1] == pytest.approx(fan_power / 0.95, rel=1e-4)
    assert p_cool[-1] == pytest.approx(41000.0 * (0.2 * 1400.0 / 2000.0) ** 3 / 0.2, rel=1e-4)
    assert aux.aux_min_max_power_at_1400rpm('new')['cooling_fan'] == pytest.approx((p_cool[-1], fan_power / 0.95),
                                                                                   rel=1e-4)
    assert fan.drive_ratio == 1.0


def test_steering_pump_vecto_shares():
    tr = constant_trace(rpm=1260.0)
    s = aux.load_aux_params('vecto')['power_steering_pump']
    p = aux.power_steering_pump_power_w(tr, s)
    np.testing.assert_allclose(p, (300.0 + 367.0) * 1260.0 / 1400.0 + 120.0)   # ~ VECTO 270 + 330 + 120 W


@pytest.mark.parametrize('aux_set', ['new', 'old'])
def test_figure1_ranges(aux_set):
    ranges = aux.aux_min_max_power_at_1400rpm(aux_set)
    assert set(ranges) == set(aux.AUX_NAMES)
    for name, (lo, hi) in ranges.items():
        assert 0.0 <= lo <= hi, name
    assert ranges['cooling_fan'][1] > 5.0 * ranges['cooling_fan'][0]    # the clutch spans a wide range
    assert ranges['ac_compressor'][0] == 0.0 and ranges['air_compressor'][0] < ranges['air_compressor'][1]
    assert ranges['oil_pump'][0] == ranges['oil_pump'][1]
