"""
The fallback takes over from a plan without flushing the cold radiator into the engine (truth plant).

aux_controller.receding_horizon.OptimalController hands a step whose solve was late or failed to the rule-based
fallback through aux_controller.guard.CoolantGuard.hand_over. A plan often holds the coolant at its bound (94 degC)
with the radiator flow low (the pump at its floor, the rest through the bypass), so the radiator cools towards the
ambient; the rule asks for full pump above 92 degC. As a step, that pushed the cold radiator coolant into the engine:
the rise across it went to 13-14 K at full pump speed on sodertalje_norrkoping with the 1 s budget
(doc/controller.md, section 8).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from aux_common.interfaces import PlantSnapshot, VehicleSample
from aux_controller import guard
from aux_controller.model import ControlModelParams
from aux_controller.nlp import NlpSolver
from aux_controller.receding_horizon import OptimalController
from aux_controller.settings import ControllerSettings
from aux_plant.plant import Plant
from aux_plant.plant_params import load_plant_params

pytestmark = pytest.mark.slow   # 960 s of the truth plant per case, about 15 s

S = ControllerSettings().replace(horizon_s=60.0, control_horizon_s=20.0)
P = ControlModelParams()
HOLD_DEGC = 94.0   # the plan's bound with the default 1 K margin


@pytest.fixture(scope='module')
def solver():
    return NlpSolver(S, P)   # never solves here: the controller has no plan, so its fallback drives


def _hand_over(ambient_degc, solver, slew_per_s, monkeypatch, params=None):
    """
    900 s of a plan holding HOLD_DEGC on a low radiator flow, then 60 s of the fallback: the plant's outputs then.

    The plan's commands are recorded by the guard as applied (as CoolantGuard.apply does; the hold stays below its
    zone); then the controller has no plan and its fallback drives (command_at), as after a late or failed solve.
    """
    monkeypatch.setattr(guard, 'FALLBACK_PUMP_SLEW_PER_S', slew_per_s)
    plant = Plant(load_plant_params('electric') if params is None else params)
    plant.reset(HOLD_DEGC, 0.6, ambient_degc)
    sample = VehicleSample(speed_mps=22.0, engine_speed_rad_per_s=130.0, engine_heat_to_coolant_w=1.0e5,
                           charge_air_heat_w=3.3e4, fuel_injected=True, ambient_temp_degc=ambient_degc)
    ctrl = OptimalController(S, P, solver=solver)
    temp, u1 = HOLD_DEGC, S.problem.pump_min
    for k in range(900):
        u = (u1, S.problem.fan_min, 0.3)
        ctrl.guard.observe(float(k), temp, u)   # applied, as at the end of CoolantGuard.apply
        out = plant.step(1.0, sample, u)
        temp = out.coolant_temp_degc
        u1 = float(np.clip(u1 + 0.02 * (temp - HOLD_DEGC), S.problem.pump_min, 1.0))
    before = out
    outputs, commands = [], []
    for k in range(900, 960):
        cmd = ctrl.command_at(float(k), PlantSnapshot(float(k), temp, out.soc, ambient_degc, 1200.0))
        assert cmd.mode == 'fallback'
        out = plant.step(1.0, sample, (cmd.pump_speed, cmd.fan_speed, cmd.generator_power))
        temp = out.coolant_temp_degc
        outputs.append(out)
        commands.append(cmd)
    return before, outputs, commands


@pytest.mark.parametrize('ambient_degc', [5.0, 20.0])
def test_the_fallback_holds_the_rise_across_the_engine_after_a_plan_on_a_low_radiator_flow(
        ambient_degc, solver, monkeypatch):
    before, outputs, commands = _hand_over(ambient_degc, solver, guard.FALLBACK_PUMP_SLEW_PER_S, monkeypatch)
    limit = load_plant_params('electric').values['engine.max_coolant_rise_k']
    # the case: the radiator 30-45 K below the coolant, its flow a fifth of the pump's or less, the rule asking for more
    assert before.coolant_temp_degc - before.radiator_temp_degc > 30.0
    assert before.radiator_coolant_flow_kg_per_s < 0.25 * before.coolant_flow_kg_per_s
    assert commands[0].pump_speed < 0.2
    rise = [o.engine_coolant_rise_k for o in outputs]
    assert max(rise) <= limit + 0.05          # the summaries' tolerance (aux_common.summary)
    assert max(o.coolant_temp_degc for o in outputs) <= S.problem.coolant_max_degc
    # the fallback does cool: its radiator flow rises at the slew rate while the rule asks for more, the coolant falls
    assert [c.pump_speed for c in commands[:6]] == pytest.approx(
        [commands[0].pump_speed + k * guard.FALLBACK_PUMP_SLEW_PER_S for k in range(6)], abs=1e-12)
    assert outputs[-1].coolant_temp_degc < HOLD_DEGC - 1.0


@pytest.mark.parametrize('ambient_degc', [5.0, 20.0])
def test_a_step_to_the_rules_command_takes_the_rise_above_the_limit(ambient_degc, solver, monkeypatch):
    """
    The same hand-over as a step (no rate limit, the fallback before): the case the test above must pass.
    On the plant before the valve's rise limit (electric_drive.valve_rise_protection off). With the valve's limit the
    plant holds the step too (test_guard_cold_radiator.py), the radiator flow it passes then less than asked for.
    """
    params = load_plant_params('electric')
    _, outputs, commands = _hand_over(ambient_degc, solver, math.inf, monkeypatch,
                                      params.replace({'electric_drive.valve_rise_protection': False}))
    limit = params.values['engine.max_coolant_rise_k']
    assert commands[0].pump_speed == 1.0
    assert max(o.engine_coolant_rise_k for o in outputs) > limit + 1.0
    _, outputs, _ = _hand_over(ambient_degc, solver, math.inf, monkeypatch, params)
    assert max(o.engine_coolant_rise_k for o in outputs) <= limit + 0.05
    assert outputs[0].radiator_coolant_flow_kg_per_s < 0.9 * outputs[0].coolant_flow_kg_per_s
