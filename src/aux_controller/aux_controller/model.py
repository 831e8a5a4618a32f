"""
The paper's second-order control-design model (1), section 4.1, in one place.

States, inputs and external variables, in the order used everywhere in the project:

* x1: coolant temperature minus ambient temperature [K]
* x2: state of charge of the energy buffer [-] (0..1)
* u1: water pump speed, normalised 0..1
* u2: cooling fan speed, normalised 0..1
* u3: generator electrical power, normalised 0..1
* v1: heat flow into the coolant [W] (engine + retarder)
* v2: heat emitted in the charge-air cooler [W]
* v3: vehicle speed [m/s]
* v4: electrical load of consumers other than pump and fan [W]
* delta: 1 when fuel is injected, 0 when not (not part of the dynamics; weights the cost)

    f1 = -c2 (x1 - c6 v2 / (u2 + c3 v3)) * u1 (u2 + c3 v3) / (c4 u1 + u1 (u2 + c3 v3) + c5 (u2 + c3 v3)) + c1 v1
    f2 = psi - c7 psi^2,   psi = c8 u3 - c9 v4 - c10 u1^3 - c11 u2^3

exactly as written in the paper. The functions work on floats, NumPy arrays and CasADi symbols
alike (only arithmetic is used), so the optimizer, the fit and the tests share one definition.
"""
from __future__ import annotations

import dataclasses
import math
import pathlib
from typing import Any

from aux_common.cold_friction import ColdFriction
from aux_common.config import read_yaml
from aux_common.signals import V1, V2, V3, V4
from aux_common.units import RPM


# The generator the default constants describe: c8 = 10 kW over a 1 kWh buffer (c8 default below).
DEFAULT_GENERATOR_MAX_POWER_W = 10e3


class ControlModelParamsError(ValueError):
    """Control-model constants that cannot be used; the message names the file (or source) and constant."""


@dataclasses.dataclass(frozen=True)
class ControlModelParams:
    """
    Constants c1..c11 of model (1) with their units; defaults are engineering estimates.

    The defaults are replaced by constants fitted to the plant (``fit_control_model``); they are
    stated here so the model is usable before a fit exists. Units follow from x1 in K, x2 in -,
    v1, v2, v4 in W, v3 in m/s and normalised inputs.
    """

    c1: float = 1.0 / 450e3   # [K/J] inverse heat capacity of coolant + engine mass (estimate: 450 kJ/K)
    c2: float = 9.0e-3        # [1/s] full-flow radiator conductance over heat capacity (estimate: 4 kW/K / 450 kJ/K)
    c3: float = 0.02          # [s/m] ram air at vehicle speed, in fan-speed equivalents per m/s (estimate)
    c4: float = 0.6           # [-] air-side heat-transfer resistance (estimate)
    c5: float = 0.15          # [-] coolant-side heat-transfer resistance (estimate)
    c6: float = 1.0e-4        # [K/W] charge-air heating of the radiator air (estimate: 1/(10 kg/s * 1005 J/kg/K))
    c7: float = 18.0          # [s] buffer charge/discharge loss coefficient (5 % at full generator power)
    c8: float = 10e3 / 3.6e6  # [1/s] generator maximum 10 kW over a 1 kWh buffer
    c9: float = 1.0 / 3.6e6   # [1/J] electrical load over buffer capacity (1 kWh)
    c10: float = 2.0e3 / 3.6e6  # [1/s] electric pump power at full speed (2 kW) over buffer capacity
    c11: float = 12e3 / 3.6e6   # [1/s] electric fan power at full speed (12 kW) over buffer capacity

    def __post_init__(self):
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if (isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value)
                    or value < 0):
                raise ControlModelParamsError(f'control model constant {field.name} must be a finite number >= 0, '
                                              f'got {value!r}')
        if self.c1 <= 0 or self.c2 <= 0 or self.c8 <= 0:
            raise ControlModelParamsError('control model constants c1, c2 and c8 must be > 0')

    def as_list(self) -> list[float]:
        return [getattr(self, f'c{i}') for i in range(1, 12)]

    @classmethod
    def from_mapping(cls, values: dict[str, Any], source: str = 'mapping',
                     require_all: bool = False) -> 'ControlModelParams':
        """Constants by name (c1..c11); missing ones keep their defaults unless ``require_all``."""
        known = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(values) - set(known), key=str)
        if unknown:
            raise ControlModelParamsError(f'{source}: unknown control model constant(s) '
                                          f'{", ".join(map(str, unknown))}; expected c1..c11')
        missing = [k for k in known if k not in values]
        if require_all and missing:
            raise ControlModelParamsError(f'{source}: missing control model constant(s) {", ".join(missing)}')
        converted = {}
        for k, v in values.items():
            # YAML 1.1 reads '2e-6' (no dot) as a string: numeric strings are accepted, as float() reads them
            try:
                if isinstance(v, bool) or not isinstance(v, (int, float, str)):
                    raise ValueError
                converted[k] = float(v)
            except ValueError:
                raise ControlModelParamsError(f'{source}: control model constant {k} must be a number, '
                                              f'got {v!r}') from None
        try:
            return cls(**converted)
        except ControlModelParamsError as exc:
            raise ControlModelParamsError(f'{source}: {exc}') from None

    @classmethod
    def from_yaml(cls, path: str | pathlib.Path) -> 'ControlModelParams':
        path = pathlib.Path(path)
        data = read_yaml(path, 'control model constants', ControlModelParamsError)
        if not isinstance(data, dict) or not isinstance(data.get('constants'), dict):
            raise ControlModelParamsError(f"{path}: expected a mapping with a 'constants' mapping of c1..c11")
        return cls.from_mapping(data['constants'], source=str(path), require_all=True)


