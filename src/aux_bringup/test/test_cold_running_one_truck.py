"""
One truck: the controller's cold-running term (aux_controller.model.ColdRunning) is the law the run summaries book.

The controller may not import the truck, so its motoring-torque curve is its own copy of the generic 40 t truck's
(VECTO .vfld); this test holds it to aux_truck.vehicle's, and the term, far enough below the reference for the
smoothing not to matter, to aux_truck.cold_running's extra friction.
"""
from __future__ import annotations

import numpy as np
import pytest

from aux_common.units import RPM
from aux_controller.model import cold_friction_power_w, ColdRunning, warm_rubbing_power_w
from aux_truck.cold_running import COLD_FRICTION, extra_friction_power_w
from aux_truck.vehicle import load_vehicle

CR = ColdRunning()


def test_the_drag_curve_is_the_truck_s():
    vehicle = load_vehicle()
    assert np.asarray(CR.drag_speed_rpm) * RPM == pytest.approx(vehicle.full_load_speed_rad_per_s, rel=1e-6)
    assert np.asarray(CR.drag_torque_nm) == pytest.approx(vehicle.drag_torque_nm, abs=1e-9)
    assert CR.law == COLD_FRICTION


@pytest.mark.parametrize('engine_rpm', [700.0, 1200.0, 1750.0])
@pytest.mark.parametrize('coolant_degc', [50.0, 70.0, 80.0])
def test_the_term_is_the_ledger_s_extra_friction(engine_rpm, coolant_degc):
    speed = engine_rpm * RPM
    ledger = float(extra_friction_power_w(load_vehicle().drag_torque(speed), speed, coolant_degc))
    warm = warm_rubbing_power_w(speed, CR)
    # 4 K and more below the reference the smoothing is off by under 1e-3 K: 1.3e-5 relative at 80 degC
    assert float(cold_friction_power_w(coolant_degc - 20.0, 20.0, warm, CR)) == pytest.approx(ledger, rel=5e-5)
    assert ledger > 0.0
