"""
The engine's extra friction when it runs below its warm temperature (doc/truck.md, section 11).

The fuel map holds for a warm engine. Below it the oil is more viscous and the rubbing friction
higher: friction mean effective pressure follows the oil's viscosity through the warm-up (Shayler
et al., [COLD1]). The law used here:

- the oil's kinematic viscosity nu(T) by the Walther equation of ASTM D341, log log (nu + 0.7) =
  A - B log T_K, through a 15W-40 heavy-duty oil's nu at 40 and 100 degC;
- rubbing friction proportional to nu^n, with n such that a rise of the engine temperature from 50 to
  80 degC lowers the friction by 44 % (Burke et al., [COLD2], who give 67 % lower viscosity for it;
  the oil here gives 65 %): n = ln(0.56) / ln(nu(80) / nu(50)) = 0.55;
- the oil at the coolant temperature plus a fixed offset (the oil cooler sits on the coolant); the
  sump's lag behind the coolant is not modelled, so short dips are over-counted;
- the extra power at engine speed w and coolant temperature T below the reference T_ref:
  rubbing_share x |M_drag(w)| x w x ((nu(T_oil) / nu(T_ref,oil))^n - 1), with M_drag the fuel map's
  own motoring torque (VECTO .vfld, warm) and rubbing_share its rubbing part (the rest is gas exchange
  and the engine's own accessories). Above T_ref nothing is credited: the map was not measured hotter.

At a 94 degC oil the law gives 1.4 % more rubbing friction per kelvin colder. The parameters and the viscosity
live in aux_common.cold_friction, which the controller's cost reads too. Pure computation (NumPy).
"""
from __future__ import annotations

import numpy as np

from aux_common.cold_friction import COLD_FRICTION, ColdFriction

__all__ = ['COLD_FRICTION', 'ColdFriction', 'extra_friction_power_w', 'friction_factor', 'summary_arguments']


def friction_factor(coolant_temp_degc, law: ColdFriction = COLD_FRICTION) -> np.ndarray:
    """[-] rubbing friction over its warm value: (nu(T_oil) / nu(T_ref,oil))^n below T_ref, 1 at and above it."""
    return law.rubbing_ratio(np.minimum(np.asarray(coolant_temp_degc, dtype=float), law.reference_degc))


def extra_friction_power_w(drag_torque_nm, engine_speed_rad_per_s, coolant_temp_degc,
                           law: ColdFriction = COLD_FRICTION) -> np.ndarray:
    """
    [W] the crankshaft power the engine spends on friction above its warm value.

    ``drag_torque_nm``: the warm motoring torque at the engine speed (negative, VECTO's sign; e.g.
    ``vehicle.drag_torque(w)``), ``engine_speed_rad_per_s`` >= 0. Zero at and above the reference.
    """
    drag = np.asarray(drag_torque_nm, dtype=float)
    speed = np.asarray(engine_speed_rad_per_s, dtype=float)
    temp = np.asarray(coolant_temp_degc, dtype=float)
    if not (np.all(np.isfinite(drag)) and np.all(np.isfinite(speed)) and np.all(np.isfinite(temp))):
        raise ValueError('cold friction: drag torque, engine speed and coolant temperature must be finite')
    warm_rubbing_w = law.rubbing_share * np.abs(np.minimum(drag, 0.0)) * np.maximum(speed, 0.0)
    return warm_rubbing_w * (friction_factor(temp, law) - 1.0)


def summary_arguments(engine_speed_rad_per_s, coolant_temp_degc, law: ColdFriction = COLD_FRICTION) -> dict:
    """
    aux_common.summary.summarize_run's cold-running arguments: the extra friction per step and the reference.
    From the generic 40 t truck's motoring torque (the plant's engine), at the run's engine speeds.
    """
    from aux_truck.vehicle import load_vehicle
    speed = np.asarray(engine_speed_rad_per_s, dtype=float)
    return {'cold_friction_w': extra_friction_power_w(load_vehicle().drag_torque(speed), speed, coolant_temp_degc,
                                                      law),
            'cold_reference_degc': law.reference_degc}
