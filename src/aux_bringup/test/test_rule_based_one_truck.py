"""
The rule-based electric truck regulates its coolant as the reference truck's thermostat does.

aux_controller.baselines against aux_plant's mechanical parameters: the pump leaves its minimum where the
thermostat starts to open, so the electric truck without prediction runs its engine as warm as the truck it
replaces (doc/controller.md, section 9).
"""
from __future__ import annotations

import pytest

from aux_common.interfaces import PlantSnapshot
from aux_controller.baselines import RuleBasedController, RuleBasedSettings
from aux_controller.model import ControlModelParams
from aux_controller.settings import ControllerSettings
from aux_plant.plant_params import load_plant_params


def test_the_pump_starts_where_the_reference_thermostat_starts_to_open():
    thermostat_start = load_plant_params('mechanical').values['thermostat.opening_start_degc']
    assert RuleBasedSettings().pump_start_degc == thermostat_start
    # full speed below the coolant limit the controllers hold
    assert RuleBasedSettings().pump_full_degc < ControllerSettings().problem.coolant_max_degc


RAMP_BY_HAND = [(70.0, 0.0), (84.0, 0.0), (86.0, 0.25), (90.0, 0.75), (92.0, 1.0), (99.0, 1.0)]


@pytest.mark.parametrize('temp_degc, share', RAMP_BY_HAND)
def test_pump_ramp_by_hand(temp_degc, share):
    settings = ControllerSettings()
    rb = RuleBasedController(settings, ControlModelParams())   # the default ramp: 84 to 92 degC
    u1 = rb.command_at(0.0, PlantSnapshot(0.0, temp_degc, 0.55, 25.0, 1200.0)).pump_speed
    pump_min = settings.problem.pump_min
    assert u1 == pytest.approx(pump_min + (1.0 - pump_min) * share, abs=1e-12)
