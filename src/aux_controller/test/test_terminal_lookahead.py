"""
The charge's terminal price from the free energy predicted after the horizon (``terminal_soc_value: lookahead``).

The price over the SOC correction's is 1 less the share of the band [x2_min, x2_max] from which the buffer, followed
past the horizon under the policy that buys nothing, reaches the top before the bottom (doc/controller.md 4). Hand
cases on made-up tails (no generator loss, no pump or fan power, so the SOC path is c8 u3 - c9 v4 per second), the
term in the NLP, and two 3-stage optima: nothing free after the horizon (the plan keeps the charge) and a long fuel
cut after it (the plan spends it).
"""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from support.terminal_cases import AMBIENT_DEGC, BARE, LOAD_W, P, solve_held, tail, V2_W, V3_M_PER_S, X_MAX, X_MIN

from aux_common.interfaces import PlantSnapshot, Prediction
from aux_common.signals import ExternalSeries, N_X
from aux_controller import instances
from aux_controller.lookahead import free_charge_path, lookahead_price, overflow_share
from aux_controller.model import ControlModelParams, f1, psi_c
from aux_controller.nlp import NlpSolver
from aux_controller.problem import state_bounds
from aux_controller.receding_horizon import OptimalController
from aux_controller.settings import ControllerSettings, SettingsError

S0 = ControllerSettings().replace(horizon_s=3.0, control_horizon_s=1.0, terminal_soc_value='lookahead')


@pytest.fixture(autouse=True)
def new_instances():
    instances.clear()
    yield
    instances.clear()


def price(series, settings=S0, params=BARE):
    return lookahead_price(settings, params, None, series, X_MIN, X_MAX)


def test_nothing_free_ahead_is_the_full_price():
    """Fuel injected throughout the window: the buffer only drains, no end state overflows; also with no tail."""
    assert price(tail(np.ones(600), load_w=1200.0)) == 1.0
    assert price(tail(np.ones(600))) == 1.0
    assert price(tail([])) == 1.0


def test_free_energy_over_the_band_is_the_floor():
    """A 600 s fuel cut at 10 kW fills 1.67 SOC, more than the 0.7 band from any state: the price is 0."""
    assert price(tail(np.zeros(600))) == 0.0
    # with the 1 kW load it still fills 600 * (1/360 - 1/3600) = 1.5 SOC
    assert price(tail(np.zeros(600), load_w=1000.0), params=ControlModelParams()) == 0.0


def test_a_short_fuel_cut_lowers_the_price_by_its_share_of_the_band():
    """63 s at u3 = 1 is 0.175 SOC, a quarter of the band: the top quarter overflows, the price is 0.75."""
    assert free_charge_path(S0, BARE, None, tail(np.zeros(63)), 1.0)[-1] == pytest.approx(0.175, rel=1e-12)
    assert price(tail(np.r_[np.ones(100), np.zeros(63), np.ones(100)])) == pytest.approx(0.75, abs=1e-3)


def test_the_load_before_the_fuel_cut_counts():
    """
    The load before the cut keeps end states from overflowing; the order matters.

    1 kW for 360 s (-0.1 SOC), then 120 s of fuel cut (+0.3 at 1/360 - 1/3600 per s): an end state x overflows only if
    x - 0.1 stays above 0.2 and x + 0.2 passes 0.9, so x > 0.7: the price is 1 - 0.2 / 0.7. The other order (fuel cut
    first) loses x > 0.6: 1 - 0.3 / 0.7.
    """
    load_first = tail(np.r_[np.ones(360), np.zeros(120)], load_w=1000.0)
    assert price(load_first) == pytest.approx(1.0 - 0.2 / 0.7, abs=1e-3)
    cut_first = tail(np.r_[np.zeros(120), np.ones(360)], load_w=1000.0)
    assert price(cut_first) == pytest.approx(1.0 - 0.3 / 0.7, abs=1e-3)
    # the diagnostic with the buffer held while fuel is injected: only the +0.3 of the cut counts, in either order
    held = free_charge_path(S0, BARE, None, load_first, 1.0, draw=False)
    assert held[-1] == pytest.approx(0.3, rel=1e-12) and held.min() == 0.0
    assert 1.0 - overflow_share(held, X_MIN, X_MAX) == pytest.approx(1.0 - 0.3 / 0.7, abs=1e-3)