def air_flow_equivalent(u2, v3, p: ControlModelParams):
    """u2 + c3 v3: fan plus ram air, in fan-speed equivalents."""
    return u2 + p.c3 * v3


def heat_transfer_factor(u1, u2, v3, p: ControlModelParams):
    """The rational specific heat-transfer function phi_s of the paper (0..1)."""
    a = air_flow_equivalent(u2, v3, p)
    return u1 * a / (p.c4 * u1 + u1 * a + p.c5 * a)


def f1(x1, u1, u2, v1, v2, v3, p: ControlModelParams):
    """Coolant temperature rate [K/s] (paper eq. for x1)."""
    a = air_flow_equivalent(u2, v3, p)
    return -p.c2 * (x1 - p.c6 * v2 / a) * heat_transfer_factor(u1, u2, v3, p) + p.c1 * v1


def psi_c(u1, u2, p: ControlModelParams):
    """Pump and fan electrical power in buffer units [1/s]: c10 u1^3 + c11 u2^3."""
    return p.c10 * u1 ** 3 + p.c11 * u2 ** 3


def net_buffer_power(u1, u2, u3, v4, p: ControlModelParams):
    """psi_n: generated minus consumed power, in buffer units [1/s]."""
    return p.c8 * u3 - p.c9 * v4 - psi_c(u1, u2, p)


def f2(u1, u2, u3, v4, p: ControlModelParams):
    """State-of-charge rate [1/s] (paper eq. for x2)."""
    psi = net_buffer_power(u1, u2, u3, v4, p)
    return psi - p.c7 * psi ** 2


def rhs(x, u, v, p: ControlModelParams):
    """Right-hand side of model (1) as a pair (f1, f2); x, u, v are indexable in the orders above."""
    return (f1(x[0], u[0], u[1], v[V1], v[V2], v[V3], p), f2(u[0], u[1], u[2], v[V4], p))


# -- The fan on its viscous clutch (a fan that is not commanded: the 24 V variants) ---------------------------------

