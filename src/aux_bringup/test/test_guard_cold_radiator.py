"""
The guard's blend towards full cooling meets a cold radiator without taking the rise across the engine above its limit.

aux_controller.guard.CoolantGuard.apply moves pump and fan towards full cooling at once when the coolant nears its top
limit. A plan holding the coolant near its bound on a low radiator flow leaves the radiator 30-40 K below the coolant;
a step of the radiator flow then pushes that cold coolant into the engine: on koblenz_trier_stop with the map
prediction the rise went to 12.6 K at full pump speed, where the pump's own control can do no more. The valve of the
electric pump (aux_plant.cooling, floor protection) passes only the radiator flow the full pump flow holds within the
limit (doc/controller.md, section 8, "The guard's step into a cold radiator").
"""
from __future__ import annotations

import numpy as np
import pytest

from aux_common.interfaces import VehicleSample
from aux_controller.guard import CoolantGuard
from aux_controller.model import ControlModelParams
from aux_controller.settings import ControllerSettings
from aux_plant.plant import Plant
from aux_plant.plant_params import load_plant_params

pytestmark = pytest.mark.slow   # 1020 s of the truth plant per case, a few seconds

S = ControllerSettings()
HOLD_DEGC = 93.0


def _sample(heat_w, ambient_degc):
    return VehicleSample(speed_mps=22.0, engine_speed_rad_per_s=130.0, engine_heat_to_coolant_w=heat_w,
                         charge_air_heat_w=3.3e4, fuel_injected=True, ambient_temp_degc=ambient_degc)


def _guard_meets_a_cold_radiator(params, ambient_degc=20.0, heat_w=2.4e5):
    """
    The state before a climb, the guard's commands over it and the plant's outputs.
    900 s holding HOLD_DEGC on a low radiator flow at 100 kW, then 120 s of a climb's heat with the plan's low radiator
    flow kept and the guard between plan and plant.
    """
    plant = Plant(params)
    plant.reset(HOLD_DEGC, 0.6, ambient_degc)
    guard = CoolantGuard(S, ControlModelParams())
    temp, u1 = HOLD_DEGC, S.problem.pump_min
    for k in range(900):
        u = (u1, S.problem.fan_min, 0.3)
        guard.observe(float(k), temp, u)     # applied, as at the end of CoolantGuard.apply
        out = plant.step(1.0, _sample(1.0e5, ambient_degc), u)
        temp = out.coolant_temp_degc
        u1 = float(np.clip(u1 + 0.02 * (temp - HOLD_DEGC), S.problem.pump_min, 1.0))
    before, commands, outputs = out, [], []
    for k in range(900, 1020):
        cmd = guard.apply(float(k), temp, (u1, S.problem.fan_min, 0.3))
        out = plant.step(1.0, _sample(heat_w, ambient_degc), cmd)
        temp = out.coolant_temp_degc
        commands.append(cmd)
        outputs.append(out)
    return before, commands, outputs


@pytest.mark.parametrize('ambient_degc', [5.0, 20.0])
def test_the_guards_step_into_a_cold_radiator_keeps_the_rise_and_the_coolant_within_their_limits(ambient_degc):
    params = load_plant_params('electric')
    before, commands, outputs = _guard_meets_a_cold_radiator(params, ambient_degc)
    limit = params.values['engine.max_coolant_rise_k']
    # the case: the radiator 25 K or more below the coolant, and the guard stepping the radiator flow by more than half
    assert before.coolant_temp_degc - before.radiator_temp_degc > 25.0
    steps = np.diff([before.pump_speed] + [c[0] for c in commands])
    assert steps.max() > 0.5
    assert max(o.engine_coolant_rise_k for o in outputs) <= limit + 0.05      # the summaries' tolerance
    assert max(o.coolant_temp_degc for o in outputs) <= S.problem.coolant_max_degc
    # the valve held radiator flow back at full pump speed: less than asked for, the rest through the bypass
    held = [o for o, c in zip(outputs, commands) if o.pump_speed > 0.999]
    assert held and any(o.radiator_coolant_flow_kg_per_s < 0.9 * c[0] * o.coolant_flow_kg_per_s
                        for o, c in zip(outputs, commands) if o.pump_speed > 0.999)


def test_without_the_valves_limit_the_same_step_takes_the_rise_above_its_limit():
    """The pump's rise control alone (the plant before the valve's limit): the case the test above must pass."""
    params = load_plant_params('electric').replace({'electric_drive.valve_rise_protection': False})
    _, _, outputs = _guard_meets_a_cold_radiator(params)
    rise = max(o.engine_coolant_rise_k for o in outputs)
    assert rise > params.values['engine.max_coolant_rise_k'] + 1.0
    assert any(o.pump_speed > 0.999 and o.engine_coolant_rise_k > 11.0 for o in outputs)