def test_braking_and_the_buffer_limit_bound_the_free_power():
    """
    Braking power (free_energy braking) and the buffer's charge limit cap the free charge.

    3.57 kW of braking x 0.7 is u3 = 0.25, so 63 s fill 0.04375 (the price 1 - 0.0625); a 2.5 kW charge limit does
    the same under 'paper'.
    """
    braking = tail(np.zeros(63), braking_w=np.full(63, 2500.0 / 0.7))
    assert price(braking, S0.replace(free_energy='braking')) == pytest.approx(1.0 - 0.0625, abs=1e-3)
    assert price(braking, S0) == pytest.approx(0.75, abs=1e-3)   # 'paper': all of the rating is free
    limited = S0.replace(buffer_charge_power_max_w=2500.0)
    assert price(tail(np.zeros(63)), limited) == pytest.approx(1.0 - 0.0625, abs=1e-3)


def test_overflow_share_on_a_hand_path():
    """
    The overflowing share of the band on three hand paths.

    Up 0.35 at once: the top half of [0, 0.7] overflows. Down 0.5, then up to +0.3: x < 0.5 reaches the bottom
    first, x > 0.4 the top, so x > 0.5 overflows (2/7); down 0.35 and back to 0: nothing does.
    """
    assert overflow_share(np.array([0.0, 0.35]), 0.0, 0.7, points=1000) == pytest.approx(0.5, abs=1e-3)
    assert overflow_share(np.array([0.0, -0.5, 0.3]), 0.0, 0.7, points=1000) == pytest.approx(0.2 / 0.7, abs=1e-3)
    assert overflow_share(np.array([0.0, -0.35, 0.0]), 0.0, 0.7, points=1000) == 0.0


def test_the_term_is_the_recharge_value_times_the_price():
    """In the NLP the SOC part is price x the recharge value; the coolant part is the same."""
    params = ControlModelParams()
    look = NlpSolver(S0, params, state_constraints='hard')
    rech = NlpSolver(S0.replace(terminal_soc_value='recharge'), params, state_constraints='hard')
    x0, x, band = ca.SX.sym('x0', N_X), ca.SX.sym('x', N_X), ca.SX.sym('band', 4)
    f_look = ca.Function('t', [x, band, look._price], [look._terminal(x0, x / look._xs, band, [])])
    f_rech = ca.Function('t', [x, band], [rech._terminal(x0, x / rech._xs, band, [])])
    b = state_bounds(S0, AMBIENT_DEGC)
    bands = np.array([b.x1_min, b.x1_max, b.x2_min, b.x2_max])
    mid = b.x_mid
    coolant = float(f_rech([mid[0] + 2.0, mid[1]], bands))
    for d in (-0.1, 0.0, 0.2):
        full = float(f_rech([mid[0] + 2.0, mid[1] + d], bands)) - coolant
        assert full == pytest.approx(-d / params.c8, rel=1e-12, abs=1e-9)
        for phi in (0.0, 0.3, 1.0):
            value = float(f_look([mid[0] + 2.0, mid[1] + d], bands, phi))
            assert value == pytest.approx(coolant + phi * full, rel=1e-12, abs=1e-9)
    assert NlpSolver(S0.replace(terminal_soc_value='recharge'), params)._price is None


def solve(after):
    return solve_held(S0, after)