@dataclasses.dataclass(frozen=True)
class ClutchFan:
    """
    The fan on its viscous clutch as model (1) and the cost see it: the plant's law, smoothed.

    The truck's clutch and fan (aux_truck config/auxiliaries_new.yaml, cooling_fan; the plant reads the
    same entries) at the electric plant's fan normalisation (u2 = 1 at the top speed of its 12 kW fan
    motor). The engagement follows the coolant temperature, linear from engage_start to engage_full in
    the plant and smoothed here with a softplus of width smoothing_k; the fan turns at the engine
    speed times drive_ratio times the clutch's speed ratio, at most at its top speed; the engine gives
    the fan's shaft power over the speed ratio (the slip's loss). The clutch's 15 s lag is left out.
    Sources and the deviation from the plant's law: doc/controller.md, section 14 and doc/sources.md.
    """

    engage_start_degc: float = 88.0         # [degC] cooling_fan.clutch.engage_start_temp_degc (estimate there)
    engage_full_degc: float = 95.0          # [degC] cooling_fan.clutch.engage_full_temp_degc (top of the normal band)
    disengaged_speed_ratio: float = 0.2     # [-] cooling_fan.clutch.disengaged_speed_ratio (e-visco estimate)
    engaged_speed_ratio: float = 0.95       # [-] cooling_fan.clutch.engaged_speed_ratio (5 % slip, estimate)
    drive_ratio: float = 1.0                # [-] cooling_fan.machine.drive_ratio (crankshaft-mounted fan, VECTO)
    # [rad/s] the fan's speed at u2 = 1: 209.44 rad/s (2000 rpm) x (12 kW / 41 kW)^(1/3) = 1328 rpm, where the
    # 41 kW fan (cooling_fan.machine at 209.44 rad/s) takes the plant's 12 kW fan motor power (affinity laws)
    max_speed_rad_per_s: float = 209.440 * (12.0e3 / 41.0e3) ** (1.0 / 3.0)
    max_shaft_power_w: float = 12.0e3       # [W] its shaft power at u2 = 1 (plant electric_drive.fan_motor_power_w)
    smoothing_k: float = 0.5                # [K] softplus width of the engagement ramp's corners (engagement off by
    #                                         at most 0.5 ln 2 / 7 = 0.05 at 88 and 95 degC)
    speed_smoothing: float = 0.02           # [-] smoothing of min(speed, top speed) (off by at most 0.01 at the top)

    def __post_init__(self):
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ControlModelParamsError(f'clutch fan {field.name} must be a finite number, got {value!r}')
        if not 0.0 < self.disengaged_speed_ratio < self.engaged_speed_ratio <= 1.0:
            raise ControlModelParamsError('clutch fan: need 0 < disengaged_speed_ratio < engaged_speed_ratio <= 1')
        if not self.engage_full_degc > self.engage_start_degc:
            raise ControlModelParamsError('clutch fan: engage_full_degc must exceed engage_start_degc')
        for name in ('drive_ratio', 'max_speed_rad_per_s', 'max_shaft_power_w', 'smoothing_k', 'speed_smoothing'):
            if getattr(self, name) <= 0:
                raise ControlModelParamsError(f'clutch fan {name} must be > 0, got {getattr(self, name)!r}')


def _softplus(z, width):
    """The softplus width ln(1 + exp(z / width)), overflow-free; floats, arrays and CasADi alike."""
    if _symbolic(z):
        import casadi as ca
        return ca.fmax(z, 0.0) + width * ca.log1p(ca.exp(-ca.fabs(z) / width))
    import numpy as np
    z = np.asarray(z, dtype=float)
    return np.maximum(z, 0.0) + width * np.log1p(np.exp(-np.abs(z) / width))


def _symbolic(*values) -> bool:
    return any(type(v).__module__.startswith('casadi') for v in values)


def _sqrt(z):
    if _symbolic(z):
        import casadi as ca
        return ca.sqrt(z)
    import numpy as np
    return np.sqrt(z)


def clutch_engagement(coolant_degc, cf: ClutchFan):
    """The clutch's engagement 0..1 at a coolant temperature: the plant's linear ramp with softplus corners."""
    span = cf.engage_full_degc - cf.engage_start_degc
    return (_softplus(coolant_degc - cf.engage_start_degc, cf.smoothing_k)
            - _softplus(coolant_degc - cf.engage_full_degc, cf.smoothing_k)) / span


def clutch_speed_ratio(coolant_degc, cf: ClutchFan):
    """Fan speed over clutch input speed [-] at a coolant temperature."""
    e = clutch_engagement(coolant_degc, cf)
    return cf.disengaged_speed_ratio + (cf.engaged_speed_ratio - cf.disengaged_speed_ratio) * e


def clutch_fan_speed(x1, ambient_degc, engine_speed_rad_per_s, cf: ClutchFan):
    """
    The clutch fan's normalised speed u2 [-] at x1 (coolant minus ambient [K]) and an engine speed [rad/s].
    min(engine speed x drive ratio x speed ratio / top speed, 1), the min smoothed.
    """
    a = engine_speed_rad_per_s * cf.drive_ratio * clutch_speed_ratio(x1 + ambient_degc, cf) / cf.max_speed_rad_per_s
    return 0.5 * (a + 1.0 - _sqrt((a - 1.0) ** 2 + cf.speed_smoothing ** 2))


