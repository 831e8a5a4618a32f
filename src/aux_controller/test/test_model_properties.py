"""
Model (1) over its admissible box, for any input (hypothesis property-based tests).

f1 and f2 finite, the heat-transfer factor within [0, 1], the signs and monotonicity the physics gives (more pump or
fan never heats the coolant where it is warmer than the radiator air; more generator power never lowers the charge
rate; more load never raises it), for the default constants and the fitted ones the controller uses, and the same for
the solvers' one-step discretisation. Deterministic (derandomize, no example database), bounded in examples.
"""
import math
import pathlib

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

from aux_controller.discretisation import step_function
from aux_controller.model import ControlModelParams, f1, f2, heat_transfer_factor, net_buffer_power
from aux_controller.settings import ControllerSettings

FAST = settings(max_examples=60, deadline=None, derandomize=True, database=None)
FITTED = ControlModelParams.from_yaml(pathlib.Path(__file__).resolve().parents[1] / 'config' / 'control_model.yaml')
PARAMS = {'default': ControlModelParams(), 'fitted': FITTED}
S = ControllerSettings()


def finite(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


u1_s = finite(S.problem.pump_min, 1.0)
u2_s = finite(S.problem.fan_min, 1.0)
u3_s = finite(0.0, 1.0)
x1_s = finite(-20.0, 110.0)        # [K] coolant above ambient, beyond the bounds on both sides
v1_s = finite(0.0, 400e3)          # [W] engine + retarder heat
v2_s = finite(0.0, 60e3)           # [W] charge-air heat
v3_s = finite(0.0, 30.0)           # [m/s]
v4_s = finite(0.0, 10e3)           # [W] other electrical loads
which = st.sampled_from(sorted(PARAMS))


@FAST
@given(name=which, x1=x1_s, u1=u1_s, u2=u2_s, u3=u3_s, v1=v1_s, v2=v2_s, v3=v3_s, v4=v4_s)
def test_f1_f2_finite_and_the_heat_transfer_factor_a_fraction(name, x1, u1, u2, u3, v1, v2, v3, v4):
    p = PARAMS[name]
    assert math.isfinite(f1(x1, u1, u2, v1, v2, v3, p)) and math.isfinite(f2(u1, u2, u3, v4, p))
    assert 0.0 < heat_transfer_factor(u1, u2, v3, p) <= 1.0
    # without heat input and with the coolant warmer than the radiator's air, the coolant cools
    a = u2 + p.c3 * v3
    if x1 > p.c6 * v2 / a:
        assert f1(x1, u1, u2, 0.0, v2, v3, p) < 0.0


@FAST
@given(name=which, x1=x1_s, u1=u1_s, u2=u2_s, v1=v1_s, v2=v2_s, v3=v3_s, d1=finite(0.0, 0.5), d2=finite(0.0, 0.5))
def test_more_pump_or_fan_never_heats_the_coolant(name, x1, u1, u2, v1, v2, v3, d1, d2):
    p = PARAMS[name]
    hi1, hi2 = min(u1 + d1, 1.0), min(u2 + d2, 1.0)
    # where the coolant is warmer than the radiator air (charge-air heated) at the lower fan speed and the higher
    if x1 > p.c6 * v2 / (u2 + p.c3 * v3):
        base = f1(x1, u1, u2, v1, v2, v3, p)
        assert f1(x1, hi1, u2, v1, v2, v3, p) <= base + 1e-15
        assert f1(x1, u1, hi2, v1, v2, v3, p) <= base + 1e-15
    assert f1(x1, u1, u2, v1 + 1e3, v2, v3, p) > f1(x1, u1, u2, v1, v2, v3, p)   # more heat in heats


@FAST
@given(name=which, u1=u1_s, u2=u2_s, a=u3_s, b=u3_s, v4=v4_s, dv4=finite(0.0, 5e3))
def test_more_generator_power_never_lowers_the_charge_rate(name, u1, u2, a, b, v4, dv4):
    p = PARAMS[name]
    lo, hi = sorted((a, b))
    assert f2(u1, u2, hi, v4, p) >= f2(u1, u2, lo, v4, p)
    assert f2(u1, u2, lo, v4 + dv4, p) <= f2(u1, u2, lo, v4, p)   # more load never raises it
    # the loss: the stored rate is never more than the net power, and equal to it only at zero
    psi = net_buffer_power(u1, u2, lo, v4, p)
    assert f2(u1, u2, lo, v4, p) <= psi
    assert f2(u1, u2, lo, v4, p) == pytest.approx(psi - p.c7 * psi ** 2, rel=1e-12, abs=1e-18)


@pytest.fixture(scope='module')
def steps():
    return {name: step_function(p, S.problem.step_s) for name, p in PARAMS.items()}


@FAST
@given(name=which, x1=finite(0.0, 80.0), x2=finite(S.problem.soc_min, S.problem.soc_max), u1=u1_s, u2=u2_s,
       a=u3_s, b=u3_s, v1=v1_s, v2=v2_s, v3=v3_s, v4=v4_s)
def test_the_discretised_step_keeps_the_orders(steps, name, x1, x2, u1, u2, a, b, v1, v2, v3, v4):
    """The solvers' one-step map: finite, more generator never a lower SOC, more heat never a cooler coolant."""
    F = steps[name]
    lo, hi = sorted((a, b))
    v = [v1, v2, v3, v4]
    x_lo = np.asarray(F([x1, x2], [u1, u2, lo], v), dtype=float).ravel()
    x_hi = np.asarray(F([x1, x2], [u1, u2, hi], v), dtype=float).ravel()
    assert np.all(np.isfinite(x_lo)) and np.all(np.isfinite(x_hi))
    assert x_hi[1] >= x_lo[1] - 1e-15
    assert x_hi[0] == x_lo[0]   # the generator does not touch the coolant
    x_more = np.asarray(F([x1, x2], [u1, u2, lo], [v1 + 1e3, v2, v3, v4]), dtype=float).ravel()
    assert x_more[0] > x_lo[0]
