"""
The plant node's work per message, without ROS (aux_plant.plant_node is the shell around it).

* :func:`command_plan` checks an AuxCommand's plan ahead;
* :func:`step_messages` steps the plant over one vehicle-state interval and builds the
  PlantState and ExternalVariables messages it publishes; :func:`initial_messages` those of the
  first sample, before any step.

bench/fixed_costs.py plant-node runs the node's callbacks on a results bag's messages; doc/plant.md,
"CPU per step (issue 17)".
"""
from __future__ import annotations

import math

from aux_common.interfaces import check_command, PlantInputError, PlantOutput, VehicleSample
from aux_common.messages import plant_state_values
from aux_msgs.msg import ExternalVariables, PlantState
from aux_plant.plant import Plant

DOUBLE_FIELDS = tuple(f for f, t in PlantState.get_fields_and_field_types().items() if t == 'double')


def command_plan(msg):
    """
    An AuxCommand's plan ahead as (step_s, [(u1, u2, u3), ...]), or None without one.
    Raises PlantInputError with the reason for a bad plan.
    """
    arrays = (msg.plan_pump_speed, msg.plan_fan_speed, msg.plan_generator_power)
    n = len(arrays[0])
    if n == 0 and len(arrays[1]) == 0 and len(arrays[2]) == 0:
        return None
    if not (math.isfinite(msg.plan_step_s) and msg.plan_step_s > 0) or any(len(a) != n for a in arrays):
        raise PlantInputError(f'plan with step {msg.plan_step_s!r} s and lengths {[len(a) for a in arrays]}: '
                              'needs a positive step and three arrays of equal length')
    try:
        plan = [check_command(u) for u in zip(*arrays)]
    except PlantInputError as exc:
        raise PlantInputError(f'plan: {exc}') from None
    return float(msg.plan_step_s), plan


def external_variables(sample: VehicleSample, header, electrical_load_w: float) -> ExternalVariables:
    """The external variables as measured at this sample (v1..v4, delta)."""
    return ExternalVariables(
        header=header, v1_heat_to_coolant_w=float(sample.engine_heat_to_coolant_w + sample.retarder_heat_w),
        v2_charge_air_heat_w=float(sample.charge_air_heat_w), v3_vehicle_speed_mps=float(sample.speed_mps),
        v4_electrical_load_w=float(electrical_load_w), fuel_injected=bool(sample.fuel_injected),
        ambient_temp_degc=float(sample.ambient_temp_degc))


def initial_messages(plant: Plant, sample: VehicleSample, header) -> tuple[PlantState, ExternalVariables]:
    """The state at the first sample, before any step: temperatures and SOC; flows and powers NaN."""
    electric = plant.variant == 'electric'
    state = PlantState(header=header, drive_variant=plant.variant, **{f: math.nan for f in DOUBLE_FIELDS})
    state.coolant_temp_degc = float(plant.x[0])
    state.soc = float(plant.soc)
    state.energy_from_engine_j = 0.0
    state.fallback_active = electric
    state.fallback_reason = 'no command received yet' if electric else ''
    return state, external_variables(sample, header, plant.other_load_w(sample))


def step_messages(plant: Plant, dt_s: float, held: VehicleSample, sample: VehicleSample, command, reason: str,
                  header) -> tuple[PlantOutput, PlantState, ExternalVariables]:
    """
    Step the plant dt_s with the held sample (the previous one) and the command.
    Returns the output and the messages stamped with header; ``sample`` (the new one) gives the
    external variables.
    """
    out = plant.step(dt_s, held, command, fallback_reason=reason)
    return (out, PlantState(header=header, **plant_state_values(out)),
            external_variables(sample, header, out.electrical_load_w))
