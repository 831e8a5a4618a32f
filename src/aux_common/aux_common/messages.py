"""
Converting between the graph's messages and the signal types, with the checks a node needs.

The functions take and fill message objects by their field names only, so they serve rclpy's
messages and rosbags' alike; a message that cannot be used raises :class:`MessageError` with the
reason, which a node reports (diagnostics, log) instead of dying. Pure Python: no rclpy.
"""
from __future__ import annotations

import math

import numpy as np

from aux_common.interfaces import Forecast, PLANT_STATE_FIELDS, PlantInputError, PlantOutput, Prediction, VehicleSample
from aux_common.signals import ExternalSeries, ExternalSeriesError

# VehicleState fields that may be NaN ("not given"); the plant's inputs may not.
VEHICLE_STATE_UNKNOWN_ALLOWED = ('altitude_m', 'grade', 'acceleration_mps2', 'engine_torque_nm')


class MessageError(ValueError):
    """A message the receiving node cannot use; the text says why."""


def non_finite_fields(msg, names) -> list[str]:
    """Names of the given float fields (or float sequences) of msg that hold a NaN or an infinity."""
    return _non_finite((name, getattr(msg, name)) for name in names)


def _non_finite(named_values) -> list[str]:
    bad = []
    for name, value in named_values:
        if type(value) is float:      # a scalar field: the common case
            if not math.isfinite(value):
                bad.append(name)
            continue
        try:
            values = list(value) if hasattr(value, '__len__') else [value]
        except TypeError:
            values = [value]
        if any(isinstance(v, float) and not math.isfinite(v) for v in values):
            bad.append(name)
    return bad


def vehicle_sample(msg, field_types: dict[str, str]) -> VehicleSample:
    """The plant's input from an aux_msgs/VehicleState (``field_types``: the message's field -> type)."""
    floats = [f for f, t in field_types.items() if t in ('double', 'float') and f not in VEHICLE_STATE_UNKNOWN_ALLOWED]
    values = {f: getattr(msg, f) for f in field_types if f != 'header'}
    bad = _non_finite((f, values[f]) for f in floats)
    if bad:
        raise MessageError(f'non-finite field(s) {", ".join(bad)}')
    try:
        return VehicleSample.from_mapping(values)
    except PlantInputError as exc:
        raise MessageError(str(exc)) from None


def plant_state_values(out: PlantOutput) -> dict:
    """The aux_msgs/PlantState fields (header excepted) of a plant output, as the message takes them."""
    fields = vars(out)           # a dataclass instance's fields
    values = {}
    for field in PLANT_STATE_FIELDS:
        value = fields[field]
        values[field] = value if isinstance(value, (str, bool)) else float(value)
    return values


def fill_plant_state(msg, out: PlantOutput):
    """Set the aux_msgs/PlantState fields of msg from a plant output; returns msg."""
    for field, value in plant_state_values(out).items():
        setattr(msg, field, value)
    return msg


def fill_prediction(msg, forecast: Forecast):
    """Set the aux_msgs/Prediction fields of msg (header excepted) from a forecast; returns msg."""
    for name, value in forecast.message_fields().items():
        if value is None:       # an optional array not forecast (engine speed): empty in the message
            value = []
        elif isinstance(value, np.ndarray):
            value = [bool(v) for v in value] if value.dtype == bool else value.astype(float).tolist()
        elif isinstance(value, (float, np.floating)):
            value = float(value)
        setattr(msg, name, value)
    return msg


def engine_speed(msg, n: int) -> np.ndarray | None:
    """
    The predicted engine speed of an aux_msgs/Prediction with a grid of n samples.
    None when the array is empty or the message has no such field (older bags): unknown.
    """
    speed = np.asarray(getattr(msg, 'engine_speed_rad_per_s', ()), dtype=float)
    if speed.size == 0:
        return None
    if speed.size != n:
        raise MessageError(f'engine_speed_rad_per_s has {speed.size} samples, the time grid {n}')
    if not np.all(np.isfinite(speed)) or np.any(speed < 0):
        raise MessageError('engine_speed_rad_per_s must be finite and >= 0')
    return speed


def trusted_horizon(msg) -> float:
    """
    The trusted horizon [s] of an aux_msgs/Prediction.

    inf when the message has no such field (older bags) or it is NaN (unknown); a negative value is a
    MessageError.
    """
    value = float(getattr(msg, 'trusted_horizon_s', math.inf))
    if math.isnan(value):
        return math.inf
    if value < 0.0:
        raise MessageError(f'trusted_horizon_s must be >= 0, got {value}')
    return value


def prediction(msg, stamp_s: float, step_s: float, n_steps: int | None = None) -> Prediction:
    """
    The controller's Prediction from an aux_msgs/Prediction on a grid of step_s, stamped stamp_s.

    With n_steps (the controller's horizon in steps), a forecast shorter than that ends with the route: the
    predictor cuts its forecast there. It is then padded to n_steps as the in-process closed loop pads it
    (the last sample held, fuel injected) and its ``end_step`` marks the route's end, so the graph's
    controller plans as the in-process one does (doc/controller.md, section 6).
    """
    grid = np.asarray(msg.time_from_stamp_s, dtype=float)
    n = grid.size
    arrays = [np.asarray(a, dtype=float) for a in (msg.v1_heat_to_coolant_w, msg.v2_charge_air_heat_w,
                                                   msg.v3_vehicle_speed_mps, msg.v4_electrical_load_w)]
    delta = np.asarray(msg.fuel_injected, dtype=float)
    if n < 2 or any(a.size != n for a in arrays) or delta.size != n:
        raise MessageError(f'arrays of unequal length (grid {n}, v {[a.size for a in arrays]}, delta {delta.size})')
    if not (np.all(np.isfinite(grid)) and grid[0] == 0.0 and np.all(np.diff(grid) > 0)):
        raise MessageError('time grid not finite, not from 0 or not increasing')
    if not np.allclose(np.diff(grid), step_s, rtol=1e-6, atol=1e-9):
        raise MessageError(f"grid step {grid[1] - grid[0]} s differs from the controller's {step_s} s")
    v = np.column_stack(arrays)
    if not np.all(np.isfinite(v)) or not math.isfinite(msg.ambient_temp_degc):
        raise MessageError('non-finite external variables')
    speed = engine_speed(msg, n)
    try:
        data = ExternalSeries(v, delta, float(msg.ambient_temp_degc), engine_speed_rad_per_s=speed)
    except ExternalSeriesError as exc:
        raise MessageError(str(exc)) from None
    if n_steps is not None and n < n_steps:
        data = data.window(0, n_steps, pad_delta=1.0)   # held, fuel injected, end_step at n
    return Prediction(stamp_s, data, msg.source, float(msg.confidence), trusted_horizon(msg))
