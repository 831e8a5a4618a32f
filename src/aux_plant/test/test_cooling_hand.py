"""
Cooling-system pieces by hand, on the compiled equations (no route runs).

The thermostat's flow split, the electric pump's rise control, the sub-stepping of a long step.

Every expected figure is computed here from the parameter files, so the tests hold while the parameters change.
"""
import math

import numpy as np
import pytest

from aux_plant.cooling import CoolingModel, FLOOR_RISE_MARGIN_K, IDX, IN, N_INPUT, OUT
from aux_plant.plant_params import load_plant_params


@pytest.fixture
def mech():
    return CoolingModel(load_plant_params('mechanical'))


@pytest.fixture
def elec():
    return CoolingModel(load_plant_params('electric'))


def _input(n_eng, u1=0.0, u2=0.0, commanded=1.0, q_eng=50e3, speed=20.0, t_amb=20.0):
    u = np.zeros(N_INPUT)
    u[IN['speed_mps']], u[IN['engine_speed_rad_per_s']], u[IN['engine_heat_w']] = speed, n_eng, q_eng
    u[IN['ambient_temp_degc']] = t_amb
    u[IN['pump_command']], u[IN['fan_command']], u[IN['commanded']] = u1, u2, commanded
    return u


def _outputs(model, x, u):
    return np.asarray(model.outputs(x, u), dtype=float).ravel()


@pytest.mark.parametrize('opening', [0.0, 0.35, 1.0])
def test_thermostat_splits_the_pump_flow_between_radiator_and_bypass_by_hand(mech, opening):
    # Radiator path and bypass as parallel quadratic resistances, the leak opening on both, in series with the engine
    # and the retarder; the pump's head curve against the total (its own operating point, components.py).
    p = mech.params
    x = mech.initial_state(85.0, 20.0)
    x[IDX['thermostat_opening']] = opening
    n_eng = 150.0
    out = _outputs(mech, x, _input(n_eng))
    leak = p['thermostat.leak_opening']
    r_rad = (p['radiator.coolant_flow_resistance_pa_s2_per_m6']
             + p['thermostat.open_flow_resistance_pa_s2_per_m6'] / (leak + (1 - leak) * opening) ** 2)
    r_bp = p['thermostat.bypass_flow_resistance_pa_s2_per_m6'] / (leak + (1 - leak) * (1 - opening)) ** 2
    g_rad, g_bp = r_rad ** -0.5, r_bp ** -0.5
    r_total = (p['engine.flow_resistance_pa_s2_per_m6'] + p['retarder.flow_resistance_pa_s2_per_m6']
               + (g_rad + g_bp) ** -2)
    pump = p.pump()
    speed = min(n_eng * pump.drive_ratio, pump.max_speed_rad_per_s)
    m_cool = p['coolant.density_kg_per_m3'] * float(pump.operating_flow_m3_per_s(speed, r_total))
    assert out[OUT['coolant_flow_kg_per_s']] == pytest.approx(m_cool, rel=1e-9)
    assert out[OUT['radiator_coolant_flow_kg_per_s']] == pytest.approx(m_cool * g_rad / (g_rad + g_bp), rel=1e-9)
    # the flow through each path: the same pressure drop across both (parallel)
    m_rad = out[OUT['radiator_coolant_flow_kg_per_s']]
    rho = p['coolant.density_kg_per_m3']
    assert r_rad * (m_rad / rho) ** 2 == pytest.approx(r_bp * ((m_cool - m_rad) / rho) ** 2, rel=1e-9)


def test_thermostat_opening_moves_flow_to_the_radiator(mech):
    x = mech.initial_state(85.0, 20.0)
    shares = []
    for opening in (0.0, 0.2, 0.5, 0.8, 1.0):
        x[IDX['thermostat_opening']] = opening
        out = _outputs(mech, x, _input(150.0))
        shares.append(out[OUT['radiator_coolant_flow_kg_per_s']] / out[OUT['coolant_flow_kg_per_s']])
    assert np.all(np.diff(shares) > 0.0)
    assert 0.0 < shares[0] < 0.2 and 0.8 < shares[-1] < 1.0   # leaks both ways when closed or fully open


