"""
The two reference controllers: ``rule_based`` and ``traditional``.
``rule_based`` is electrification without prediction, also the safe fallback; ``traditional`` is
the reference truck: everything mechanical, nothing to command.

Both implement ``aux_common.interfaces.Controller``.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from aux_common.interfaces import Command, ControllerStatus, PlantSnapshot
from aux_controller.model import ControlModelParams
from aux_controller.settings import ControllerSettings


@dataclasses.dataclass(frozen=True)
class RuleBasedSettings:
    """
    Thermostat-like feedback (after the reference truck's thermostat and viscous clutch; doc/sources.md).

    Pump and fan leave their minimum and reach full speed between the temperatures below; the
    generator charges below the state-of-charge set point. The pump starts where the reference
    truck's thermostat starts to open, so the electric truck runs its engine as warm as the truck it
    replaces (doc/controller.md, section 9).
    """

    pump_start_degc: float = 84.0     # [degC] pump leaves its minimum: the thermostat's opening start
    pump_full_degc: float = 92.0      # [degC] pump at full speed
    fan_start_degc: float = 86.0      # [degC] fan leaves its minimum
    fan_full_degc: float = 95.0       # [degC] fan at full speed
    soc_set_point: float = 0.55       # [-] generator charges below this
    soc_gain: float = 20.0            # [1/-] extra u3 per unit SOC below the set point

    def __post_init__(self):
        if not self.pump_full_degc > self.pump_start_degc or not self.fan_full_degc > self.fan_start_degc:
            raise ValueError('RuleBasedSettings: full temperatures must exceed start temperatures')
        if not 0 < self.soc_set_point < 1 or self.soc_gain <= 0:
            raise ValueError('RuleBasedSettings: need 0 < soc_set_point < 1 and soc_gain > 0')


class RuleBasedController:
    """
    Electric pump and fan proportional to coolant temperature; generator holds the SOC set point.

    It ignores delta and the future: the generator charges whenever the SOC is below its set point and
    otherwise supplies the present load (pump, fan, others), so the SOC stays at the set point.
    """

    name = 'rule_based'
    drive_variant = 'electric'
    uses_prediction = False

    def __init__(self, settings: ControllerSettings | None = None, params: ControlModelParams | None = None,
                 rules: RuleBasedSettings | None = None):
        self.settings = settings or ControllerSettings()
        self.params = params or ControlModelParams()
        self.rules = rules or RuleBasedSettings()
        self.solve_times_s: list[float] = []
        self._status = ControllerStatus(controller=self.name)

    def reset(self) -> None:
        self._status = ControllerStatus(controller=self.name)

    def update(self, t_s: float, state: PlantSnapshot, prediction=None) -> ControllerStatus:
        return self._status

    def status(self) -> ControllerStatus:
        return self._status

    def plan_ahead(self, t_s: float, n: int) -> list[tuple[float, float, float]]:
        """No plan: the rule answers the present state only."""
        return []

    def change_supervision(self, settings: ControllerSettings) -> None:
        """The rule reads the problem's actuator minima only; the problem must stay as built."""
        if settings.problem != self.settings.problem:
            raise ValueError('only the supervision settings can change while the controller runs')
        self.settings = settings

    def command_at(self, t_s: float, state: PlantSnapshot, mode: str | None = None) -> Command:
        r, s, p = self.rules, self.settings, self.params
        temp = state.coolant_temp_degc
        u1 = float(np.clip((temp - r.pump_start_degc) / (r.pump_full_degc - r.pump_start_degc), 0, 1))
        u1 = s.problem.pump_min + (1 - s.problem.pump_min) * u1
        u2 = float(np.clip((temp - r.fan_start_degc) / (r.fan_full_degc - r.fan_start_degc), 0, 1))
        u2 = s.problem.fan_min + (1 - s.problem.fan_min) * u2
        hold = (p.c9 * state.v4_electrical_load_w + p.c10 * u1 ** 3 + p.c11 * u2 ** 3) / p.c8
        u3 = float(np.clip(hold + r.soc_gain * (r.soc_set_point - state.soc), 0.0, 1.0))
        return Command(u1, u2, u3, mode or self.name)


class TraditionalController:
    """
    The reference truck: nothing to command.
    Mechanical pump at engine speed, fan through the viscous clutch, generator under its voltage
    regulator. All of that is the plant's mechanical variant; the controller commands nothing
    (``command_at`` returns None) and only reports its status.
    """

    name = 'traditional'
    drive_variant = 'mechanical'
    uses_prediction = False

    def __init__(self, *_, **__):
        self.solve_times_s: list[float] = []
        self._status = ControllerStatus(controller=self.name, status='mechanical drives')

    def reset(self) -> None:
        pass

    def update(self, t_s: float, state: PlantSnapshot, prediction=None) -> ControllerStatus:
        return self._status

    def status(self) -> ControllerStatus:
        return self._status

    def plan_ahead(self, t_s: float, n: int) -> list[tuple[float, float, float]]:
        return []

    def change_supervision(self, settings) -> None:
        """Nothing to supervise: the mechanical drives do not read the settings."""

    def command_at(self, t_s: float, state: PlantSnapshot):
        return None
