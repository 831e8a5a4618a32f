"""
Calibrate named plant parameters against a recorded bag (the paper's slack-parameter tuning).

The bag holds ``vehicle/state`` (aux_msgs/VehicleState: the plant's inputs), ``plant/state``
(aux_msgs/PlantState: the recorded ``coolant_temp_degc``, and ``drive_variant``, ``soc`` for the
start) and optionally ``controller/command`` (aux_msgs/AuxCommand). The plant is re-simulated over
the vehicle samples and the named parameters are fitted with ``scipy.optimize.least_squares`` so
the simulated coolant temperature matches the recorded one at the recorded stamps.

Conventions:

* the vehicle samples must be on a uniform time step (as a road bag is); the simulated state
  after sample k is taken at stamp(k) + dt, and compared to each recorded plant state by linear
  interpolation in time (``numpy.interp``);
* commands are held from their stamp until the next one; vehicle samples before the first command
  use the first command; without a ``controller/command`` topic, or with one of "no command" messages
  (all three NaN, as the traditional truck's controller node publishes them), the reference behaviour runs;
* the start state is the first recorded coolant temperature and state of charge;
* parameters are fitted in log space within the ranges of the parameter schema
  (``aux_plant.plant_params.SPEC``), starting from the base parameter file.
"""
from __future__ import annotations

import dataclasses
import math
import pathlib
from typing import Sequence

import numpy as np
from scipy.optimize import least_squares

from aux_common.bagio import BagError, read_messages, stamp_ns
from aux_common.interfaces import check_command, PlantInputError
from aux_common.road_bag import read_road_bag
from aux_common.signals import VehicleTrace
from aux_plant.plant import Plant, simulate_plant
from aux_plant.plant_params import load_plant_params, PlantParams, PlantParamsError, SPEC

VEHICLE_TOPIC = 'vehicle/state'
PLANT_TOPIC = 'plant/state'
COMMAND_TOPIC = 'controller/command'


class CalibrationError(ValueError):
    """A bag or parameter request calibration cannot use; the message says which and why."""


@dataclasses.dataclass
class Recording:
    """What calibration needs from a bag."""

    trace: VehicleTrace
    measured_time_s: np.ndarray        # [s] relative to the first vehicle sample's stamp
    measured_coolant_degc: np.ndarray
    initial_coolant_degc: float
    initial_soc: float
    variant: str
    commands: np.ndarray | None        # [n, 3] held per vehicle sample, or None


def read_recording(bag: str | pathlib.Path) -> Recording:
    """Read vehicle states (aux_common.road_bag), plant states and commands from a bag into a Recording."""
    vehicle, plant, command = 0, [], []
    for topic, _, msg in read_messages(bag, [VEHICLE_TOPIC, PLANT_TOPIC, COMMAND_TOPIC]):
        if topic == VEHICLE_TOPIC:
            vehicle += 1
        else:
            (plant if topic == PLANT_TOPIC else command).append(msg)
    if vehicle < 2:
        raise CalibrationError(f'{bag}: needs at least 2 {VEHICLE_TOPIC} messages, found {vehicle}')
    if not plant:
        raise CalibrationError(f'{bag}: no {PLANT_TOPIC} messages (the recorded coolant temperature)')
    road = read_road_bag(bag)
    t0 = int(road.stamps_ns[0])
    t = (road.stamps_ns - t0) * 1e-9
    dt = np.diff(t)
    if not np.allclose(dt, dt[0], rtol=1e-3, atol=1e-6):
        raise CalibrationError(f'{bag}: {VEHICLE_TOPIC} stamps must be on a uniform time step')
    # time from the stamps; the electrical load as recorded, NaN where not (the plant's default load)
    trace = dataclasses.replace(road.trace, route_name=str(bag), time_s=t, brake_power_w=np.zeros(len(t)))
    plant.sort(key=stamp_ns)
    tm = np.array([(stamp_ns(m) - t0) * 1e-9 for m in plant])
    coolant = np.array([float(m.coolant_temp_degc) for m in plant])
    ok = np.isfinite(coolant)
    if ok.sum() < 2:
        raise CalibrationError(f'{bag}: fewer than 2 finite coolant_temp_degc values in {PLANT_TOPIC}')
    variant = str(plant[0].drive_variant) or 'mechanical'
    soc = float(plant[0].soc) if math.isfinite(float(plant[0].soc)) else math.nan
    commands = None
    command.sort(key=stamp_ns)
    # a command of three NaN is no command: the traditional truck's controller node publishes it so
    none = [all(math.isnan(float(v)) for v in (m.pump_speed, m.fan_speed, m.generator_power)) for m in command]
    if command and all(none):
        command = []
    elif any(none):
        raise CalibrationError(f'{bag}: {COMMAND_TOPIC} mixes commands with "no command" (all NaN) messages, '
                               f'first at message {none.index(True)}; calibrate on one kind of run')
    if command:
        tc = np.array([(stamp_ns(m) - t0) * 1e-9 for m in command])
        uc = []
        for k, m in enumerate(command):
            try:
                uc.append(check_command((m.pump_speed, m.fan_speed, m.generator_power)))
            except PlantInputError as exc:
                raise CalibrationError(f'{bag}: {COMMAND_TOPIC} message {k}: {exc}') from None
        uc = np.array(uc, dtype=float)
        idx = np.clip(np.searchsorted(tc, t + 1e-9, side='right') - 1, 0, len(tc) - 1)
        commands = uc[idx]
    return Recording(trace=trace, measured_time_s=tm[ok], measured_coolant_degc=coolant[ok],
                     initial_coolant_degc=float(coolant[ok][0]), initial_soc=soc, variant=variant,
                     commands=commands)