def _hot_metal_state(model, metal_above_k):
    x = model.initial_state(90.0, 20.0)
    x[IDX['engine_metal_temp_degc']] = 90.0 + metal_above_k
    return x


def _least_flow_for_rise(params, metal_above_k):
    # All volumes but the metal at the coolant temperature: the jacket inlet is at the coolant temperature and
    # rise(m) = (1 - exp(-UA / (m cp))) dT; the least flow for rise = target, solved for m by hand.
    target = params['engine.max_coolant_rise_k'] - FLOOR_RISE_MARGIN_K
    ua, cp = params['engine.metal_to_coolant_ua_w_per_k'], params['coolant.specific_heat_j_per_kg_k']
    return ua / (cp * -math.log(1.0 - target / metal_above_k)), target


@pytest.mark.parametrize('n_eng', [150.0, 5.0])
def test_the_electric_pump_runs_the_least_flow_that_holds_the_jacket_rise(elec, n_eng):
    # 15 K of metal above the coolant with the radiator flow asked for at almost nothing: at the floor flow the rise
    # would be 13.8 K against a 10 K limit, so the pump's control finds the least flow for the limit less its margin.
    # Also with the engine stopped (no floor: the heat soak after a stop), where only the rise control runs the pump.
    p = elec.params
    m_hand, target = _least_flow_for_rise(p, 15.0)
    x = _hot_metal_state(elec, 15.0)
    out = _outputs(elec, x, _input(n_eng, u1=0.01, q_eng=0.0))
    assert out[OUT['coolant_flow_kg_per_s']] > p['engine.min_coolant_flow_kg_per_s'] + 1.0
    assert out[OUT['coolant_flow_kg_per_s']] == pytest.approx(m_hand, rel=1e-3)
    assert target - 0.01 < out[OUT['engine_coolant_rise_k']] <= target + 1e-6
    # the valve still sends the radiator only what u1 asks for; the rest bypasses it
    assert out[OUT['radiator_coolant_flow_kg_per_s']] < 0.02 * out[OUT['coolant_flow_kg_per_s']]


def test_the_electric_pump_keeps_the_command_when_it_already_holds_the_rise(elec):
    # 5 K of metal above the coolant: the floor flow holds the rise; a command above the floor is kept as it is.
    p = elec.params
    x = _hot_metal_state(elec, 5.0)
    low = _outputs(elec, x, _input(150.0, u1=0.01, q_eng=0.0))
    assert low[OUT['coolant_flow_kg_per_s']] == pytest.approx(p['engine.min_coolant_flow_kg_per_s'], rel=1e-9)
    high = _outputs(elec, x, _input(150.0, u1=0.6, q_eng=0.0))
    assert high[OUT['pump_speed']] == pytest.approx(0.6, rel=1e-9)
    # and without floor protection the pump runs at the command, however hot the metal
    raw = CoolingModel(p.replace({'electric_drive.pump_floor_protection': False}))
    out = _outputs(raw, _hot_metal_state(raw, 15.0), _input(150.0, u1=0.2, q_eng=0.0))
    assert out[OUT['pump_speed']] == pytest.approx(0.2, rel=1e-9)


