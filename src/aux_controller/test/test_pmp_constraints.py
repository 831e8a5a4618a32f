"""
The PMP solver's admissible sets: the generator's rating at the predicted engine speed and the pump's floor.

u3 from (4) projected onto [0, u3_max] (hand-computed), the arc control g (7) paying for the pump at
its floor (hand-computed), and on the climb with the 48 V variant the plan's commands within the
rating, the pump at max(u1, floor) and the SOC plan paying for it, at the cost of the NLP on the same
problem.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy import optimize

from aux_common.signals import ExternalSeries
from aux_controller.factory import apply_electrical
from aux_controller.model import ControlModelParams, f1
from aux_controller.nlp import NlpSolver
from aux_controller.pmp import constrained_arc_control, PmpSolver, u3_from_lambda2
from aux_controller.problem import generator_command_max, generator_rating, pump_floor, state_bounds
from aux_controller.scenarios import scenario
from aux_controller.settings import ControllerSettings

P = ControlModelParams()


def test_u3_law_is_projected_onto_the_generator_rating():
    # a = -c8 lambda2 = 2: the unconstrained u3 is hold + (1 - 2) / (2 c7 c8^2 (-2 / c8)) = hold + 1 / (4 c7 c8)
    lam2 = -2.0 / P.c8
    base = 1.0 / (4.0 * P.c7 * P.c8)
    hold = np.array([0.3, 0.8, 0.8, 0.3]) - base
    delta = np.array([1.0, 1.0, 0.0, 0.0])
    u3 = u3_from_lambda2(lam2, delta, hold, P, u3_max=np.array([0.6, 0.6, 0.6, 0.25]))
    # fuel injected: 0.3 inside [0, 0.6], 0.8 projected to 0.6; no fuel: the upper end of each stage
    assert u3 == pytest.approx([0.3, 0.6, 0.6, 0.25], abs=1e-12)
    assert u3_from_lambda2(lam2, delta, hold, P) == pytest.approx([0.3, 0.8, 1.0, 1.0], abs=1e-12)   # no rating


def test_arc_control_pays_for_the_pump_at_its_floor():
    """On x1max: with the pump held at full speed anyway (floor 1) the cheapest radiator flow is all of it."""
    s = ControllerSettings().replace(coolant_margin_k=0.0)
    x0, data = scenario('climb')
    v = data.v[200]                                # on the climb: 150 kW into the coolant
    x1 = state_bounds(s, data.ambient_degc).x1_max
    free = constrained_arc_control(x1, v, P, s)
    held = constrained_arc_control(x1, v, P, s, floor=1.0)
    assert free is not None and free[0] < 0.95    # without a floor the pump runs slower and the fan harder
    # with floor 1 the pump's power is c10 whatever u1 is: the least fan is the one with u1 = 1 and f1 = 0
    u2_hand = optimize.brentq(lambda u2: f1(x1, 1.0, u2, v[0], v[1], v[2], P), s.problem.fan_min, 1.0, xtol=1e-12)
    assert held[0] == pytest.approx(1.0, abs=1e-4) and held[1] == pytest.approx(u2_hand, abs=1e-4)
    assert held[1] < free[1]


@pytest.fixture(scope='module')
def hot_climb():
    """The climb (150 kW into the coolant for 165 s, then 90 s coasting), 48 V variant, shipped pump floor, 1 s grid."""
    s0 = ControllerSettings().replace(terminal='exact', solver_tolerance=1e-6, coolant_margin_k=0.0, horizon_s=300.0,
                                      control_horizon_s=50.0, pump_floor_min=0.345, pump_rise_heat_w=2.25e5,
                                      grid='uniform')
    s, p = apply_electrical(s0, P, '48v_bsg_li_ion')
    s = s.replace(electrical='48v_bsg_li_ion')
    x0, d = scenario('climb', horizon_s=300.0, ambient_degc=25.0)
    rpm = np.where(d.v[:, 0] > 100e3, 1300.0, 1800.0)     # lugging on the climb: less generator rating there
    d = ExternalSeries(d.v, d.delta, d.ambient_degc, None, rpm * 2.0 * np.pi / 60.0)
    return s, p, x0, d, PmpSolver(s, p).solve(x0, d)


def test_pmp_commands_respect_the_rating_and_the_pump_floor_on_a_hot_climb(hot_climb):
    s, p, x0, d, r = hot_climb
    assert r.success and r.violation_s == 0.0, r.status
    umax = generator_command_max(s, generator_rating(s), d.engine_speed_rad_per_s, len(d))
    # 48 V BSG: 1.8 kW at 600 rpm to 6 kW at 2000 rpm, linear: 3.9 kW at 1300 rpm, 5.4 kW at 1800 rpm (of 6 kW)
    assert sorted(set(np.round(umax, 6))) == pytest.approx([3.9 / 6.0, 5.4 / 6.0])
    assert np.all(r.u[:, 2] <= umax + 1e-9) and np.all(r.u[:, 2] >= -1e-12)
    coast = d.delta < 0.5
    assert r.u[coast, 2] == pytest.approx(umax[coast], abs=1e-9)   # free charging at the rating, not at u3 = 1
    floor = pump_floor(s, d.v[:, 0])
    assert sorted(set(np.round(floor, 4))) == pytest.approx([0.345, 0.4, 0.6667], abs=1e-4)  # 90 / 150 kW over 225
    assert np.all(r.extra['pump_speed'] >= floor - 1e-12)
    assert r.extra['pump_speed'] == pytest.approx(np.maximum(r.u[:, 0], floor))
    assert np.sum(r.u[:, 0] < floor - 1e-6) > 20      # radiator flow below the floor: the bypass takes the rest
    # the SOC plan pays for the pump at its floor: model (1)'s f2 with c10 max(u1, floor)^3, by hand
    x2 = [x0[1]]
    for k in range(len(d)):
        psi = (p.c8 * r.u[k, 2] - p.c9 * d.v[k, 3] - p.c10 * max(r.u[k, 0], floor[k]) ** 3
               - p.c11 * r.u[k, 1] ** 3)
        x2.append(x2[-1] + s.problem.step_s * (psi - p.c7 * psi ** 2))
    assert r.x[:, 1] == pytest.approx(np.array(x2), abs=1e-9)
    assert r.x[-1, 1] == pytest.approx(state_bounds(s, d.ambient_degc).x_mid[1], abs=1e-6)


def test_pmp_and_nlp_cost_on_the_hot_climb(hot_climb):
    """
    Both solvers on the same constraints: within 4 %.

    Measured: pmp 56.10, nlp 57.68 s of full generator power. The NLP smooths max(u1, floor) and so
    pays up to 0.025 of pump speed too much: its plan, with the pump's power counted exactly, ends at
    SOC 0.5527 instead of the 0.55 it aimed at. The PMP's SOC plan counts it exactly.
    """
    s, p, x0, d, r = hot_climb
    nlp = NlpSolver(s, p).solve(x0, d)
    assert nlp.success, nlp.status
    assert r.cost_s == pytest.approx(nlp.cost_s, rel=0.04)
    assert r.cost_s <= nlp.cost_s + 1e-6
