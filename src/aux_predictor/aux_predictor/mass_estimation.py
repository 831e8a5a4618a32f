"""
Online estimate of the gross vehicle mass from measured speed and drive force (doc/predictor.md, section 9).

The longitudinal balance the vehicle simulation integrates (aux_truck.simulation, paper driver):

    P_wheel / v_mean = m_eff a + m g (sin(theta) + c_r cos(theta)) + 0.5 rho CdA(v) v^2,
    m_eff = m + J_wheels / r^2,  theta = atan(grade)

is linear in the mass m. With y = P_wheel / v_mean - (J_wheels / r^2) a - 0.5 rho CdA(v) v^2 and
phi = a + g (sin(theta) + c_r cos(theta)) it reads y = m phi, and the mass follows from the textbook
scalar recursive least squares with a forgetting factor. c_r, CdA, rho, J_wheels and r are the
vehicle's own (aux_truck.vehicle.VehicleParams); v_mean is the speed over the step the reported
acceleration is the mean of (the simulation's convention: v + a dt / 2, dt the sample spacing).

Only informative samples are used: moving, a gear engaged, fuel injected, traction positive, no
retarder, and an excitation |a + g sin(theta)| above a floor. Pure Python (no rclpy).
"""
from __future__ import annotations

import dataclasses
import math

from aux_common.units import G_MPS2   # the simulation's gravity


@dataclasses.dataclass(frozen=True)
class MassConfig:
    """Settings of the online mass estimate (reasoning and figures in doc/predictor.md, section 9)."""

    forgetting: float = 0.9995          # [-] per used sample: a memory of about 2000 samples (estimate)
    min_speed_mps: float = 5.0          # [m/s] below this the aero and driveline terms dominate (estimate)
    min_drive_power_w: float = 20e3     # [W] traction clearly positive (no brake hidden in it; estimate)
    max_retarder_power_w: float = 1.0   # [W] a working retarder's force is not in the drive power
    min_excitation_mps2: float = 0.05   # [-] |a + g sin(theta)|: 0.5 % grade or 0.05 m/s^2 (estimate)
    min_mass_kg: float = 7100.0         # [kg] the tractor's curb mass (VECTO generic truck .vveh CurbWeight)
    max_mass_kg: float = 80000.0        # [kg] 74 t, Sweden's longest combinations (doc/sources.md), + margin
    max_step_s: float = 5.0             # [s] a gap longer than this: the step's mean speed is not known
    trust_samples: int = 30             # [-] used samples before the estimate is trusted
    trust_relative_std: float = 0.02    # [-] trusted once its standard deviation is below this share
    initial_p: float = 1e4              # [kg^2/N^2 scale] RLS start: the prior counts as 1e-4 s^4/m^2 of samples

    def __post_init__(self):
        if not (0.0 < self.forgetting <= 1.0):
            raise ValueError(f'MassConfig.forgetting must be in (0, 1], got {self.forgetting}')
        for name in ('min_speed_mps', 'min_drive_power_w', 'max_retarder_power_w', 'min_excitation_mps2',
                     'min_mass_kg', 'max_mass_kg', 'max_step_s', 'trust_relative_std', 'initial_p'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'MassConfig.{name} must be finite and > 0, got {value}')
        if self.min_mass_kg >= self.max_mass_kg:
            raise ValueError(f'MassConfig.min_mass_kg {self.min_mass_kg} must be below max_mass_kg {self.max_mass_kg}')
        if self.trust_samples < 1:
            raise ValueError(f'MassConfig.trust_samples must be >= 1, got {self.trust_samples}')


@dataclasses.dataclass(frozen=True)
class MassEstimate:
    """The estimate: mass, its standard deviation, samples used, whether it is trusted."""

    mass_kg: float
    std_kg: float
    n_samples: int
    trusted: bool


# (name, low, high) physical ranges of the inputs; outside them a sample is refused as bad input.
_RANGES = (('speed_mps', -0.5, 70.0), ('acceleration_mps2', -15.0, 15.0), ('grade', -0.5, 0.5),
           ('drive_power_w', -5e6, 5e6), ('retarder_power_w', -1.0, 5e6))


