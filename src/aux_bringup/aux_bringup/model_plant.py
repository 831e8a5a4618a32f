"""
The control-design model (1) run as a plant: a STAND-IN for the truth plant.
It has the same call shape (``aux_common.interfaces.PlantModel``), so a loop can measure the
controller against its own model. A 1 s step of model (1) (the solvers' RK4 step); the electric
variant takes the commanded u1, u2, u3; the mechanical variant runs the pump at engine speed, the
fan through the viscous clutch (aux_truck.components) and the generator on a regulator that
supplies the load. The retarder's heat enters as the truth plant's retarder control accepts it:
derated on the coolant temperature between the truth plant's ``retarder.derate_start_degc`` and
``retarder.derate_zero_degc`` (the oil-temperature derating needs the oil's state, which model (1)
does not have); the rest is the service brakes'.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from aux_common.interfaces import check_command, PlantInputError, PlantOutput, VehicleSample
from aux_common.signals import external_columns
from aux_controller.discretisation import step_function
from aux_controller.model import ControlModelParams
from aux_controller.problem import has_pump_floor, pump_floor
from aux_controller.settings import ControllerSettings
from aux_truck.components import ViscousClutch

ENGINE_MAX_SPEED_RAD_PER_S = 2100 * 2 * math.pi / 60   # [rad/s] end of the VECTO fuel map (doc/sources.md)
PUMP_MAX_POWER_W = 2.0e3      # [W] consistent with ControlModelParams.c10 default (estimate)
FAN_MAX_POWER_W = 12.0e3      # [W] consistent with ControlModelParams.c11 default (estimate)
FAN_DRIVE_RATIO = 1.3         # [-] fan input / engine speed in the mechanical truck (estimate)
NAN = math.nan


def retarder_derate_degc(variant: str) -> tuple[float, float]:
    """The truth plant's coolant-temperature derating ramp of the retarder (start, zero) [degC]."""
    from aux_plant.plant_params import load_plant_params
    p = load_plant_params(variant)
    return p['retarder.derate_start_degc'], p['retarder.derate_zero_degc']


def retarder_acceptance(coolant_degc: float, derate_degc: tuple[float, float]) -> float:
    """Share of the retarder's braking heat its control accepts at this coolant temperature [-]."""
    start, zero = derate_degc
    return float(min(max((zero - coolant_degc) / (zero - start), 0.0), 1.0))


