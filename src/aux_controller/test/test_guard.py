"""
The coolant guard (aux_controller.guard).

A blend towards full or least cooling near the coolant limits that engages at once and releases slowly, rate limits on
pump and fan near the limits, and the generator paying for the extra cooling.
"""
import pytest

from aux_controller.model import ControlModelParams, f2
from aux_controller.settings import ControllerSettings

P = ControlModelParams()


def test_guard_blends_towards_full_or_least_cooling_only_near_the_coolant_limits():
    from aux_controller.guard import blend_command, guard_weights

    def guard_command(u, temp, s, coolant_next_degc=None):   # CoolantGuard's blend, without its memory
        return blend_command(u, *guard_weights(temp, s, coolant_next_degc), s)
    s = ControllerSettings()   # limits 70 / 95 degC, guard band g = 0.5 K: blend from 94.0 / 71.0 on
    u = (0.3, 0.4, 0.7)
    assert guard_command(u, 90.0, s) == u
    assert guard_command(u, 94.0, s) == u                          # the plan's own bound: untouched
    # Half-way into the zone: half-way to full cooling (by hand: 0.3 + 0.5 * 0.7, 0.4 + 0.5 * 0.6).
    assert guard_command(u, 94.25, s) == pytest.approx((0.3 + 0.5 * 0.7, 0.4 + 0.5 * 0.6, 0.7))
    assert guard_command(u, 94.6, s) == (1.0, 1.0, 0.7)            # past g from the limit: full, generator as planned
    assert guard_command(u, 70.4, s) == (s.problem.pump_min, s.problem.fan_min, 0.7)
    assert guard_command(u, 70.75, s) == pytest.approx((0.3 - 0.5 * (0.3 - s.problem.pump_min),
                                                        0.4 - 0.5 * (0.4 - s.problem.fan_min), 0.7))
    # The one-step extrapolation counts: at 93.9 degC rising to 94.5 next step: full.
    assert guard_command(u, 93.9, s, coolant_next_degc=94.5) == (1.0, 1.0, 0.7)
    assert guard_command(u, 93.9, s, coolant_next_degc=93.0) == u  # falling: the measurement decides
    assert guard_command(u, 99.0, s.replace(guard_band_k=0.0)) == u  # 0: off


def test_coolant_guard_engages_at_once_and_releases_slowly():
    from aux_controller.guard import CoolantGuard
    s = ControllerSettings()
    g = CoolantGuard(s, P)
    u = (0.2, 0.1, 0.0)
    assert g.apply(0.0, 93.0, u)[:2] == (0.2, 0.1)
    assert g.apply(1.0, 94.6, u)[:2] == (1.0, 1.0)                # rose 1.6 K: full at once
    # Back at 93 degC (outside the zone): released by 0.1 per second, not dropped.
    u1, u2, _ = g.apply(2.0, 93.0, u)
    assert (u1, u2) == pytest.approx((0.2 + 0.9 * 0.8, 0.1 + 0.9 * 0.9))
    for k in range(3, 12):
        u1, u2, _ = g.apply(float(k), 93.0, u)
    assert (u1, u2) == pytest.approx((0.2, 0.1), abs=1e-9)        # fully released after 10 s
    g.reset()
    assert g.apply(20.0, 93.0, u)[:2] == (0.2, 0.1)


def test_coolant_guard_limits_the_rise_of_pump_and_fan_near_the_bottom_limit():
    from aux_controller.guard import CoolantGuard
    s = ControllerSettings()
    g = CoolantGuard(s, P)
    assert g.apply(0.0, 72.0, (0.05, 0.1, 0.0))[:2] == (0.05, 0.1)
    u1, u2, _ = g.apply(1.0, 72.0, (0.9, 0.6, 0.0))                 # the plan steps up: 0.1 per second
    assert (u1, u2) == pytest.approx((0.15, 0.2))
    u1, u2, _ = g.apply(2.0, 72.0, (0.9, 0.6, 0.0))
    assert (u1, u2) == pytest.approx((0.25, 0.3))
    assert g.apply(3.0, 80.0, (0.9, 0.6, 0.0))[:2] == (0.9, 0.6)    # away from the limits: no limit
    assert g.apply(4.0, 80.0, (0.2, 0.1, 0.0))[:2] == (0.2, 0.1)
    g = CoolantGuard(s.replace(guard_slew_zone_k=0.0), P)               # 0: no rate limit
    g.apply(0.0, 72.0, (0.05, 0.1, 0.0))
    assert g.apply(1.0, 72.0, (0.9, 0.6, 0.0))[:2] == (0.9, 0.6)


def test_coolant_guard_limits_the_fall_of_pump_and_fan_near_the_top_limit():
    from aux_controller.guard import CoolantGuard
    s = ControllerSettings()
    g = CoolantGuard(s, P)
    assert g.apply(0.0, 92.8, (1.0, 0.7, 0.0))[:2] == (1.0, 0.7)
    u1, u2, _ = g.apply(1.0, 92.8, (0.2, 0.1, 0.0))                 # the plan steps down: 0.1 per second
    assert (u1, u2) == pytest.approx((0.9, 0.6))
    assert g.apply(2.0, 92.8, (1.0, 1.0, 0.0))[:2] == (1.0, 1.0)    # towards more cooling: free