class MassEstimator:
    """
    Scalar recursive least squares of y = m phi (module doc) with forgetting.

    ``update(...)`` returns '' when the sample was used, else why not (a bad input is named with its
    value; a sample that is merely uninformative says which rule left it out). ``estimate()`` gives
    the mass (the prior until a sample is used), its standard deviation (residual variance times the
    RLS gain P) and the number of samples used.
    """

    def __init__(self, vehicle, prior_mass_kg: float | None = None, config: MassConfig | None = None):
        self.config = config or MassConfig()
        self.crr = float(vehicle.rolling_resistance)
        self.half_rho = 0.5 * float(vehicle.air_density_kg_per_m3)
        self._cda = vehicle.cda_at
        self.inertia_kg = float(vehicle.wheel_inertia_kg_m2) / float(vehicle.wheel_radius_m) ** 2
        prior = float(vehicle.mass_kg if prior_mass_kg is None else prior_mass_kg)
        cfg = self.config
        self.prior_mass_kg = min(max(prior, cfg.min_mass_kg), cfg.max_mass_kg)
        self.reset()

    def reset(self) -> None:
        self.mass_kg = self.prior_mass_kg
        self._p = self.config.initial_p
        self._sum_w = 0.0          # forgetting-weighted count and squared residuals
        self._sum_e2 = 0.0
        self.n_samples = 0
        self._last_stamp_s = math.nan

    def regressors(self, speed_mps: float, acceleration_mps2: float, grade: float, drive_power_w: float,
                   dt_s: float = 0.0) -> tuple[float, float]:
        """(y [N], phi [m/s^2]) of one sample, dt_s the step its acceleration spans (0: at the instant)."""
        v, a = speed_mps, acceleration_mps2
        v_mean = v + 0.5 * a * dt_s
        angle = math.atan(grade)
        aero = self.half_rho * float(self._cda(v)) * v * v
        y = drive_power_w / v_mean - self.inertia_kg * a - aero
        phi = a + G_MPS2 * (math.sin(angle) + self.crr * math.cos(angle))
        return y, phi

    def update(self, stamp_s: float, speed_mps: float, acceleration_mps2: float, grade: float, gear: int,
               drive_power_w: float, fuel_injected: bool = True, retarder_power_w: float = 0.0) -> str:
        """One vehicle state; '' when used for the estimate, else the reason it was not."""
        values = {'stamp_s': stamp_s, 'speed_mps': speed_mps, 'acceleration_mps2': acceleration_mps2,
                  'grade': grade, 'gear': gear, 'drive_power_w': drive_power_w, 'retarder_power_w': retarder_power_w}
        for name, value in values.items():
            try:
                ok = math.isfinite(float(value))
            except (TypeError, ValueError):
                ok = False
            if not ok:
                return f'mass sample refused: {name} is not a finite number ({value!r})'
        for name, low, high in _RANGES:
            if not low <= float(values[name]) <= high:
                return f'mass sample refused: {name} {values[name]} outside [{low:g}, {high:g}]'
        stamp_s = float(stamp_s)
        dt = stamp_s - self._last_stamp_s
        self._last_stamp_s = stamp_s
        cfg = self.config
        v, a, grade, p = float(speed_mps), float(acceleration_mps2), float(grade), float(drive_power_w)
        if v < cfg.min_speed_mps:
            return f'not used: speed {v:.1f} m/s below {cfg.min_speed_mps:g}'
        if int(gear) <= 0:
            return 'not used: no gear engaged'
        if not fuel_injected:
            return 'not used: no fuel injected (motoring or braking)'
        if p < cfg.min_drive_power_w:
            return f'not used: drive power {p / 1e3:.1f} kW below {cfg.min_drive_power_w / 1e3:g}'
        if float(retarder_power_w) > cfg.max_retarder_power_w:
            return 'not used: retarder working'
        if abs(a + G_MPS2 * math.sin(math.atan(grade))) < cfg.min_excitation_mps2:
            return 'not used: no excitation (steady on the flat)'
        dt = dt if 0.0 < dt <= cfg.max_step_s else 0.0
        y, phi = self.regressors(v, a, grade, p, dt)
        # Textbook RLS (scalar): gain, update, covariance with forgetting.
        lam = cfg.forgetting
        e = y - phi * self.mass_kg
        gain = self._p * phi / (lam + phi * self._p * phi)
        self.mass_kg = min(max(self.mass_kg + gain * e, cfg.min_mass_kg), cfg.max_mass_kg)
        self._p = (self._p - gain * phi * self._p) / lam
        e_post = y - phi * self.mass_kg
        self._sum_w = lam * self._sum_w + 1.0
        self._sum_e2 = lam * self._sum_e2 + e_post * e_post
        self.n_samples += 1
        return ''

    def estimate(self) -> MassEstimate:
        cfg = self.config
        if self.n_samples < 2:
            std = math.inf
        else:
            # residual variance [N^2] (one degree of freedom taken by the fit) times P [kg^2/N^2]
            var_e = self._sum_e2 / max(self._sum_w - 1.0, 1e-9)
            std = math.sqrt(max(var_e, 0.0) * self._p)
        trusted = self.n_samples >= cfg.trust_samples and std <= cfg.trust_relative_std * self.mass_kg
        return MassEstimate(float(self.mass_kg), float(std), int(self.n_samples), bool(trusted))