class ModelPlant:
    """Model (1) as a plant, electric or mechanical variant."""

    def __init__(self, params: ControlModelParams, settings: ControllerSettings, variant: str = 'electric',
                 clutch: ViscousClutch | None = None):
        if variant not in ('electric', 'mechanical'):
            raise ValueError(f"plant variant must be 'electric' or 'mechanical', got {variant!r}")
        self.variant = variant
        self.params, self.settings = params, settings
        self.generator_max_power_w = settings.problem.generator_max_power_w
        self.buffer_capacity_j = self.generator_max_power_w / params.c8
        mech = dataclasses.replace(params, c10=0.0, c11=0.0)   # pump and fan off the buffer
        self.step_s = settings.problem.step_s
        self.F = step_function(params if variant == 'electric' else mech, self.step_s)
        self.clutch = clutch or ViscousClutch()
        self.derate_degc = retarder_derate_degc(variant)
        self.reset()

    def reset(self, coolant_temp_degc: float | None = None, soc: float | None = None,
              ambient_temp_degc: float = 20.0, time_s: float = 0.0) -> None:
        self.ambient_degc = float(ambient_temp_degc)
        coolant = 85.0 if coolant_temp_degc is None else float(coolant_temp_degc)
        self.x = np.array([coolant - self.ambient_degc, 0.55 if soc is None else float(soc)], dtype=float)
        self.engagement = 0.0
        self.time_s = float(time_s)
        self.energy_from_engine_j = 0.0

    def mechanical_inputs(self, coolant_degc: float, engine_speed: float):
        """Pump at engine speed; fan through the viscous clutch (engagement lags the temperature)."""
        s = self.settings.problem
        n = float(np.clip(engine_speed / ENGINE_MAX_SPEED_RAD_PER_S, 0.0, 1.0)) if math.isfinite(engine_speed) else 0.5
        self.engagement = self.clutch.step_engagement(self.engagement, coolant_degc, self.step_s)
        ratio = float(self.clutch.speed_ratio(self.engagement))
        u1 = max(n, s.pump_min)
        u2 = max(min(n * FAN_DRIVE_RATIO * ratio, 1.0), s.fan_min)
        fan_in_w = FAN_MAX_POWER_W * u2 ** 3 / ratio     # clutch: equal torques, P_in = P_fan / ratio
        return u1, u2, PUMP_MAX_POWER_W * u1 ** 3, fan_in_w

    def step(self, dt_s: float, sample: VehicleSample, command=None, fallback_reason: str = '') -> PlantOutput:
        if abs(dt_s - self.step_s) > 1e-9:
            raise PlantInputError(f'the model plant steps {self.step_s} s, got dt_s = {dt_s!r}')
        if check_command(command) is not None:   # validated; applied as given (no clipping at the tolerance)
            command = tuple(float(c) for c in command)
        p, s = self.params, self.settings.problem
        accepted = retarder_acceptance(self.x[0] + self.ambient_degc, self.derate_degc)
        v = external_columns(sample.engine_heat_to_coolant_w, sample.retarder_heat_w * accepted,
                             sample.charge_air_heat_w, sample.speed_mps, sample.electrical_load_w)[0]
        if command is None:
            u1, u2, pump_w, fan_w = self.mechanical_inputs(self.x[0] + self.ambient_degc, sample.engine_speed_rad_per_s)
            u3 = float(np.clip(p.c9 * v[3] / p.c8, 0.0, 1.0))   # regulator: supplies the load
            engine_pump_fan_w = pump_w + fan_w
        else:
            u1, u2, u3 = command
            pump = u1
            if has_pump_floor(self.settings):   # the pump runs at max(u1, floor); the power above c10 u1^3 from the bus
                pump = max(u1, float(pump_floor(self.settings, v[0])))
                v[3] += p.c10 * (pump ** 3 - u1 ** 3) / p.c9
            pump_w, fan_w = PUMP_MAX_POWER_W * pump ** 3, FAN_MAX_POWER_W * u2 ** 3
            engine_pump_fan_w = 0.0
        gen_w = u3 * s.generator_max_power_w
        gen_in_w = gen_w / s.generator_efficiency
        aux_w = engine_pump_fan_w + gen_in_w
        self.x = np.array(self.F(self.x, np.array([u1, u2, u3]), v)).ravel()
        if sample.fuel_injected:
            self.energy_from_engine_j += aux_w * dt_s
        self.time_s += dt_s
        return PlantOutput(
            time_s=self.time_s, drive_variant=self.variant, coolant_temp_degc=float(self.x[0] + self.ambient_degc),
            soc=float(self.x[1]), engine_block_temp_degc=NAN, retarder_temp_degc=NAN, radiator_temp_degc=NAN,
            thermostat_opening=NAN, coolant_flow_kg_per_s=NAN, radiator_coolant_flow_kg_per_s=NAN,
            air_flow_kg_per_s=NAN, heat_to_coolant_w=float(v[0]), radiator_heat_w=NAN, pump_speed=float(u1),
            fan_speed=float(u2), fan_clutch_engagement=self.engagement if self.variant == 'mechanical' else NAN,
            pump_power_w=float(pump_w), fan_power_w=float(fan_w), generator_power_w=float(gen_w),
            generator_input_power_w=float(gen_in_w), electrical_load_w=float(v[3]), buffer_power_w=NAN,
            aux_power_from_engine_w=float(aux_w), energy_from_engine_j=self.energy_from_engine_j,
            fallback_active=False, fallback_reason='', ambient_temp_degc=self.ambient_degc,
            x1_k=float(self.x[0]), generator_command=float(u3),
            retarder_heat_accepted_w=float(sample.retarder_heat_w * accepted),
            retarder_derating=1.0 - accepted, service_brake_power_w=float(sample.retarder_heat_w * (1.0 - accepted)))
