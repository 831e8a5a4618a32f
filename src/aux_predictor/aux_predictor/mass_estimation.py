"""
Online estimate of the gross vehicle mass from measured speed and drive force (doc/predictor.md, section 9).

The longitudinal balance the vehicle simulation integrates (aux_truck.simulation, paper driver), for
one step k of length dt_k from speed v_k to v_k+1 at the mean speed v_mean = (v_k + v_k+1) / 2:

    P_k / v_mean = m_eff (v_k+1 - v_k) / dt_k + m g (sin(theta_k) + c_r cos(theta_k)) + 0.5 rho CdA(v_k) v_k^2,
    m_eff = m + J_wheels / r^2,  theta_k = atan(grade_k)

Summed over a window of consecutive steps (duration T) the acceleration drops out into the speed
change, so no differentiated (noisy) acceleration is needed:

    y = [sum P_k / v_mean dt_k - (J_wheels / r^2) dv - sum 0.5 rho CdA v_k^2 dt_k] / T
    phi = [dv + sum g (sin(theta_k) + c_r cos(theta_k)) dt_k] / T,      y = m phi

and each window is one sample of the textbook scalar recursive least squares with a forgetting
factor. c_r, CdA, rho, J_wheels and r are the vehicle's own (aux_truck.vehicle.VehicleParams).

Only informative steps enter a window: moving, a gear engaged, fuel injected, traction positive, no
retarder; a window is used when it spans window_s of such steps and its excitation |phi - g c_r|
(acceleration plus grade) is above a floor. Pure Python (no rclpy).
"""
from __future__ import annotations

import dataclasses
import math

from aux_common.units import G_MPS2   # the simulation's gravity