@pytest.mark.parametrize('dt_s', [0.5, 3.0, 4.0, 10.0, 31.0])
def test_a_step_is_its_sub_steps_in_chunks_of_at_most_eight(elec, dt_s):
    # As the docstring says: ceil(dt / max_substep) RK sub-steps, a step of more than 8 split into equal chunks of at
    # most 8 (the sub-step count rounded up per chunk).
    x = _hot_metal_state(elec, 8.0)
    u = _input(150.0, u1=0.4, u2=0.3)
    n = math.ceil(dt_s / elec.max_substep_s - 1e-9)
    assert elec.substeps(dt_s) == n
    chunks = math.ceil(n / 8)
    f = elec.integrator(math.ceil(n / chunks))
    want = x
    for _ in range(chunks):
        want = f(want, u, dt_s / chunks)
    np.testing.assert_allclose(elec.step(x, u, dt_s), np.asarray(want, dtype=float).ravel(), rtol=1e-13, atol=1e-9)
    assert elec.substeps(1e-3) == 1


@pytest.mark.parametrize('n_sub', [1, 8, 9, 17])
def test_a_step_with_its_outputs_ends_where_the_step_alone_ends(elec, n_sub):
    # One compiled call up to 8 sub-steps, the chunked step beyond: either way the state at the end of the step is the
    # step's own (9 sub-steps are two chunks of 5 in the step), and the outputs are those of that state.
    dt_s = n_sub * elec.max_substep_s
    assert elec.substeps(dt_s) == n_sub
    x = _hot_metal_state(elec, 8.0)
    u = _input(150.0, u1=0.4, u2=0.3, q_eng=120e3)
    x_new, out = elec.step_with_outputs(x, u, dt_s)
    np.testing.assert_allclose(x_new, elec.step(x, u, dt_s), rtol=1e-14, atol=1e-12)
    np.testing.assert_allclose(out, np.asarray(elec.outputs(x_new, u), dtype=float).ravel(), rtol=1e-12, atol=1e-9)


def _cold_radiator_state(model, metal_above_k, radiator_below_k, coolant_degc=93.0):
    # Metal above the coolant, the radiator's coolant colder than it, the retarder at the coolant temperature.
    x = model.initial_state(coolant_degc, 20.0)
    x[IDX['engine_metal_temp_degc']] = coolant_degc + metal_above_k
    x[IDX['radiator_temp_degc']] = coolant_degc - radiator_below_k
    return x


def _jacket_effectiveness(params, m_kg_per_s, ua_name):
    return 1.0 - math.exp(-params[ua_name] / (m_kg_per_s * params['coolant.specific_heat_j_per_kg_k']))


def _radiator_share_for_rise(params, m_cool, metal_above_k, radiator_below_k):
    # The rise at pump flow m with a share r of it from the radiator, by hand: the inlet mixes radiator return and
    # bypass, T_in = T_c - r dT_rad; the retarder exchanger (oil at T_c) warms it to T_j = T_in + eps_r (T_c - T_in);
    # the jacket gives rise = eps_m (T_m - T_j). Solved for rise = target.
    target = params['engine.max_coolant_rise_k'] - FLOOR_RISE_MARGIN_K
    eps_m = _jacket_effectiveness(params, m_cool, 'engine.metal_to_coolant_ua_w_per_k')
    eps_r = _jacket_effectiveness(params, m_cool, 'retarder.to_coolant_ua_w_per_k')
    t_c = 0.0   # temperatures relative to the coolant's
    t_j = metal_above_k - target / eps_m
    t_in = (t_j - eps_r * t_c) / (1.0 - eps_r)
    return (t_c - t_in) / radiator_below_k, target, eps_m


