"""The control model (1) run as a plant: retarder heat as the truth plant's retarder control accepts it."""
import pytest

from aux_bringup.model_plant import ModelPlant
from aux_common.interfaces import VehicleSample
from aux_controller.model import ControlModelParams
from aux_controller.settings import ControllerSettings
from aux_plant.plant_params import load_plant_params


@pytest.mark.parametrize('coolant_degc', [90.0, 99.0, 101.0, 106.0])
def test_retarder_heat_is_derated_on_the_coolant_as_in_the_truth_plant(coolant_degc):
    p = load_plant_params('electric')
    start, zero = p['retarder.derate_start_degc'], p['retarder.derate_zero_degc']
    share = min(max((zero - coolant_degc) / (zero - start), 0.0), 1.0)   # by hand, the truth plant's ramp
    plant = ModelPlant(ControlModelParams(), ControllerSettings(), 'electric')
    plant.reset(coolant_temp_degc=coolant_degc, soc=0.5, ambient_temp_degc=20.0)
    out = plant.step(1.0, VehicleSample(speed_mps=22.0, engine_speed_rad_per_s=125.0, engine_heat_to_coolant_w=20e3,
                                        retarder_heat_w=300e3, fuel_injected=False, ambient_temp_degc=20.0),
                     (0.5, 0.5, 0.5))
    assert out.retarder_heat_accepted_w == pytest.approx(300e3 * share)
    assert out.service_brake_power_w == pytest.approx(300e3 * (1.0 - share))
    assert out.heat_to_coolant_w == pytest.approx(20e3 + 300e3 * share)