def test_nothing_free_after_the_horizon_the_plan_keeps_the_charge():
    """Fuel injected after the horizon too: the full price, so the plan pays the load and ends at mid-band."""
    balance = (P.c9 * LOAD_W + psi_c(S0.problem.pump_min, S0.problem.fan_min, P)) / P.c8
    r, mid = solve(np.ones(600))
    assert r.extra['terminal_price'] == 1.0 and 'lookahead_short_s' not in r.extra
    assert abs(r.x[-1, 1] - mid[1]) < 2e-5   # a draw of all the load would be 8.3e-4
    np.testing.assert_allclose(r.u[:, 2], balance, rtol=0.03)


def test_a_long_fuel_cut_after_the_horizon_the_plan_spends_the_charge():
    """600 s without fuel after the horizon refill the band from anywhere: price 0, the battery carries the load."""
    balance = (P.c9 * LOAD_W + psi_c(S0.problem.pump_min, S0.problem.fan_min, P)) / P.c8
    r, mid = solve(np.zeros(600))
    assert r.extra['terminal_price'] == 0.0
    assert r.x[-1, 1] < mid[1] - 7e-4 and np.all(r.u[:, 2] < 0.01 * balance)


def test_a_prediction_without_a_tail_is_priced_in_full_and_says_so():
    """Only the horizon predicted: the price from nothing (1), the 600 s missing in the result."""
    r, mid = solve([])
    assert r.extra['terminal_price'] == 1.0 and r.extra['lookahead_short_s'] == 600.0
    assert abs(r.x[-1, 1] - mid[1]) < 2e-5


def _prediction(t_s, n):
    b = state_bounds(S0, AMBIENT_DEGC)
    heat_w = -f1(b.x_mid[0], S0.problem.pump_min, S0.problem.fan_min, 0.0, V2_W, V3_M_PER_S, P) / P.c1
    v = np.tile([heat_w, V2_W, V3_M_PER_S, LOAD_W], (n, 1))
    delta = np.r_[np.ones(3), np.zeros(n - 3)]
    return Prediction(t_s, ExternalSeries(v, delta, AMBIENT_DEGC, None), 'oracle'), b


def test_the_controller_passes_the_tail_and_reports_a_short_prediction_once():
    """The solver gets the fuel cut after the horizon; a prediction shorter than horizon + look-ahead is told once."""
    ctrl = OptimalController(S0, P)
    pred, b = _prediction(0.0, 3 + 600)
    state = PlantSnapshot(0.0, b.x_mid[0] + AMBIENT_DEGC, b.x_mid[1], AMBIENT_DEGC, LOAD_W)
    ctrl.update(0.0, state, pred)
    assert ctrl.last_result.extra['terminal_price'] == 0.0 and 'look-ahead' not in ctrl.status().status
    ctrl.reset()
    short, _ = _prediction(0.0, 3 + 100)
    ctrl.update(0.0, state, short)
    assert 0.0 < ctrl.last_result.extra['terminal_price'] < 1.0   # the 100 s cut it holds: 0.227 SOC of 0.7
    assert ctrl.last_result.extra['lookahead_short_s'] == 500.0
    assert 'look-ahead 603 s' in ctrl.status().status
    ctrl.update(1.0, state, short)
    assert 'look-ahead' not in ctrl.status().status


def test_the_settings_and_the_predictions_length():
    """With lookahead the predictions are horizon + look-ahead long, else the horizon; a bad length is refused."""
    assert ControllerSettings().problem.prediction_horizon_s == 600.0
    s = ControllerSettings().replace(terminal_soc_value='lookahead')
    assert s.problem.prediction_horizon_s == 1200.0 and s.problem.lookahead_steps == 600
    assert s.replace(terminal_lookahead_s=300.0).problem.prediction_horizon_s == 900.0
    with pytest.raises(SettingsError, match='terminal_lookahead_s'):
        s.replace(terminal_lookahead_s=0.5)
    with pytest.raises(SettingsError, match='terminal_lookahead_s'):
        s.replace(terminal_lookahead_s=-1.0)
