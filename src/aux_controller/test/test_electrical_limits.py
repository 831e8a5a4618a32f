"""
The electrical variant in the controller: its constants, its u3 bound and the buffer's power limits as constraints.

Hand-computed constants from the 48 V variant file, and the NLP against the same problem without the limits (so the
checks can fail: the unconstrained optimum charges the empty buffer harder than the limit allows).
"""
from __future__ import annotations

import numpy as np
import pytest

from aux_common.config import load_electrical_variant
from aux_common.signals import ExternalSeries
from aux_controller.factory import apply_electrical
from aux_controller.model import ControlModelParams, net_buffer_power
from aux_controller.nlp import NlpSolver
from aux_controller.problem import generator_command_max, generator_rating
from aux_controller.scenarios import scenario
from aux_controller.settings import ControllerSettings

P = ControlModelParams()


def test_constants_and_bounds_of_the_48v_variant_by_hand():
    s, p = apply_electrical(ControllerSettings(), P, '48v_bsg_li_ion')
    e_j = 3.6e6   # 1 kWh (the variant file)
    assert p.c8 == pytest.approx(6000.0 / e_j)          # largest rating 6 kW (Valeo 6 kW at 6000 rpm)
    assert p.c9 == pytest.approx(1.0 / e_j)
    assert p.c10 == pytest.approx(2.0e3 / e_j)          # the default constants' 2 kW pump at full speed
    assert p.c11 == pytest.approx(12e3 / e_j)
    assert p.c7 == pytest.approx(5e-6 * e_j)
    # at 1200 rpm: 1.8 kW + (6 - 1.8) kW x (1200 - 600) / (2000 - 600) = 3.6 kW, over 6 kW
    assert s.problem.generator_command_max == pytest.approx(0.6)
    assert s.problem.buffer_charge_power_max_w == 20000.0
    assert s.problem.buffer_discharge_power_max_w == 15000.0
    assert s.problem.fan_commanded
    # terminal weight: 70 s per band at 18 kW on 1 kWh (200 s of full power) -> x 600 s / 200 s at 6 kW
    base = ControllerSettings().replace(generator_max_power_w=18e3)
    assert apply_electrical(base, P, '48v_bsg_li_ion')[0].problem.terminal_penalty == pytest.approx(70.0 * 3)
    s2, p2 = apply_electrical(s, p)   # applying twice changes nothing (to round-off)
    assert s2.problem.terminal_penalty == pytest.approx(s.problem.terminal_penalty, rel=1e-12)
    assert s2.replace(terminal_penalty=s.problem.terminal_penalty) == s
    assert p2.as_list() == pytest.approx(p.as_list(), rel=1e-12)


def test_24v_variant_keeps_the_fan_off_the_bus():
    s, p = apply_electrical(ControllerSettings(), P, '24v_lundell_lfp')
    assert not s.problem.fan_commanded
    assert p.c11 == 0.0
    assert p.c9 == pytest.approx(1.0 / 1.8432e7)
    ev = load_electrical_variant('24v_lundell_lfp')
    # 4.2 kW at 28 V is the Bosch HD alternator's 150 A
    assert float(ev.current_a(ev.generator_max_power_w)) == pytest.approx(150.0)


def _solve(settings):
    x0, data = scenario('empty_buffer', horizon_s=120.0)
    solver = NlpSolver(settings, P)
    r = solver.solve_with_fallback(x0, data)
    assert r.success, r.status
    buffer_w = np.asarray(net_buffer_power(r.u[:, 0], r.u[:, 1], r.u[:, 2], data.v[:, 3], P), dtype=float) / P.c9
    return r, buffer_w


def test_buffer_charge_limit_and_u3_bound_hold_in_the_plan():
    base = ControllerSettings().replace(horizon_s=120.0, control_horizon_s=10.0, generator_max_power_w=10e3)
    free, free_w = _solve(base)
    assert free_w.max() > 3000.0, 'without limits the plan charges harder than the limit below: nothing to test'
    assert free.u[:, 2].max() > 0.6
    limited, limited_w = _solve(base.replace(buffer_charge_power_max_w=2000.0, buffer_discharge_power_max_w=3000.0,
                                             generator_command_max=0.6))
    assert limited_w.max() <= 2000.0 + 1.0
    assert limited_w.min() >= -3000.0 - 1.0
    assert limited.u[:, 2].max() <= 0.6 + 1e-6