@dataclasses.dataclass(frozen=True)
class MassConfig:
    """Settings of the online mass estimate (reasoning and figures in doc/predictor.md, section 9)."""

    forgetting: float = 0.999           # [-] per used window: a memory of about 1000 windows (estimate)
    window_s: float = 10.0              # [s] of consecutive informative steps per sample (estimate)
    min_speed_mps: float = 5.0          # [m/s] below this the aero and driveline terms dominate (estimate)
    min_drive_power_w: float = 20e3     # [W] traction clearly positive (no brake hidden in it; estimate)
    max_retarder_power_w: float = 1.0   # [W] a working retarder's force is not in the drive power
    min_excitation_mps2: float = 0.05   # [m/s^2] |dv / T + g mean sin(theta)|: 0.5 % grade or 0.05 m/s^2
    min_mass_kg: float = 7100.0         # [kg] the tractor's curb mass (VECTO generic truck .vveh CurbWeight)
    max_mass_kg: float = 80000.0        # [kg] twice the EU's 40 t, above the longest Nordic combinations
    max_step_s: float = 5.0             # [s] a longer gap between states ends the window
    trust_samples: int = 5              # [-] used windows before the estimate is trusted
    trust_relative_std: float = 0.02    # [-] trusted once its standard deviation is below this share
    initial_p: float = 1e4              # [s^4/m^2] RLS start (1 / sum phi^2): the prior weighs 1e-4 of a window

    def __post_init__(self):
        if not (0.0 < self.forgetting <= 1.0):
            raise ValueError(f'MassConfig.forgetting must be in (0, 1], got {self.forgetting}')
        for name in ('window_s', 'min_speed_mps', 'min_drive_power_w', 'max_retarder_power_w', 'min_excitation_mps2',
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
    """The estimate: mass, its standard deviation, windows and vehicle states used, whether it is trusted."""

    mass_kg: float
    std_kg: float
    n_samples: int       # windows used
    trusted: bool
    n_states: int = 0    # vehicle states whose step went into a used window

    @property
    def mass_for_forecast_kg(self) -> float | None:
        """[kg] the mass a forecast is to simulate with: the estimate once trusted, else None (the assumed)."""
        return self.mass_kg if self.trusted else None


# (name, low, high) physical ranges of the inputs; outside them a state is refused as bad input.
_RANGES = (('speed_mps', -0.5, 70.0), ('grade', -0.5, 0.5), ('drive_power_w', -5e6, 5e6),
           ('retarder_power_w', -1.0, 5e6))


@dataclasses.dataclass
class _Window:
    v_start: float = math.nan
    duration_s: float = 0.0
    force_dt: float = 0.0      # sum (P / v_mean - aero) dt [N s]
    grade_dt: float = 0.0      # sum g (sin + c_r cos) dt [m/s]
    sin_dt: float = 0.0        # sum g sin dt [m/s]
    steps: int = 0


class MassEstimator:
    """
    Scalar recursive least squares of y = m phi over windows of steps (module doc), with forgetting.

    ``update(...)`` takes each vehicle state in stamp order and returns '' when its step is informative,
    else why not (a bad input is named with its value and changes nothing; an uninformative state ends
    the window). ``estimate()`` gives the mass (the prior until a window is used), its standard
    deviation (residual variance times the RLS gain P) and the windows and states used.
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
        self.n_states = 0
        self._prev = None          # (stamp_s, speed, grade, power) of the last informative state
        self._window = _Window()

    def _informative(self, v, gear, power, fuel_injected, retarder_power_w) -> str:
        cfg = self.config
        if v < cfg.min_speed_mps:
            return f'not used: speed {v:.1f} m/s below {cfg.min_speed_mps:g}'
        if int(gear) <= 0:
            return 'not used: no gear engaged'
        if not fuel_injected:
            return 'not used: no fuel injected (motoring or braking)'
        if power < cfg.min_drive_power_w:
            return f'not used: drive power {power / 1e3:.1f} kW below {cfg.min_drive_power_w / 1e3:g}'
        if retarder_power_w > cfg.max_retarder_power_w:
            return 'not used: retarder working'
        return ''

    def update(self, stamp_s: float, speed_mps: float, grade: float, gear: int, drive_power_w: float,
               fuel_injected: bool = True, retarder_power_w: float = 0.0) -> str:
        """One vehicle state; '' when its step goes into the window, else the reason it does not."""
        values = {'stamp_s': stamp_s, 'speed_mps': speed_mps, 'grade': grade, 'gear': gear,
                  'drive_power_w': drive_power_w, 'retarder_power_w': retarder_power_w}
        for name, value in values.items():
            try:
                ok = math.isfinite(float(value))
            except (TypeError, ValueError):
                ok = False
            if not ok:
                return self._refuse(f'mass sample refused: {name} is not a finite number ({value!r})')
        for name, low, high in _RANGES:
            if not low <= float(values[name]) <= high:
                return self._refuse(f'mass sample refused: {name} {values[name]} outside [{low:g}, {high:g}]')
        stamp_s, v, grade, power = float(stamp_s), float(speed_mps), float(grade), float(drive_power_w)
        # the previous informative state's step ends here, at this speed
        if self._prev is not None:
            t0, v0, grade0, p0 = self._prev
            dt = stamp_s - t0
            if 0.0 < dt <= self.config.max_step_s and v > 0.0:
                self._add_step(dt, v0, v, grade0, p0)
            else:
                self._window = _Window()
        reason = self._informative(v, gear, power, bool(fuel_injected), float(retarder_power_w))
        if reason:
            self._prev, self._window = None, _Window()
            return reason
        if self._window.steps == 0:
            self._window.v_start = v
        self._prev = (stamp_s, v, grade, power)
        return ''

    def update_from_trace(self, trace, k_from: int, k_to: int) -> None:
        """
        The samples k_from..k_to-1 of a VehicleTrace as vehicle states, in order.

        The fields VehicleState carries (stamp time_s, speed, grade, gear, drive power, fuel_injected,
        retarder power), as the predictor node passes them.
        """
        for k in range(k_from, k_to):
            self.update(trace.time_s[k], trace.speed_mps[k], trace.grade[k], int(trace.gear[k]),
                        trace.drive_power_w[k], bool(trace.fuel_injected[k]), trace.retarder_power_w[k])

    def _refuse(self, message: str) -> str:
        self._prev, self._window = None, _Window()     # the open window is dropped, not patched over
        return message

    def _add_step(self, dt, v0, v1, grade0, p0) -> None:
        w = self._window
        angle = math.atan(grade0)
        aero = self.half_rho * float(self._cda(v0)) * v0 * v0
        w.force_dt += (p0 / (0.5 * (v0 + v1)) - aero) * dt
        w.grade_dt += G_MPS2 * (math.sin(angle) + self.crr * math.cos(angle)) * dt
        w.sin_dt += G_MPS2 * math.sin(angle) * dt
        w.duration_s += dt
        w.steps += 1
        if w.duration_s < self.config.window_s - 1e-9:
            return
        dv = v1 - w.v_start
        self._window = _Window(v_start=v1)
        if abs(dv + w.sin_dt) / w.duration_s < self.config.min_excitation_mps2:
            return
        self._rls((w.force_dt - self.inertia_kg * dv) / w.duration_s, (dv + w.grade_dt) / w.duration_s)
        self.n_states += w.steps

    def _rls(self, y: float, phi: float) -> None:
        """Textbook scalar RLS step with forgetting, projected onto [min_mass_kg, max_mass_kg]."""
        cfg = self.config
        lam = cfg.forgetting
        e = y - phi * self.mass_kg
        gain = self._p * phi / (lam + phi * self._p * phi)
        self.mass_kg = min(max(self.mass_kg + gain * e, cfg.min_mass_kg), cfg.max_mass_kg)
        self._p = (self._p - gain * phi * self._p) / lam
        e_post = y - phi * self.mass_kg
        self._sum_w = lam * self._sum_w + 1.0
        self._sum_e2 = lam * self._sum_e2 + e_post * e_post
        self.n_samples += 1

    def estimate(self) -> MassEstimate:
        cfg = self.config
        if self.n_samples < 2:
            std = math.inf
        else:
            # residual variance [N^2] (one degree of freedom taken by the fit) times P
            var_e = self._sum_e2 / max(self._sum_w - 1.0, 1e-9)
            std = math.sqrt(max(var_e, 0.0) * self._p)
        trusted = self.n_samples >= cfg.trust_samples and std <= cfg.trust_relative_std * self.mass_kg
        return MassEstimate(float(self.mass_kg), float(std), int(self.n_samples), bool(trusted), int(self.n_states))
