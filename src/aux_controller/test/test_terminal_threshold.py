"""
The charge's terminal value concave in the end state (``terminal_soc_value: threshold``).

The full recharge price below s_thr, the lowest end state whose buy-nothing path past the horizon reaches the top of
the band first, nothing above (doc/controller.md 4). s_thr on hand-made tails (no generator loss, no pump or fan
power: the SOC path is c8 u3 - c9 v4 per second), the term's value and slope at hand-computed states, and 3-stage
optima that spend the charge above s_thr and keep it below.
"""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from support.terminal_cases import AMBIENT_DEGC, BARE, LOAD_W, P, solve_held, tail, X_MAX, X_MIN

from aux_common.signals import N_X
from aux_controller import instances
from aux_controller.lookahead import lookahead_price, overflow_threshold
from aux_controller.model import psi_c
from aux_controller.nlp import NlpSolver, soc_threshold_value
from aux_controller.problem import state_bounds
from aux_controller.settings import ControllerSettings, SettingsError

S0 = ControllerSettings().replace(horizon_s=3.0, control_horizon_s=1.0, terminal_soc_value='threshold')


@pytest.fixture(autouse=True)
def new_instances():
    instances.clear()
    yield
    instances.clear()


def threshold(series, params=BARE):
    return overflow_threshold(S0, params, None, series, X_MIN, X_MAX)


def test_nothing_free_ahead_puts_the_threshold_at_the_top():
    """Fuel injected throughout the window, or no tail: no end state overflows, s_thr is the band's top."""
    assert threshold(tail(np.ones(600), load_w=1200.0)) == X_MAX
    assert threshold(tail([])) == X_MAX


def test_free_energy_over_the_band_puts_the_threshold_at_the_bottom():
    """600 s of fuel cut fill 1.67 SOC (1.5 with the 1 kW load), more than the 0.7 band: every end state overflows."""
    assert threshold(tail(np.zeros(600))) == pytest.approx(X_MIN, abs=1e-12)
    assert threshold(tail(np.zeros(600), load_w=1000.0), params=P) == pytest.approx(X_MIN, abs=1e-12)


def test_the_threshold_in_between_by_hand():
    """
    63 s of fuel cut after 100 s of fuel: +0.175 SOC, so end states above 0.9 - 0.175 = 0.725 overflow.

    1 kW for 360 s (-0.1), then 120 s of cut (+0.3): x overflows if x - 0.1 > 0.2 and x + 0.2 > 0.9, x > 0.7; the cut
    first: x + 0.3 > 0.9, x > 0.6. s_thr and the lookahead price are the same share of the band.
    """
    cut = tail(np.r_[np.ones(100), np.zeros(63), np.ones(100)])
    assert threshold(cut) == pytest.approx(0.725, abs=1e-3)
    load_first = tail(np.r_[np.ones(360), np.zeros(120)], load_w=1000.0)
    assert threshold(load_first) == pytest.approx(0.7, abs=1e-3)
    assert threshold(tail(np.r_[np.zeros(120), np.ones(360)], load_w=1000.0)) == pytest.approx(0.6, abs=1e-3)
    phi = lookahead_price(S0, BARE, None, load_first, X_MIN, X_MAX)
    assert threshold(load_first) == pytest.approx(X_MIN + phi * (X_MAX - X_MIN), abs=1e-12)


def test_the_value_and_its_slope_by_hand():
    """
    s_thr 0.6, mid 0.55, e 0.007, 360 s per SOC: the cost -(mn(x, 0.6) - 0.55) 360 and its slope.

    x = 0.5: mn = 0.5 (1.1 - sqrt(0.01 + 4.9e-5)) = 0.4998776, cost 18.0441 s, slope -360 x 0.998779 = -359.560;
    x = 0.7: mn = 0.5998776, cost -17.9559 s, slope -360 x 0.0012205 = -0.4394; x = 0.6: mn = 0.5965, cost -16.74 s,
    slope -180 (half the price at the kink).
    """
    x = ca.SX.sym('x')
    cost = soc_threshold_value(x, 0.6, 0.55, P.c8, 0.007)
    f = ca.Function('v', [x], [cost, ca.gradient(cost, x)])
    for soc, value, slope in ((0.5, 18.04405, -359.5605), (0.7, -17.95595, -0.43939), (0.6, -16.74, -180.0)):
        v, g = (float(y) for y in f(soc))
        assert v == pytest.approx(value, abs=1e-4) and g == pytest.approx(slope, abs=1e-3), soc