def test_fan_held_at_its_minimum_when_not_commanded():
    s = ControllerSettings().replace(horizon_s=120.0, control_horizon_s=10.0, fan_commanded=False)
    x0, data = scenario('climb', horizon_s=120.0)
    r = NlpSolver(s, P).solve_with_fallback(x0, data)
    assert np.allclose(r.u[:, 1], s.problem.fan_min)


def test_free_energy_limited_to_the_predicted_braking():
    """
    Under the 'braking' cost a fuel-free stretch without braking is no cheaper than one with fuel.

    empty_buffer (120 s): fuel-free from 60 to 84 s. The paper's cost charges there; with no braking predicted the
    physical cost does not; with braking far above the generator it is the paper's again.
    """
    from aux_common.signals import ExternalSeries
    base = ControllerSettings().replace(horizon_s=120.0, control_horizon_s=10.0, generator_max_power_w=10e3)
    x0, data = scenario('empty_buffer', horizon_s=120.0)
    free = data.delta < 0.5
    assert free.sum() == 24

    def plan(settings, braking_w):
        d = ExternalSeries(data.v, data.delta, data.ambient_degc, braking_w)
        r = NlpSolver(settings, P).solve_with_fallback(x0, d)
        assert r.success, r.status
        return r.u[:, 2]

    paper = plan(base, None)
    physical = base.replace(free_energy='braking')
    no_braking = plan(physical, np.zeros(len(data)))
    strong_braking = plan(physical, np.full(len(data), 1e6))
    assert paper[free].mean() > no_braking[free].mean() + 0.1
    assert np.allclose(strong_braking, paper, atol=2e-3)


def _coasting_at_two_engine_speeds(settings, with_speed=True):
    """
    empty_buffer (120 s: fuel, free coasting 60-84 s, fuel) with the coast at 700 rpm, then at 2000 rpm.
    The optimum charges at its bound while charging is free; the bound is the rating at the engine speed.
    """
    x0, data = scenario('empty_buffer', horizon_s=120.0)
    rpm = np.full(len(data), 1200.0)
    rpm[60:72], rpm[72:84] = 700.0, 2000.0
    speed = rpm * 2.0 * np.pi / 60.0 if with_speed else None
    data = ExternalSeries(data.v, data.delta, data.ambient_degc, engine_speed_rad_per_s=speed)
    r = NlpSolver(settings, P).solve_with_fallback(x0, data)
    assert r.success, r.status
    return r.u[:, 2]


def test_u3_bound_follows_the_rating_at_the_predicted_engine_speed():
    s, _ = apply_electrical(ControllerSettings().replace(horizon_s=120.0, control_horizon_s=10.0), P,
                            '48v_bsg_li_ion')
    u3 = _coasting_at_two_engine_speeds(s)
    # 700 rpm: 1.8 kW + 4.2 kW x (700 - 600) / (2000 - 600) = 2.1 kW of 6 kW; 2000 rpm: 6 kW, u3 = 1
    low, high = 2.1 / 6.0, 1.0
    assert u3[60:72].max() <= low + 1e-6            # never above the rating there
    assert u3[60:72].min() >= low - 0.02            # and the bound binds: free charge at the rating
    assert u3[72:84].min() >= high - 0.02           # above the cruise bound (0.6) where the engine is fast
    assert u3[:60].max() <= 0.6 + 1e-6 and u3[84:].max() <= 0.6 + 1e-6   # 1200 rpm: 3.6 kW
    # without an engine speed the cruise rating bounds every stage (the fallback of older messages)
    u3_cruise = _coasting_at_two_engine_speeds(s, with_speed=False)
    assert u3_cruise.max() <= 0.6 + 1e-6
    assert u3_cruise[60:84].min() >= 0.6 - 0.02


def test_rating_below_the_minimum_engine_speed_is_zero():
    s, _ = apply_electrical(ControllerSettings(), P, '48v_bsg_li_ion')
    rating = generator_rating(s)
    rpm = np.array([0.0, 399.0, 400.0, 600.0, 1200.0, 2000.0, 3000.0])
    bound = generator_command_max(s, rating, rpm * 2.0 * np.pi / 60.0, len(rpm))
    # below 400 rpm nothing; 400-600 rpm held at the 1.8 kW of 600 rpm; above 2000 rpm held at 6 kW
    assert bound == pytest.approx([0.0, 0.0, 0.3, 0.3, 0.6, 1.0, 1.0])
    assert generator_command_max(ControllerSettings(), None, rpm, len(rpm)) == pytest.approx(np.ones(len(rpm)))
