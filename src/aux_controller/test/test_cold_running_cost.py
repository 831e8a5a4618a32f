"""
The engine's cold-running friction in the cost (2) (setting ``cold_running``).

The term against hand-computed values well below, at and above the warm reference (84 degC), the smoothing's
stated deviation from the truck's law, the cost's unit conversion, the NLP's parameters only when the term is on,
and the optimiser against a known trade-off: with the term the plan no longer stores the free cooling of a
descent as cold coolant that the loaded engine then pays for in friction.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from aux_common.cold_friction import ColdFriction
from aux_common.signals import ExternalSeries
from aux_controller.factory import apply_electrical
from aux_controller.model import (cold_friction_power_w, ColdRunning, ControlModelParams, ControlModelParamsError,
                                  warm_rubbing_power_w)
from aux_controller.nlp import NlpSolver
from aux_controller.problem import cold_running, cold_running_cost, cold_running_inputs
from aux_controller.settings import ControllerSettings, SettingsError

CR = ColdRunning()
P = ControlModelParams()
AMBIENT_DEGC = 25.0
ENGINE_RAD_PER_S = 1200.0 * 2.0 * math.pi / 60.0      # 1200 rpm, where the .vfld's Mdrag is -179 N m
WARM_RUBBING_W = 0.6 * 179.0 * ENGINE_RAD_PER_S       # 13 496 W


def _walther_by_hand(temp_degc, nu40=110.0, nu100=14.5):
    # log10 log10 (nu + 0.7) = A - B log10 T through the two points, as a 2x2 linear system
    m = np.array([[1.0, -math.log10(313.15)], [1.0, -math.log10(373.15)]])
    rhs = np.array([math.log10(math.log10(nu40 + 0.7)), math.log10(math.log10(nu100 + 0.7))])
    a, b = np.linalg.solve(m, rhs)
    return 10.0 ** (10.0 ** (a - b * math.log10(temp_degc + 273.15))) - 0.7


def _extra_by_hand(coolant_degc, smoothed=True):
    """[W] the extra friction at 1200 rpm, the min(T, 84) smoothed by 84 - 0.5 ln(1 + e^((84 - T) / 0.5)) or not."""
    n = math.log(0.56) / math.log(_walther_by_hand(80.0) / _walther_by_hand(50.0))
    t = 84.0 - 0.5 * math.log1p(math.exp((84.0 - coolant_degc) / 0.5)) if smoothed else min(coolant_degc, 84.0)
    return WARM_RUBBING_W * ((_walther_by_hand(t + 10.0) / _walther_by_hand(94.0)) ** n - 1.0)


# (coolant degC, extra friction W by hand, tolerance W): well below the reference (the law itself: 70 degC is
# 28 widths below, the smoothing 3e-13 K; 3.2 kW), at it (the smoothing's largest deviation: 0.35 K colder,
# 66 W) and 6 K above (the smoothing's tail: 3e-6 K, under a milliwatt)
CASES = [(70.0, 3169.3, 1.0), (84.0, 66.0, 1.0), (90.0, 0.0, 1e-3)]


@pytest.mark.parametrize('coolant_degc, expected_w, tol_w', CASES)
def test_extra_friction_by_hand_below_at_and_above_the_reference(coolant_degc, expected_w, tol_w):
    x1 = coolant_degc - AMBIENT_DEGC
    assert float(warm_rubbing_power_w(ENGINE_RAD_PER_S, CR)) == pytest.approx(WARM_RUBBING_W, rel=1e-12)
    got = float(cold_friction_power_w(x1, AMBIENT_DEGC, WARM_RUBBING_W, CR))
    assert got == pytest.approx(_extra_by_hand(coolant_degc), rel=1e-9, abs=1e-9)
    assert got == pytest.approx(expected_w, abs=tol_w)
    assert got >= 0.0


def test_the_nlp_s_symbolic_term_is_the_ledger_s_law_to_rounding():
    # The CasADi form (exp and log only, no pow: cheaper derivatives) against the NumPy law the ledger books,
    # 40-110 degC and two other oils; and the cost's function against cold_friction_power_w on floats.
    import casadi as ca
    temps = np.linspace(40.0, 110.0, 701)
    x = ca.SX.sym('x')
    for law in (ColdFriction(), ColdFriction(oil_viscosity_40c_mm2_per_s=60.0, oil_viscosity_100c_mm2_per_s=10.0),
                ColdFriction(friction_ratio_80_over_50=0.4, oil_above_coolant_k=0.0)):
        symbolic = np.array(ca.Function('r', [x], [law.rubbing_ratio(x)])(temps[None, :])).ravel()
        np.testing.assert_allclose(symbolic, law.rubbing_ratio(temps), rtol=1e-12)
        assert 'pow' not in str(law.rubbing_ratio(x))
    term = ca.Function('p', [x], [cold_friction_power_w(x, AMBIENT_DEGC, WARM_RUBBING_W, CR)])
    np.testing.assert_allclose(np.array(term(temps[None, :] - AMBIENT_DEGC)).ravel(),
                               cold_friction_power_w(temps - AMBIENT_DEGC, AMBIENT_DEGC, WARM_RUBBING_W, CR),
                               rtol=1e-12, atol=1e-9)


def test_well_below_the_reference_the_term_is_the_truck_s_law():
    # 70 degC by the unsmoothed law by hand; 74 degC is the hand case of doc/truck.md section 17
    assert _extra_by_hand(70.0, smoothed=False) == pytest.approx(_extra_by_hand(70.0), rel=1e-10)
    assert _extra_by_hand(74.0, smoothed=False) == pytest.approx(2.1e3, rel=0.05)   # doc/truck.md 17: 2.1 kW


def test_the_smoothing_deviates_by_at_most_its_stated_bound_and_never_credits():
    temps = np.linspace(60.0, 110.0, 5001)
    smooth = cold_friction_power_w(temps - AMBIENT_DEGC, AMBIENT_DEGC, WARM_RUBBING_W, CR)
    exact = np.array([_extra_by_hand(t, smoothed=False) for t in temps])
    dev = smooth - exact
    assert np.all(dev >= -1e-9)                               # the smoothed min lies below T: never cheaper
    assert dev.max() == pytest.approx(_extra_by_hand(84.0 - 0.5 * math.log(2.0), smoothed=False), rel=1e-3)
    assert abs(temps[dev.argmax()] - 84.0) < 0.02             # the largest deviation is at the reference
    assert dev[np.abs(temps - 84.0) > 2.0].max() < 2.0        # 2 K (4 widths) off the reference: 1.8 W
    assert np.all(smooth >= 0.0)


def test_cost_unit_and_no_cost_without_fuel():
    s, _ = apply_electrical(ControllerSettings().replace(cold_running=True), P, '48v_bsg_li_ion')
    eta, gmax = s.problem.generator_efficiency, s.problem.generator_max_power_w
    x1, inputs = 70.0 - AMBIENT_DEGC, (AMBIENT_DEGC, WARM_RUBBING_W)
    expected = _extra_by_hand(70.0) * eta / gmax
    assert float(cold_running_cost(s, CR, x1, inputs, 1.0)) == pytest.approx(expected, rel=1e-9)
    assert float(cold_running_cost(s, CR, x1, inputs, 0.0)) == 0.0      # no fuel injected: free, as the other loads
    assert float(cold_running_cost(s, CR, x1, inputs, 0.5)) == pytest.approx(
        0.5 * float(cold_running_cost(s, CR, x1, inputs, 1.0)), rel=1e-12)


def test_inputs_follow_the_predicted_engine_speed_or_the_cruise_speed():
    v = np.tile([90e3, 30e3, 22.0, 1200.0], (3, 1))
    cruise = cold_running_inputs(ExternalSeries(v, np.ones(3), 30.0), 3, CR)
    assert cruise[:, 0] == pytest.approx([30.0] * 3)
    assert cruise[:, 1] == pytest.approx([WARM_RUBBING_W] * 3)
    # 1600 rpm: Mdrag -235 N m; 1000 rpm: -160; at a stop nothing
    speeds = np.array([1600.0, 1000.0, 0.0]) * math.pi / 30.0
    got = cold_running_inputs(ExternalSeries(v, np.ones(3), 30.0, engine_speed_rad_per_s=speeds), 3, CR)
    assert got[:, 1] == pytest.approx([0.6 * 235.0 * speeds[0], 0.6 * 160.0 * speeds[1], 0.0], rel=1e-6)


def test_the_setting_switches_the_term_and_is_checked():
    assert cold_running(ControllerSettings()) is None
    assert cold_running(ControllerSettings().replace(cold_running=True)) == CR
    with pytest.raises(SettingsError, match='cold_running'):
        ControllerSettings().replace(cold_running='yes')


@pytest.mark.parametrize('change', [{'smoothing_k': 0.0}, {'smoothing_k': float('nan')},
                                    {'drag_torque_nm': (-10.0, 5.0)}, {'drag_speed_rpm': (1000.0, 900.0)}])
def test_bad_cold_running_constants_are_refused_with_their_name(change):
    with pytest.raises(ControlModelParamsError, match='cold running'):
        ColdRunning(**{**change, **({'drag_speed_rpm': (600.0, 900.0)} if 'drag_torque_nm' in change else {})})


def test_a_law_of_another_oil_changes_the_term():
    thinner = ColdRunning(law=ColdFriction(oil_viscosity_40c_mm2_per_s=70.0, oil_viscosity_100c_mm2_per_s=11.0))
    base = float(cold_friction_power_w(45.0, AMBIENT_DEGC, WARM_RUBBING_W, CR))
    assert float(cold_friction_power_w(45.0, AMBIENT_DEGC, WARM_RUBBING_W, thinner)) != pytest.approx(base, rel=1e-3)


def test_the_term_off_leaves_the_nlp_as_it_was():
    # per stage: V (4), D, B, FL and, with cold running only, its ambient and warm rubbing friction (2);
    # then x0 (2), band (4)
    n = 20
    base = ControllerSettings().replace(horizon_s=float(n), control_horizon_s=10.0)
    for on, per_stage in ((False, 7), (True, 9)):
        s, p = apply_electrical(base.replace(cold_running=on), P, '48v_bsg_li_ion')
        solver = NlpSolver(s, p)
        assert (solver.cold is not None) == on
        assert solver._P.numel() == per_stage * n + 6
        assert solver.stage_function.n_in() == (8 if on else 7)


# -- the optimiser against a known trade-off ---------------------------------------------------------------------

HORIZON_S = 400
DESCENT_S = 150


def _plan(on: bool):
    """
    The plan of a 150 s descent without fuel (60 kW into the coolant), then 250 s fuelled at 90 kW.

    48 V, from 88 degC, at 1200 rpm throughout. Limits 75-95 degC, so the terminal condition pulls to 85 degC,
    above the reference. Returns the plan and its coolant [degC].
    """
    s = ControllerSettings().replace(horizon_s=float(HORIZON_S), control_horizon_s=10.0, coolant_min_degc=75.0,
                                     cold_running=on)
    s, p = apply_electrical(s, P, '48v_bsg_li_ion')
    v = np.tile([90e3, 30e3, 22.0, 1200.0], (HORIZON_S, 1))
    v[:DESCENT_S, 0] = 60e3
    delta = np.ones(HORIZON_S)
    delta[:DESCENT_S] = 0.0
    data = ExternalSeries(v, delta, AMBIENT_DEGC, engine_speed_rad_per_s=np.full(HORIZON_S, ENGINE_RAD_PER_S))
    r = NlpSolver(s, p).solve_with_fallback(np.array([88.0 - AMBIENT_DEGC, 0.55]), data)
    assert r.success, r.status
    assert r.violation_s == 0.0
    return r, r.x[:, 0] + AMBIENT_DEGC


def test_with_the_term_the_plan_keeps_the_loaded_engine_warm():
    # Without the term the descent's free pumping is stored as cold coolant: measured 81.2 degC at its end, which
    # the fuelled stretch then rides on (0.55 kW of friction nobody pays). With it the plan pumps about half as
    # much in the descent and starts the loaded stretch at 87 degC, never below the reference on it.
    (old, c_old), (new, c_new) = _plan(False), _plan(True)
    assert c_old[DESCENT_S] < 82.5
    assert c_old[DESCENT_S:].min() < 82.5
    assert c_new[DESCENT_S] > c_old[DESCENT_S] + 4.0
    assert c_new[DESCENT_S:].min() > 84.0 - 0.5                 # at the reference, to the smoothing
    assert new.u[:DESCENT_S, 0].mean() < 0.7 * old.u[:DESCENT_S, 0].mean()
    # the price: more paid pumping on the loaded stretch (the stored cold is gone)
    assert new.u[DESCENT_S:, 0].mean() > old.u[DESCENT_S:, 0].mean()