def test_the_term_in_the_nlp_and_recharge_when_nothing_is_free():
    """The SOC part at the parameter s_thr; with s_thr at the top it is recharge's below the kink; coolant the same."""
    thr = NlpSolver(S0, P, state_constraints='hard')
    rech = NlpSolver(S0.replace(terminal_soc_value='recharge'), P, state_constraints='hard')
    assert thr._price is None and rech._threshold is None and thr.lookahead
    x0, x, band = ca.SX.sym('x0', N_X), ca.SX.sym('x', N_X), ca.SX.sym('band', 4)
    f_thr = ca.Function('t', [x, band, thr._threshold], [thr._terminal(x0, x / thr._xs, band, [])])
    f_rech = ca.Function('t', [x, band], [rech._terminal(x0, x / rech._xs, band, [])])
    b = state_bounds(S0, AMBIENT_DEGC)
    bands = np.array([b.x1_min, b.x1_max, b.x2_min, b.x2_max])
    mid = b.x_mid
    for d in (-0.2, 0.0, 0.1):
        state = [mid[0] + 2.0, mid[1] + d]
        # 0.25 or more below the kink at 0.9: mn off x by e^2 / (4 (0.9 - x)) < 5e-5 SOC, 0.018 s
        assert float(f_thr(state, bands, b.x2_max)) == pytest.approx(float(f_rech(state, bands)), abs=0.02)
        low = 0.5 * (mid[1] + d + 0.4 - np.sqrt((mid[1] + d - 0.4) ** 2 + 0.007 ** 2))
        coolant = float(f_rech([mid[0] + 2.0, mid[1]], bands))
        assert float(f_thr(state, bands, 0.4)) == pytest.approx(coolant - (low - mid[1]) / P.c8, rel=1e-12)


def test_a_surplus_credit_is_refused_with_threshold():
    with pytest.raises(SettingsError, match='terminal_surplus_credit=0.5.*threshold'):
        S0.replace(terminal_surplus_credit=0.5)
    assert S0.problem.prediction_horizon_s == 603.0 and S0.problem.lookahead_steps == 600


def solve(after):
    return solve_held(S0, after)


def test_the_plan_keeps_the_charge_below_the_threshold():
    """
    60 s of fuel cut after the horizon: s_thr about 0.9 - 0.15 = 0.75, 0.2 above mid-band (29 e).

    The term's slope there is 0.9997 of the price, above the draw's 1 - c7 psi = 0.995: the plan pays the load and
    ends at mid-band.
    """
    balance = (P.c9 * LOAD_W + psi_c(S0.problem.pump_min, S0.problem.fan_min, P)) / P.c8
    r, mid = solve(np.r_[np.zeros(60), np.ones(540)])
    assert 0.74 < r.extra['terminal_threshold_soc'] < 0.76 and 'lookahead_short_s' not in r.extra
    assert abs(r.x[-1, 1] - mid[1]) < 5e-5   # a draw of all the load would be 8.3e-4
    np.testing.assert_allclose(r.u[:, 2], balance, rtol=0.05)   # 0.97 (with s_thr at the top 0.99: regularisation)


def test_the_plan_spends_the_charge_above_the_threshold():
    """180 s of fuel cut after the horizon: s_thr 0.47 (the pump's floor draws too), 0.08 below mid-band: it draws."""
    balance = (P.c9 * LOAD_W + psi_c(S0.problem.pump_min, S0.problem.fan_min, P)) / P.c8
    r, mid = solve(np.r_[np.zeros(180), np.ones(420)])
    assert 0.46 < r.extra['terminal_threshold_soc'] < 0.48
    assert r.x[-1, 1] < mid[1] - 7e-4 and np.all(r.u[:, 2] < 0.01 * balance)