def clutch_fan_engine_power_w(x1, ambient_degc, engine_speed_rad_per_s, cf: ClutchFan):
    """Engine power [W] the clutch fan takes: its shaft power (cubic in speed) over the clutch's speed ratio."""
    u2 = clutch_fan_speed(x1, ambient_degc, engine_speed_rad_per_s, cf)
    return cf.max_shaft_power_w * u2 ** 3 / clutch_speed_ratio(x1 + ambient_degc, cf)


def rhs_clutch_fan(x, u, v, c, p: ControlModelParams, cf: ClutchFan):
    """
    Model (1) with the fan on its clutch: u2 replaced by the clutch fan's speed at x1.
    c = (ambient temperature [degC], engine speed [rad/s]); the fan takes no power from the bus (c11 = 0).
    """
    u2 = clutch_fan_speed(x[0], c[0], c[1], cf)
    return (f1(x[0], u[0], u2, v[V1], v[V2], v[V3], p), f2(u[0], 0.0, u[2], v[V4], p))


# -- The engine's cold-running friction (the cost's term for coolant below the warm engine) ------------------------

@dataclasses.dataclass(frozen=True)
class ColdRunning:
    """
    The engine's extra friction below its warm temperature as the cost (2) sees it: the truck's law, smoothed.

    The law is aux_common.cold_friction's (the one aux_truck.cold_running books in the run summaries): extra power
    rubbing_share |M_drag(w)| w ((nu(T_oil) / nu(T_ref,oil))^n - 1) below the reference, nothing above it. Here the
    min(T, T_ref) is smoothed, T_ref - softplus(T_ref - T) of width smoothing_k, so the NLP has second derivatives
    at the reference: the smoothed temperature is at most smoothing_k ln 2 below the true one (at T_ref), and the
    term is never negative. M_drag is the generic 40 t truck's motoring torque (VECTO 40t_Long_Haul_Truck.vfld,
    Mdrag; the truck's plant reads the same file: aux_bringup's test_cold_running_one_truck holds them equal).
    Deviation and measurements: doc/controller.md, section 18.
    """

    law: ColdFriction = dataclasses.field(default_factory=ColdFriction)
    smoothing_k: float = 0.5     # [K] softplus width of min(T, T_ref): T_ref - 0.35 K at T_ref, < 0.01 K 2 K off it
    drag_speed_rpm: tuple = (560.0, 600.0, 800.0, 1000.0, 1200.0, 1400.0, 1600.0, 1800.0, 2000.0, 2100.0)
    drag_torque_nm: tuple = (-149.0, -148.0, -149.0, -160.0, -179.0, -203.0, -235.0, -264.0, -301.0, -320.0)

    def __post_init__(self):
        if isinstance(self.smoothing_k, bool) or not isinstance(self.smoothing_k, (int, float)) or not (
                math.isfinite(self.smoothing_k) and 0.0 < self.smoothing_k <= 5.0):
            raise ControlModelParamsError(f'cold running smoothing_k must be in (0, 5] K, got {self.smoothing_k!r}')
        speeds, torques = tuple(map(float, self.drag_speed_rpm)), tuple(map(float, self.drag_torque_nm))
        if (len(speeds) < 2 or len(speeds) != len(torques) or not all(map(math.isfinite, speeds + torques))
                or any(b <= a for a, b in zip(speeds, speeds[1:])) or any(t > 0 for t in torques)):
            raise ControlModelParamsError('cold running: the drag curve needs >= 2 increasing speeds [rpm] and as '
                                          'many finite torques <= 0 N m')


def warm_rubbing_power_w(engine_speed_rad_per_s, cr: ColdRunning):
    """[W] the warm engine's rubbing friction at an engine speed: rubbing_share |M_drag(w)| w (NumPy)."""
    import numpy as np
    speed = np.maximum(np.asarray(engine_speed_rad_per_s, dtype=float), 0.0)
    drag = np.interp(speed / RPM, cr.drag_speed_rpm, cr.drag_torque_nm)
    return cr.law.rubbing_share * np.abs(np.minimum(drag, 0.0)) * speed


def cold_friction_power_w(x1, ambient_degc, warm_rubbing_w, cr: ColdRunning):
    """
    [W] the engine's extra friction at x1 (coolant minus ambient [K]).

    The warm rubbing power times (the rubbing ratio at the smoothed min(T, T_ref), less 1). Floats, NumPy arrays
    and CasADi symbols alike.
    """
    ref = cr.law.reference_degc
    temp = ref - _softplus(ref - (x1 + ambient_degc), cr.smoothing_k)
    return warm_rubbing_w * (cr.law.rubbing_ratio(temp) - 1.0)
