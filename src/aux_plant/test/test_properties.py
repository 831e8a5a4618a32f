"""
Physics invariants of the truth plant for any valid input (hypothesis property-based tests).

Energy balances with independently computed terms, monotonicity in the commands, bounds. They are written against
behaviour any sane plant has (conservation, monotonicity, bounds), with every figure computed from the parameter
files, so they hold while the parameters change. Deterministic (derandomize, no example database) and bounded in
examples, so they are fast and repeatable; the strategy bounds are the plant's documented input ranges.
"""
import math

from hypothesis import assume, given, settings, strategies as st
import numpy as np
import pytest

from aux_plant.cooling import CoolingModel, crossflow_unmixed_effectiveness, IDX, IN, N_INPUT, OUT
from aux_plant.electrical import ElectricalSystem
from aux_plant.plant_params import load_plant_params

FAST = settings(max_examples=40, deadline=None, derandomize=True, database=None)

ELECTRIC = load_plant_params('electric')
ELECTRICAL = ElectricalSystem(ELECTRIC)
BUF = ELECTRICAL.buffer


@pytest.fixture(scope='module')
def cooling():
    return CoolingModel(ELECTRIC)


def finite(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


# -- the electrical buffer and bus ------------------------------------------------------------------------------------

soc_s = finite(BUF.soc_min, BUF.soc_max)
dt_s = finite(0.1, 10.0)
load_s = finite(0.0, 20e3)
speed_s = finite(0.0, 2500.0 * math.pi / 30.0)   # engine speed 0..2500 rpm [rad/s]
cmd_s = finite(0.0, 1.0)


@FAST
@given(soc=soc_s, dt=dt_s, load=load_s, n_eng=speed_s, cmd=st.one_of(st.none(), cmd_s))
def test_bus_and_buffer_energy_balance_and_bounds(soc, dt, load, n_eng, cmd):
    """
    Stored energy change = (terminal power - k P^2) dt; generator + unserved = loads + buffer; all within limits.

    The loss is computed here from the parameter k, the stored energy from the SOC change and the capacity.
    """
    r = ELECTRICAL.step(soc, dt, load, n_eng, cmd)
    assert BUF.soc_min <= r.soc <= BUF.soc_max
    loss = BUF.k_per_w * r.buffer_power_w ** 2
    assert r.buffer_loss_w == pytest.approx(loss, rel=1e-9, abs=1e-9)
    stored_j = (r.soc - soc) * BUF.capacity_j
    assert stored_j == pytest.approx((r.buffer_power_w - loss) * dt, rel=1e-9, abs=1e-6 * BUF.capacity_j * 1e-6)
    assert r.generator_power_w + r.unserved_power_w == pytest.approx(load + r.buffer_power_w, rel=1e-12, abs=1e-9)
    assert 0.0 <= r.generator_power_w <= float(ELECTRICAL.generator.available_power_w(n_eng)) + 1e-9
    assert r.unserved_power_w >= 0.0
    assert -BUF.discharge_power_max_w - 1e-9 <= r.buffer_power_w <= BUF.charge_power_max_w + 1e-9
    if r.generator_power_w > 0.0:   # the engine pays at least the electrical output
        assert r.generator_input_power_w >= r.generator_power_w
    else:
        assert r.generator_input_power_w == 0.0


@FAST
@given(soc=soc_s, dt=dt_s, load=load_s, n_eng=speed_s, a=cmd_s, b=cmd_s)
def test_more_generator_power_never_lowers_the_charge_rate(soc, dt, load, n_eng, a, b):
    lo, hi = sorted((a, b))
    r_lo, r_hi = ELECTRICAL.step(soc, dt, load, n_eng, lo), ELECTRICAL.step(soc, dt, load, n_eng, hi)
    assert r_hi.soc >= r_lo.soc - 1e-15
    assert r_hi.buffer_power_w >= r_lo.buffer_power_w - 1e-9
    assert r_hi.generator_power_w >= r_lo.generator_power_w - 1e-9


@FAST
@given(soc=soc_s, dt=dt_s, p=finite(-1e6, 1e6))
def test_buffer_power_limits_keep_the_charge_in_its_window(soc, dt, p):
    """Any terminal power clipped into power_limits_w keeps the SOC within [soc_min, soc_max] (before the clamp)."""
    p_min, p_max = BUF.power_limits_w(soc, dt)
    assert p_min <= 0.0 <= p_max
    q = min(max(p, p_min), p_max)
    new = soc + float(BUF.stored_rate_w(q)) * dt / BUF.capacity_j
    tol = 1e-9
    assert BUF.soc_min - tol <= new <= BUF.soc_max + tol


# -- the cooling system ------------------------------------------------------------------------------------------------

def cooling_input(speed, n_eng, q_eng, q_ret, q_cac, t_amb, u1, u2):
    u = np.zeros(N_INPUT)
    u[IN['speed_mps']], u[IN['engine_speed_rad_per_s']] = speed, n_eng
    u[IN['engine_heat_w']], u[IN['retarder_heat_w']], u[IN['charge_air_heat_w']] = q_eng, q_ret, q_cac
    u[IN['ambient_temp_degc']] = t_amb
    u[IN['pump_command']], u[IN['fan_command']], u[IN['commanded']] = u1, u2, 1.0
    return u


operating = st.fixed_dictionaries({
    'speed': finite(0.0, 30.0), 'n_eng': finite(60.0, 220.0), 'q_eng': finite(0.0, 200e3),
    'q_ret': finite(0.0, 300e3), 'q_cac': finite(0.0, 60e3), 't_amb': finite(-20.0, 45.0),
    'coolant_rise_k': finite(5.0, 90.0)})


@FAST
@given(op=operating, u1=cmd_s, u2=cmd_s)
def test_cooling_heat_balance_with_the_radiator_from_its_effectiveness(cooling, op, u1, u2):
    """
    d(stored heat)/dt = engine heat + accepted retarder heat - radiator heat, the radiator's heat recomputed here.

    The radiator heat is eps-NTU (crossflow_unmixed_effectiveness) from the plant's own outputs: its UA, the radiator
    coolant and air flows and the air inlet temperature; the stored heat rate from the state derivatives and the heat
    capacities of the parameter file. Over a step the stored heat change equals the accumulated heat in minus
    rejected (linear invariant of the integrator).
    """
    x = cooling.initial_state(op['t_amb'] + op['coolant_rise_k'], op['t_amb'])
    u = cooling_input(op['speed'], op['n_eng'], op['q_eng'], op['q_ret'], op['q_cac'], op['t_amb'], u1, u2)
    out = np.asarray(cooling.outputs(x, u), dtype=float).ravel()
    dx = np.asarray(cooling.rhs(x, u), dtype=float).ravel()
    v = ELECTRIC.values
    c_air = out[OUT['air_flow_kg_per_s']] * v['air.specific_heat_j_per_kg_k']
    c_cool = max(out[OUT['radiator_coolant_flow_kg_per_s']], 1e-6) * v['coolant.specific_heat_j_per_kg_k']
    c_min, c_max = min(c_air, c_cool), max(c_air, c_cool)
    eps = float(crossflow_unmixed_effectiveness(out[OUT['radiator_ua_w_per_k']] / c_min, c_min / c_max))
    assert 0.0 <= eps <= 1.0
    q_rad = eps * c_min * (x[IDX['coolant_temp_degc']] - out[OUT['radiator_air_in_temp_degc']])
    assert out[OUT['radiator_heat_w']] == pytest.approx(q_rad, rel=1e-9, abs=1e-6)
    stored_rate = float(dx[:4] @ cooling.capacities_j_per_k)
    heat_in = op['q_eng'] + out[OUT['retarder_heat_accepted_w']]
    assert 0.0 <= out[OUT['retarder_heat_accepted_w']] <= op['q_ret'] + 1e-9
    assert stored_rate == pytest.approx(heat_in - q_rad, rel=1e-9, abs=1e-6 * max(heat_in, abs(q_rad), 1.0))
    x1 = cooling.step(x, u, 2.0)
    d_stored = float(cooling.stored_heat_j(x1)[0] - cooling.stored_heat_j(x)[0])
    heat_in_j = x1[IDX['heat_in_j']] - x[IDX['heat_in_j']]
    accumulated = heat_in_j - (x1[IDX['heat_rejected_j']] - x[IDX['heat_rejected_j']])
    assert d_stored == pytest.approx(accumulated, rel=1e-9, abs=1e-6 * max(abs(accumulated), 1.0))


@FAST
@given(op=operating, a=cmd_s, b=cmd_s, fan=cmd_s)
def test_more_pump_flow_never_heats_the_engine(cooling, op, a, b, fan):
    """
    From a consistent state (all volumes at the coolant temperature), a faster pump never ends a step warmer.

    Where the radiator cools at all: its air, warmed by the charge-air cooler, is colder than the coolant (found by
    this test: at 5 K above ambient, standstill and 1.5 kW of charge air, the air reaches the radiator warmer than the
    coolant and more flow rightly carries more of that heat in).
    """
    lo, hi = sorted((a, b))
    x = cooling.initial_state(op['t_amb'] + op['coolant_rise_k'], op['t_amb'])
    # Without retarder heat: with it, more flow through the retarder's oil-water exchanger rightly moves more of the
    # oil's stored heat into the coolant (exchangers in series, eps = 1 - exp(-UA / (m cp))).
    args = (op['speed'], op['n_eng'], op['q_eng'], 0.0, op['q_cac'], op['t_amb'])
    for u1 in (lo, hi):
        out = np.asarray(cooling.outputs(x, cooling_input(*args, u1, fan)), dtype=float).ravel()
        # at least 1 K colder: within a step the coolant must not cool to the air's temperature
        assume(out[OUT['radiator_air_in_temp_degc']] < x[IDX['coolant_temp_degc']] - 1.0)
    x_lo = cooling.step(x, cooling_input(*args, lo, fan), 10.0)
    x_hi = cooling.step(x, cooling_input(*args, hi, fan), 10.0)
    out_lo = np.asarray(cooling.outputs(x, cooling_input(*args, lo, fan)), dtype=float).ravel()
    out_hi = np.asarray(cooling.outputs(x, cooling_input(*args, hi, fan)), dtype=float).ravel()
    assert out_hi[OUT['coolant_flow_kg_per_s']] >= out_lo[OUT['coolant_flow_kg_per_s']] - 1e-12
    # The engine's metal, not the coolant: more flow carries the metal's heat into the coolant faster, so the coolant
    # itself may end a step warmer (found by this test: standstill, no fan, 2.4 kW into the metal: +2e-6 K).
    assert x_hi[IDX['engine_metal_temp_degc']] <= x_lo[IDX['engine_metal_temp_degc']] + 1e-9


@FAST
@given(op=operating, a=cmd_s, b=cmd_s, pump=cmd_s)
def test_more_fan_never_heats_the_engine(cooling, op, a, b, pump):
    """More fan speed never ends a step warmer (where the radiator's air is colder than the coolant, as above)."""
    lo, hi = sorted((a, b))
    x = cooling.initial_state(op['t_amb'] + op['coolant_rise_k'], op['t_amb'])
    args = (op['speed'], op['n_eng'], op['q_eng'], op['q_ret'], op['q_cac'], op['t_amb'])
    for u2 in (lo, hi):
        out = np.asarray(cooling.outputs(x, cooling_input(*args, pump, u2)), dtype=float).ravel()
        assume(out[OUT['radiator_air_in_temp_degc']] < x[IDX['coolant_temp_degc']])
    x_lo = cooling.step(x, cooling_input(*args, pump, lo), 10.0)
    x_hi = cooling.step(x, cooling_input(*args, pump, hi), 10.0)
    out_lo = np.asarray(cooling.outputs(x, cooling_input(*args, pump, lo)), dtype=float).ravel()
    out_hi = np.asarray(cooling.outputs(x, cooling_input(*args, pump, hi)), dtype=float).ravel()
    assert out_hi[OUT['air_flow_kg_per_s']] >= out_lo[OUT['air_flow_kg_per_s']] - 1e-12
    assert x_hi[IDX['coolant_temp_degc']] <= x_lo[IDX['coolant_temp_degc']] + 1e-9


@FAST
@given(op=operating, u1=cmd_s, u2=cmd_s, dt=finite(0.1, 20.0))
def test_cooling_states_and_outputs_stay_in_their_ranges(cooling, op, u1, u2, dt):
    x = cooling.initial_state(op['t_amb'] + op['coolant_rise_k'], op['t_amb'])
    u = cooling_input(op['speed'], op['n_eng'], op['q_eng'], op['q_ret'], op['q_cac'], op['t_amb'], u1, u2)
    x1 = cooling.step(x, u, dt)
    out = np.asarray(cooling.outputs(x1, u), dtype=float).ravel()
    assert np.all(np.isfinite(x1)) and np.all(np.isfinite(out))
    assert 0.0 <= x1[IDX['thermostat_opening']] <= 1.0
    assert 0.0 <= x1[IDX['clutch_engagement']] <= 1.0
    # the pump runs at least as fast as u1 asks (u1 is the radiator's flow; the pump's own control adds the floor)
    assert u1 - 1e-9 <= out[OUT['pump_speed']] <= 1.0 + 1e-9 and out[OUT['fan_speed']] == pytest.approx(u2)
    assert 0.0 <= out[OUT['radiator_coolant_flow_kg_per_s']] <= out[OUT['coolant_flow_kg_per_s']] + 1e-12
    assert out[OUT['pump_power_w']] >= 0.0 and out[OUT['fan_power_w']] >= 0.0
    # the radiator never heats the coolant above its inlet air temperature's side: heat flows from hot to cold
    assert np.sign(out[OUT['radiator_heat_w']]) == np.sign(x1[IDX['coolant_temp_degc']]
                                                           - out[OUT['radiator_air_in_temp_degc']]) or \
        out[OUT['radiator_heat_w']] == 0.0
