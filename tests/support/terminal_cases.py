"""
Hand-made cases of the terminal-value tests (``terminal_soc_value`` lookahead and threshold).

A road of ``delta`` samples with the coolant held at mid-band, and the short problem solved over it.
"""
from __future__ import annotations

import numpy as np

from aux_common.signals import ExternalSeries
from aux_controller.model import ControlModelParams, f1
from aux_controller.nlp import NlpSolver
from aux_controller.problem import state_bounds

AMBIENT_DEGC = 20.0
# c8 = 10 kW over 1 kWh: 1/360 SOC per second at u3 = 1 (360 s per unit of SOC); c9 v4 = 1/3600 per second at 1 kW
BARE = ControlModelParams(c7=0.0, c10=0.0, c11=0.0)
P = ControlModelParams()
X_MIN, X_MAX = 0.2, 0.9   # the default band, soc_margin 0
V2_W, V3_M_PER_S, LOAD_W = 5e3, 20.0, 1e3


def tail(delta, load_w=0.0, braking_w=None) -> ExternalSeries:
    """A tail past the horizon: ``delta`` per second, no heat, 20 m/s, ``load_w`` of electrical load."""
    delta = np.asarray(delta, dtype=float)
    v = np.tile([0.0, 0.0, 20.0, 0.0], (len(delta), 1))
    v[:, 3] = load_w
    return ExternalSeries(v, delta, AMBIENT_DEGC, braking_w)


def solve_held(settings, after):
    """
    From mid-band, fuel injected over the 3 stages, the coolant held, 1 kW of load; ``after``: delta past them.

    Returns the result (asserted successful) and the start state.
    """
    s = settings.replace(solver_tolerance=1e-8)
    b = state_bounds(s, AMBIENT_DEGC)
    heat_w = -f1(b.x_mid[0], s.problem.pump_min, s.problem.fan_min, 0.0, V2_W, V3_M_PER_S, P) / P.c1
    delta = np.r_[np.ones(3), np.asarray(after, dtype=float)]
    v = np.tile([heat_w, V2_W, V3_M_PER_S, LOAD_W], (len(delta), 1))
    r = NlpSolver(s, P, state_constraints='hard').solve(b.x_mid, ExternalSeries(v, delta, AMBIENT_DEGC, None))
    assert r.success, r.status
    return r, b.x_mid