def test_the_fallback_takes_over_with_the_radiator_flow_rising_at_its_slew_rate():
    """CoolantGuard.hand_over: u1 up by FALLBACK_PUMP_SLEW_PER_S per second from the last applied; falls, fan free."""
    from aux_common.interfaces import Command
    from aux_controller.guard import CoolantGuard, FALLBACK_PUMP_SLEW_PER_S
    from aux_controller.model import psi_c
    s = ControllerSettings()
    g = CoolantGuard(s, P)
    rule = Command(1.0, 0.9, 0.8, 'fallback')
    assert g.hand_over(0.0, 94.0, rule) == rule                       # nothing applied before: the rule's command
    g = CoolantGuard(s, P)
    g.apply(0.0, 94.0, (0.06, 0.1, 0.3))                               # the plan's low radiator flow
    c = g.hand_over(1.0, 94.0, rule)
    assert (c.pump_speed, c.fan_speed, c.mode) == (pytest.approx(0.06 + FALLBACK_PUMP_SLEW_PER_S), 0.9, 'fallback')
    # the pump power held back is not generated: by hand, c10 (1 - 0.08^3) / c8 less than the rule's u3
    assert c.generator_power == pytest.approx(0.8 - (psi_c(1.0, 0.9, P) - psi_c(0.08, 0.9, P)) / P.c8)
    assert c.generator_power == pytest.approx(0.8 - P.c10 * (1.0 - 0.08 ** 3) / P.c8)
    assert g.hand_over(3.0, 94.0, rule).pump_speed == pytest.approx(0.08 + 2 * FALLBACK_PUMP_SLEW_PER_S)  # 2 s later
    assert g.hand_over(4.0, 80.0, Command(0.02, 0.1, 0.1, 'fallback')).pump_speed == 0.02   # a fall: at once
    assert g.hand_over(10.0, 94.0, rule) == rule                       # 6 s without a command: nothing to hand over
    assert FALLBACK_PUMP_SLEW_PER_S > 0


def test_coolant_guard_generator_pays_for_the_extra_cooling():
    """
    What the guard adds to pump and fan power the generator adds, so the buffer's rate f2 is the plan's.

    Hand check: psi_c(guarded) - psi_c(plan) = c8 * extra u3.
    """
    from aux_controller.guard import CoolantGuard
    s = ControllerSettings()
    g = CoolantGuard(s, P)
    plan = (0.3, 0.2, 0.1)
    u = g.apply(0.0, 94.25, plan)
    assert u[0] > plan[0] and u[1] > plan[1]
    assert f2(*u, 1200.0, P) == pytest.approx(f2(*plan, 1200.0, P), abs=1e-12)
    assert g.apply(1.0, 70.6, plan)[2] == plan[2]                  # less cooling: the generator as planned


def test_coolant_guard_extrapolates_one_step_only_from_a_fresh_measurement():
    """
    The trend over the last interval, extrapolated one step h ahead, counts while the interval is 0 < dt <= 2 h.

    h = 2 s here, so that dt / h and dt * h differ. By hand: the blend zone starts 1 K below the 95 degC limit and
    reaches full cooling 0.5 K later (first test); w = (t_next - 94.0) / 0.5.
    """
    from aux_common.interfaces import Command
    from aux_controller.guard import CoolantGuard
    s = ControllerSettings().replace(step_s=2.0)
    assert s.problem.step_s == 2.0
    u = (0.3, 0.4, 0.2)

    def blended(w):
        return pytest.approx((0.3 + w * 0.7, 0.4 + w * 0.6))

    g = CoolantGuard(s, P)
    assert g.apply(0.0, 93.5, u)[:2] == (0.3, 0.4)
    # dt = h: 93.8 + 0.3 / 2 * 2 = 94.1 -> w = 0.2
    assert g.apply(2.0, 93.8, u)[:2] == blended(0.2)
    g.reset()
    g.apply(0.0, 93.3, u)
    assert g.apply(4.0, 93.9, u)[:2] == blended(0.4)       # dt = 2 h, still fresh: 93.9 + 0.6 / 4 * 2 = 94.2
    g.reset()
    g.apply(0.0, 93.0, u)
    assert g.apply(5.0, 93.9, u)[:2] == (0.3, 0.4)         # dt > 2 h: stale, the measurement alone (93.9 < 94.0)
    g.reset()
    g.apply(0.0, 93.9, u)
    assert g.apply(0.0, 93.9, u)[:2] == (0.3, 0.4)         # dt = 0: no trend (and no division by zero)
    # another controller's command observed through pass_through gives the trend just as well
    g.reset()
    cmd = Command(0.3, 0.4, 0.2, 'fallback')
    assert g.pass_through(0.0, 93.3, cmd) is cmd
    assert g.apply(4.0, 93.9, u)[:2] == blended(0.4)


def test_clip_command_into_the_input_bounds():
    from aux_controller.guard import clip_command
    s = ControllerSettings()
    lo1, lo2 = s.problem.pump_min, s.problem.fan_min
    assert clip_command((0.5, 0.6, 0.7), s) == (0.5, 0.6, 0.7)
    assert clip_command((-0.1, -0.2, -0.3), s) == (lo1, lo2, 0.0)
    assert clip_command((1.2, 1.3, 1.4), s) == (1.0, 1.0, 1.0)
    assert clip_command((lo1 - 1e-9, 1.0 + 1e-9, 1e-9), s) == (lo1, 1.0, 1e-9)
    assert all(type(v) is float for v in clip_command([np_float(0.5), np_float(0.5), np_float(0.5)], s))


def np_float(x):
    import numpy as np
    return np.float64(x)
