"""
The engine's cold-running friction law, shared by the truck's ledger and the controller's cost.

aux_truck.cold_running books it in the run summaries; aux_controller prices it in cost (2). The law
and its sources are in aux_truck.cold_running's docstring, doc/truck.md section 17 and doc/sources.md
section 17: the oil's viscosity by ASTM D341's Walther equation, rubbing friction ~ nu^n, the oil a
fixed offset above the coolant, the warm rubbing friction a share of the fuel map's motoring torque.

The viscosity and the friction ratio work on floats, NumPy arrays and CasADi symbols alike (CasADi is
only imported for a symbolic argument), so the NLP sees the same expressions the ledger evaluates.
"""
from __future__ import annotations

import dataclasses
import math


def _symbolic(value) -> bool:
    return type(value).__module__.startswith('casadi')


def _log10(z):
    if _symbolic(z):
        import casadi as ca
        return ca.log10(z)
    import numpy as np
    return np.log10(z)


@dataclasses.dataclass(frozen=True)
class ColdFriction:
    """The cold-running friction law's parameters (sources: doc/sources.md, "Cold running")."""

    # [degC] the warm engine of the fuel map: the reference truck's thermostat starts to open at 84 degC
    # (aux_plant/config/plant_mechanical.yaml; Cummins ISX, DD15: 82-85 degC)
    reference_degc: float = 84.0
    # [K] estimate: the oil runs this much above the coolant outlet (oil cooler on the coolant)
    oil_above_coolant_k: float = 10.0
    # [mm^2/s] estimate of a 15W-40 heavy-duty oil: 110 at 40 degC (data sheets 105-120), 14.5 at
    # 100 degC (SAE J300's 40 grade: 12.5 to below 16.3) [COLD4]
    oil_viscosity_40c_mm2_per_s: float = 110.0
    oil_viscosity_100c_mm2_per_s: float = 14.5
    # [-] friction 44 % lower at 80 than at 50 degC [COLD2]; the exponent of the viscosity follows from it
    friction_ratio_80_over_50: float = 0.56
    # [-] estimate: the rubbing part of the motoring torque; accessories take 20-30 % of a heavy-duty
    # diesel's mechanical losses [COLD3], gas exchange while motoring about another 10-20 % (estimate)
    rubbing_share: float = 0.6

    def __post_init__(self):
        for name, lo, hi in (('reference_degc', 40.0, 110.0), ('oil_above_coolant_k', 0.0, 40.0),
                             ('oil_viscosity_40c_mm2_per_s', 20.0, 500.0), ('oil_viscosity_100c_mm2_per_s', 3.0, 40.0),
                             ('friction_ratio_80_over_50', 0.1, 1.0), ('rubbing_share', 0.0, 1.0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                    math.isfinite(value) and lo <= value <= hi):
                raise ValueError(f'cold friction: {name} must be within {lo}..{hi}, got {value}')
        if self.oil_viscosity_100c_mm2_per_s >= self.oil_viscosity_40c_mm2_per_s:
            raise ValueError('cold friction: the oil must be thinner at 100 than at 40 degC')

    def _walther(self):
        points = (self.oil_viscosity_40c_mm2_per_s, self.oil_viscosity_100c_mm2_per_s)
        z = [math.log10(math.log10(v + 0.7)) for v in points]
        lt = [math.log10(313.15), math.log10(373.15)]
        b = (z[0] - z[1]) / (lt[1] - lt[0])
        return z[0] + b * lt[0], b

    def oil_viscosity_mm2_per_s(self, oil_temp_degc):
        """[mm^2/s] the oil's kinematic viscosity (ASTM D341's Walther equation through the two points)."""
        a, b = self._walther()
        if not _symbolic(oil_temp_degc):
            import numpy as np
            oil_temp_degc = np.asarray(oil_temp_degc, dtype=float)
        return 10.0 ** (10.0 ** (a - b * _log10(oil_temp_degc + 273.15))) - 0.7

    @property
    def viscosity_exponent(self) -> float:
        """[-] n in friction ~ nu^n, from the friction ratio between 80 and 50 degC."""
        ratio = float(self.oil_viscosity_mm2_per_s(80.0) / self.oil_viscosity_mm2_per_s(50.0))
        return math.log(self.friction_ratio_80_over_50) / math.log(ratio)

    def rubbing_ratio(self, coolant_temp_degc):
        """
        [-] rubbing friction at a coolant temperature over its value at the reference, (nu(T_oil) / nu(T_ref,oil))^n.
        Not clipped at the reference (below 1 above it): the ledger and the cost each say what they credit there.
        """
        warm = float(self.oil_viscosity_mm2_per_s(self.reference_degc + self.oil_above_coolant_k))
        if _symbolic(coolant_temp_degc):
            return self._rubbing_ratio_symbolic(coolant_temp_degc, warm)
        return (self.oil_viscosity_mm2_per_s(coolant_temp_degc + self.oil_above_coolant_k) / warm) \
            ** self.viscosity_exponent

    def _rubbing_ratio_symbolic(self, coolant_temp_degc, warm: float):
        """
        rubbing_ratio for a CasADi symbol, in exp and log only (the same values to rounding).

        10^(10^(a - b log10 T)) - 0.7 is exp(exp(a ln 10 - b ln T) ln 10) - 0.7, and (nu / nu_warm)^n is
        exp(n (ln nu - ln nu_warm)): no pow, whose derivatives in the NLP's Hessian cost more
        (doc/controller.md, section 18).
        """
        import casadi as ca
        a, b = self._walther()
        ln10 = math.log(10.0)
        temp_k = coolant_temp_degc + self.oil_above_coolant_k + 273.15
        nu = ca.exp(ln10 * ca.exp(a * ln10 - b * ca.log(temp_k))) - 0.7
        n = self.viscosity_exponent
        return ca.exp(n * ca.log(nu) - n * math.log(warm))


COLD_FRICTION = ColdFriction()
