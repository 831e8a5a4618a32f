"""
Electrical system of the plant: generator, energy buffer and the bus between them.

* ``Generator``: output up to its continuous rating at the engine speed (``generator.rated_power_w``
  over ``generator.rated_speed_rpm``, capped at the maximum), commanded as u3 = output / maximum; the
  engine pays output / efficiency, the efficiency from a map over engine speed and output fraction.
* ``EnergyBuffer``: dE/dt = P - k P^2 within [soc_min, soc_max] (P positive = charging): the paper's
  x2' = psi - c7 psi^2 with psi = P / capacity and c7 = k capacity; the terminal power within
  [-discharge_power_max_w, charge_power_max_w] (the cells' C-rate limits).
* ``ElectricalSystem``: the bus (generator = buffer + other loads + electric pump and fan), the
  generator re-dispatched at the buffer's limits, and the voltage regulator of the reference
  behaviour (no command).

The powers are constant over a step, so the buffer update is exact. The model: doc/plant.md.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.interpolate import RectBivariateSpline

from aux_common.units import RPM
from aux_plant.plant_params import PlantParams

REGULATOR_BAND = 0.02  # [-] soc below target over which the regulator ramps its charging power


@dataclasses.dataclass(frozen=True)
class BusStep:
    """Result of one electrical step; powers constant over the step."""

    soc: float                    # [-] state of charge at the end of the step
    generator_power_w: float      # [W] electrical output of the generator
    generator_input_power_w: float  # [W] mechanical power taken from the engine
    buffer_power_w: float         # [W] terminal power into the buffer (positive = charging)
    buffer_loss_w: float          # [W] k P^2 lost in the buffer
    unserved_power_w: float       # [W] load that neither generator nor buffer could serve
    generator_overridden: bool    # the bus re-dispatched the generator at a buffer limit


class Generator:
    """Generator with a maximum power and an efficiency map over engine speed and output fraction."""

    def __init__(self, params: PlantParams):
        v = params.values
        self.max_power_w = v['generator.max_power_w']
        self.min_engine_speed_rad_per_s = v['generator.min_engine_speed_rpm'] * RPM
        self._rated_speeds_rad_per_s = np.asarray(v['generator.rated_speed_rpm']) * RPM
        self._rated_power_w = np.minimum(np.asarray(v['generator.rated_power_w']), self.max_power_w)
        self._speeds_rpm = np.asarray(v['generator.efficiency_speed_rpm'])
        self._fractions = np.asarray(v['generator.efficiency_power_fraction'])
        self._speed_lo_rpm, self._speed_hi_rpm = float(self._speeds_rpm[0]), float(self._speeds_rpm[-1])
        self._fraction_lo, self._fraction_hi = float(self._fractions[0]), float(self._fractions[-1])
        self._map = RectBivariateSpline(self._speeds_rpm, self._fractions,
                                        np.asarray(v['generator.efficiency'], dtype=float), kx=1, ky=1, s=0)

    def available_power_w(self, engine_speed_rad_per_s):
        """[W] the continuous rating at an engine speed [rad/s] (0 below the minimum speed)."""
        n = np.asarray(engine_speed_rad_per_s, dtype=float)
        rated = np.interp(n, self._rated_speeds_rad_per_s, self._rated_power_w)
        return np.where(n >= self.min_engine_speed_rad_per_s, rated, 0.0)

    def efficiency(self, power_w, engine_speed_rad_per_s):
        """Efficiency [-] at electrical output power_w and engine speed (clamped to the map's grid)."""
        rpm = np.clip(np.asarray(engine_speed_rad_per_s, dtype=float) / RPM, self._speeds_rpm[0], self._speeds_rpm[-1])
        frac = np.clip(np.asarray(power_w, dtype=float) / self.max_power_w, self._fractions[0], self._fractions[-1])
        rpm, frac = np.broadcast_arrays(rpm, frac)
        return self._map.ev(rpm, frac)

    def input_power_w(self, power_w, engine_speed_rad_per_s):
        """Mechanical power [W] taken from the engine for an electrical output."""
        p = np.asarray(power_w, dtype=float)
        return np.where(p > 0.0, p / self.efficiency(p, engine_speed_rad_per_s), 0.0)

    # One operating point as floats: the same operations as the array methods above, without their
    # array set-up (a plant step calls them once each).
    def available_power_scalar_w(self, engine_speed_rad_per_s: float) -> float:
        """available_power_w of one engine speed [rad/s]."""
        if not engine_speed_rad_per_s >= self.min_engine_speed_rad_per_s:
            return 0.0
        return float(np.interp(engine_speed_rad_per_s, self._rated_speeds_rad_per_s, self._rated_power_w))

    def input_power_scalar_w(self, power_w: float, engine_speed_rad_per_s: float) -> float:
        """input_power_w of one operating point."""
        if not power_w > 0.0:
            return 0.0
        rpm = min(max(engine_speed_rad_per_s / RPM, self._speed_lo_rpm), self._speed_hi_rpm)
        frac = min(max(power_w / self.max_power_w, self._fraction_lo), self._fraction_hi)
        return float(power_w / self._map.ev(rpm, frac))


class EnergyBuffer:
    """Battery or supercapacitor with dE/dt = P - k P^2 within soc limits."""

    def __init__(self, params: PlantParams):
        v = params.values
        self.capacity_j = v['buffer.capacity_j']
        self.soc_min = v['buffer.soc_min']
        self.soc_max = v['buffer.soc_max']
        self.k_per_w = v['buffer.loss_coefficient_per_w']
        self.charge_power_max_w = v['buffer.charge_power_max_w']
        self.discharge_power_max_w = v['buffer.discharge_power_max_w']

    def stored_rate_w(self, terminal_power_w):
        """dE/dt [W] for a terminal power (positive = charging)."""
        p = np.asarray(terminal_power_w, dtype=float)
        return p - self.k_per_w * p ** 2

    def terminal_power_for_rate_w(self, rate_w: float) -> float:
        """Terminal power P with P - k P^2 = rate (the root of smaller magnitude)."""
        if self.k_per_w == 0.0:
            return rate_w
        disc = 1.0 - 4.0 * self.k_per_w * rate_w
        if disc <= 0.0:  # more than the loss model can store: the apex of the parabola
            return 1.0 / (2.0 * self.k_per_w)
        return 2.0 * rate_w / (1.0 + math.sqrt(disc))

    def power_limits_w(self, soc: float, dt_s: float) -> tuple[float, float]:
        """
        (most negative, most positive) terminal power over dt_s.
        Keeps soc within its limits and the power within the discharge and charge limits.
        """
        room_up = max(self.soc_max - soc, 0.0) * self.capacity_j / dt_s
        room_down = max(soc - self.soc_min, 0.0) * self.capacity_j / dt_s
        return (max(self.terminal_power_for_rate_w(-room_down), -self.discharge_power_max_w),
                min(self.terminal_power_for_rate_w(room_up), self.charge_power_max_w))


class ElectricalSystem:
    """Generator + buffer + bus of one parameter set; ``step`` advances one constant-power step."""

    def __init__(self, params: PlantParams):
        self.params = params
        self.generator = Generator(params)
        self.buffer = EnergyBuffer(params)
        self.soc_target = params['regulator.soc_target']
        self.charge_power_w = params['regulator.charge_power_w']

    def regulator_power_w(self, soc: float, load_w: float) -> float:
        """Reference voltage regulator: serve the loads, charge towards the target."""
        ramp = min(max((self.soc_target - soc) / REGULATOR_BAND, 0.0), 1.0)
        return load_w + self.charge_power_w * ramp

    def step(self, soc: float, dt_s: float, load_w: float, engine_speed_rad_per_s: float,
             generator_command: float | None, with_efficiency: bool = True) -> BusStep:
        """One step: load_w is everything on the bus (v4 + electric pump and fan) [W]."""
        engine_speed_rad_per_s = float(engine_speed_rad_per_s)
        available = self.generator.available_power_scalar_w(engine_speed_rad_per_s)
        if generator_command is None:
            requested = self.regulator_power_w(soc, load_w)
        else:
            requested = generator_command * self.generator.max_power_w
        gen = min(max(requested, 0.0), available)
        p_min, p_max = self.buffer.power_limits_w(soc, dt_s)
        terminal = gen - load_w
        overridden = False
        unserved = 0.0
        if terminal > p_max:
            gen = max(load_w + p_max, 0.0)
            terminal = gen - load_w
            overridden = True
        elif terminal < p_min:
            gen = min(load_w + p_min, available)
            terminal = gen - load_w
            overridden = True
            if terminal < p_min:
                unserved = p_min - terminal
                terminal = p_min
        terminal = float(terminal)
        rate = terminal - self.buffer.k_per_w * (terminal * terminal)   # stored_rate_w (NumPy squares by x * x)
        new_soc = soc + rate * dt_s / self.buffer.capacity_j
        new_soc = min(max(new_soc, self.buffer.soc_min), self.buffer.soc_max)  # round-off only
        gen_in = (self.generator.input_power_scalar_w(float(gen), engine_speed_rad_per_s) if with_efficiency
                  else math.nan)
        return BusStep(soc=new_soc, generator_power_w=gen, generator_input_power_w=gen_in,
                       buffer_power_w=terminal, buffer_loss_w=terminal - rate,
                       unserved_power_w=unserved, generator_overridden=overridden)