def simulated_coolant(rec: Recording, params: PlantParams) -> np.ndarray:
    """The plant's coolant temperature at the recorded plant-state times."""
    plant = Plant(params)
    b = plant.electrical.buffer
    soc = rec.initial_soc if math.isfinite(rec.initial_soc) else None
    if soc is not None:
        soc = min(max(soc, b.soc_min), b.soc_max)
    r = simulate_plant(rec.trace, plant=plant, commands=rec.commands, coolant_temp_degc=rec.initial_coolant_degc,
                       soc=soc)
    t_sim = np.concatenate([[rec.trace.time_s[0]], r['time_s']])
    y_sim = np.concatenate([[rec.initial_coolant_degc], r['coolant_temp_degc']])
    return np.interp(rec.measured_time_s, t_sim, y_sim)


def check_names(names: Sequence[str], where: str = '--params') -> list[str]:
    names = [n.strip() for n in names if n.strip()]
    if not names:
        raise CalibrationError(f'{where}: name at least one parameter to fit')
    for n in names:
        if n not in SPEC:
            raise CalibrationError(f'{where}: unknown plant parameter {n!r} '
                                   f'(names look like radiator.air_side_ua_design_w_per_k)')
        if SPEC[n][0] != 'float':
            raise CalibrationError(f'{where}: {n} is not a single number and cannot be fitted')
    if len(set(names)) != len(names):
        raise CalibrationError(f'{where}: a parameter is named twice')
    return names


@dataclasses.dataclass
class CalibrationResult:
    params: PlantParams
    names: list[str]
    initial_values: dict[str, float]
    fitted_values: dict[str, float]
    rmse_before_k: float
    max_error_before_k: float
    rmse_k: float
    max_error_k: float
    evaluations: int
    status: str


def calibrate(rec: Recording, base: PlantParams, names: Sequence[str], source: str = 'bag',
              max_nfev: int = 60) -> CalibrationResult:
    """Fit the named parameters of ``base`` to the recording."""
    names = check_names(names)
    if base.variant != rec.variant:
        raise CalibrationError(f'{base.origin}: variant {base.variant} does not match the bag ({rec.variant})')
    x0 = np.array([base[n] for n in names], dtype=float)
    lo = np.array([SPEC[n][1] if SPEC[n][1] > 0 else x0[i] / 100.0 for i, n in enumerate(names)])
    hi = np.array([SPEC[n][2] for n in names])
    if np.any(x0 <= 0):
        raise CalibrationError('calibration fits positive parameters only (log scale); '
                               + ', '.join(n for n, v in zip(names, x0) if v <= 0) + ' start at <= 0')
    z0, zlo, zhi = np.log(x0), np.log(lo), np.log(hi)
    y = rec.measured_coolant_degc

    def with_values(z):
        return base.replace({n: float(v) for n, v in zip(names, np.exp(z))}, source='calibrating')

    def residuals(z):
        return simulated_coolant(rec, with_values(z)) - y

    r0 = residuals(z0)
    res = least_squares(residuals, np.clip(z0, zlo + 1e-12, zhi - 1e-12), bounds=(zlo, zhi), diff_step=1e-4,
                        x_scale=1.0, max_nfev=max_nfev)
    fitted = {n: float(v) for n, v in zip(names, np.exp(res.x))}
    rmse = float(np.sqrt(np.mean(res.fun ** 2)))
    out = base.replace(fitted, source=f'fitted by calibrate to {source} (coolant RMSE {rmse:.3f} K)')
    return CalibrationResult(params=out, names=names, initial_values=dict(zip(names, map(float, x0))),
                             fitted_values=fitted, rmse_before_k=float(np.sqrt(np.mean(r0 ** 2))),
                             max_error_before_k=float(np.max(np.abs(r0))), rmse_k=rmse,
                             max_error_k=float(np.max(np.abs(res.fun))), evaluations=int(res.nfev),
                             status=str(res.message))


__all__ = ['CalibrationError', 'CalibrationResult', 'Recording', 'calibrate', 'read_recording', 'simulated_coolant',
           'BagError', 'PlantParamsError', 'load_plant_params']