def test_the_valve_passes_only_the_radiator_flow_whose_rise_the_full_pump_holds(elec):
    # Full radiator flow asked for with the radiator 40 K below the coolant and the metal 6 K above it: the whole
    # pump flow from the radiator would take the rise to 14 K at full pump speed, more than the pump can do. The
    # valve passes the share that holds the rise at the limit less its margin, by hand, and bypasses the rest.
    p = elec.params
    out = _outputs(elec, _cold_radiator_state(elec, 6.0, 40.0), _input(150.0, u1=1.0, q_eng=0.0))
    m_full = out[OUT['coolant_flow_kg_per_s']]
    assert out[OUT['pump_speed']] == pytest.approx(1.0, rel=1e-12)
    share, target, eps_m = _radiator_share_for_rise(p, m_full, 6.0, 40.0)
    assert eps_m * (6.0 + 40.0) > target + 4.0          # the case: the whole flow from the radiator is far too much
    assert 0.1 < share < 0.9
    assert out[OUT['radiator_coolant_flow_kg_per_s']] == pytest.approx(share * m_full, rel=1e-9)
    assert out[OUT['engine_coolant_rise_k']] == pytest.approx(target, abs=1e-9)
    # and the inlet temperature is the mix of that radiator share with the bypass
    assert out[OUT['engine_inlet_temp_degc']] == pytest.approx(93.0 - share * 40.0, abs=1e-9)


def test_the_valve_passes_all_the_radiator_flow_asked_for_when_the_pump_holds_the_rise(elec):
    # The same cold radiator with a radiator flow the full pump holds (a share below the hand-computed one): all of
    # it passes, and with a warm radiator the whole pump flow does.
    p = elec.params
    x = _cold_radiator_state(elec, 6.0, 40.0)
    full = _outputs(elec, x, _input(150.0, u1=1.0, q_eng=0.0))
    share, target, _ = _radiator_share_for_rise(p, full[OUT['coolant_flow_kg_per_s']], 6.0, 40.0)
    u1 = 0.8 * share
    out = _outputs(elec, x, _input(150.0, u1=u1, q_eng=0.0))
    assert out[OUT['radiator_coolant_flow_kg_per_s']] == pytest.approx(u1 * full[OUT['coolant_flow_kg_per_s']],
                                                                       rel=1e-9)
    assert out[OUT['engine_coolant_rise_k']] <= target + 1e-6
    warm = _outputs(elec, _cold_radiator_state(elec, 6.0, 5.0), _input(150.0, u1=1.0, q_eng=0.0))
    assert warm[OUT['radiator_coolant_flow_kg_per_s']] == pytest.approx(warm[OUT['coolant_flow_kg_per_s']], rel=1e-12)


def test_the_valve_closes_the_radiator_when_even_the_bypass_alone_passes_the_rise(elec):
    # Metal so far above the coolant that the full pump flow, all of it through the bypass, passes the rise limit:
    # the valve sends nothing to the radiator (the rise is then the pump's size limit, eps_m dT_metal, by hand).
    p = elec.params
    m_full = _outputs(elec, _cold_radiator_state(elec, 6.0, 40.0), _input(150.0, u1=1.0))[OUT['coolant_flow_kg_per_s']]
    target = p['engine.max_coolant_rise_k'] - FLOOR_RISE_MARGIN_K
    eps_m = _jacket_effectiveness(p, m_full, 'engine.metal_to_coolant_ua_w_per_k')
    metal_above_k = 1.5 * target / eps_m
    out = _outputs(elec, _cold_radiator_state(elec, metal_above_k, 40.0), _input(150.0, u1=1.0, q_eng=0.0))
    assert out[OUT['radiator_coolant_flow_kg_per_s']] == 0.0
    assert out[OUT['engine_coolant_rise_k']] == pytest.approx(eps_m * metal_above_k, rel=1e-9)


def test_without_its_rise_protection_the_valve_passes_what_is_asked_for(elec):
    # the plant before the valve's limit: the pump at full speed, the whole flow from the cold radiator, the rise 14 K
    raw = CoolingModel(elec.params.replace({'electric_drive.valve_rise_protection': False}))
    out = _outputs(raw, _cold_radiator_state(raw, 6.0, 40.0), _input(150.0, u1=1.0, q_eng=0.0))
    assert out[OUT['radiator_coolant_flow_kg_per_s']] == pytest.approx(out[OUT['coolant_flow_kg_per_s']], rel=1e-12)
    assert out[OUT['engine_coolant_rise_k']] > 12.0
