"""
bench/bench_disturbed_loop.py's per-step series: the guard's log and the arrays it writes, by hand.

The figures of doc/controller.md section 8 ("The guard's step into a cold radiator") come from these series.
"""
from __future__ import annotations

import math
import types

import numpy as np
import pytest
from support.bench_scripts import load

from aux_controller import guard
from aux_controller.settings import ControllerSettings


@pytest.fixture(scope='module')
def bench():
    return load('bench_disturbed_loop')


def test_the_guard_log_keeps_the_plans_and_the_guarded_command_of_each_step(bench, monkeypatch):
    monkeypatch.setattr(guard.CoolantGuard, 'apply', guard.CoolantGuard.apply)   # restored after the test
    log = bench.GuardLog()
    log.install()
    g = guard.CoolantGuard(ControllerSettings())
    plan = (0.06, 0.1, 0.4)
    first = g.apply(0.0, 93.5, plan)         # below the guard's zone (94-94.5 degC with the defaults): the plan passes
    slow = g.apply(1.0, 93.6, plan)          # 0.1 K/s: 93.7 extrapolated, still below it
    hot = g.apply(2.0, 94.25, plan)          # 0.65 K/s: 94.9 extrapolated, all the way into it: full cooling
    assert first == plan and slow == plan and hot[:2] == pytest.approx((1.0, 1.0))
    arrays = log.arrays([0.0, 1.0, 2.0, 3.0])
    assert arrays['plan_u'][:3] == [plan, plan, plan]
    assert arrays['guarded_u'][:3] == [first, slow, hot]
    assert all(math.isnan(x) for x in arrays['plan_u'][3] + arrays['guarded_u'][3])   # no guard: the fallback


def test_the_series_holds_the_columns_outputs_road_and_the_guards_commands_per_step(bench):
    import dataclasses

    @dataclasses.dataclass
    class Trace:
        route_name: str
        speed_mps: list
        engine_heat_to_coolant_w: list

    road = types.SimpleNamespace(trace=Trace('r', [20.0, 21.0, 0.0], [1e5, 2e5, 3e5]))
    out = {'road': road, 'series': {'time_s': np.array([0.0, 1.0, 2.0]), 'u1': np.array([0.1, 0.677, 1.0])},
           'outputs': {'engine_coolant_rise_k': np.array([9.8, 12.6, 9.8]), 'drive_variant': ['electric'] * 3,
                       'fallback_reason': [''] * 3},
           'modes': ['optimal', 'optimal', 'fallback'],
           'statuses': [{'solved': True}, {'solved': False}, {'solved': False}]}
    log = bench.GuardLog()
    log.plan = {0.0: (0.1, 0.1, 0.5), 1.0: (0.07, 0.1, 0.47)}
    log.guarded = {0.0: (0.1, 0.1, 0.5), 1.0: (0.677, 0.688, 1.0)}
    s = bench.series_arrays(out, log)
    assert 'out_drive_variant' not in s and 'out_fallback_reason' not in s and 'road_route_name' not in s
    np.testing.assert_array_equal(s['out_engine_coolant_rise_k'], [9.8, 12.6, 9.8])
    np.testing.assert_array_equal(s['u1'], [0.1, 0.677, 1.0])
    np.testing.assert_array_equal(s['road_speed_mps'], [20.0, 21.0, 0.0])
    np.testing.assert_array_equal(s['road_engine_heat_to_coolant_w'], [1e5, 2e5, 3e5])
    assert list(s['mode']) == ['optimal', 'optimal', 'fallback'] and list(s['solved']) == [True, False, False]
    assert s['guarded_u'].shape == (3, 3) and s['guarded_u'][1, 0] == 0.677 and s['plan_u'][1, 0] == 0.07
    assert np.isnan(s['plan_u'][2]).all()
    assert 'plan_u' not in bench.series_arrays(out)                      # without a guard log
