"""
The signal types every package shares, and the order of the control model's variables.

* :class:`Route`: a distance-indexed road profile (the digital map), with :func:`route_at`;
* :class:`VehicleTrace`: the time-indexed result of driving a route (the road bag's vehicle state);
* :class:`ExternalSeries`: the external variables v1..v4, the fuel flag delta and the ambient
  temperature on a uniform time grid: what a prediction holds and what the controller plans with;
* the name tables ``STATE_NAMES``, ``INPUT_NAMES``, ``EXTERNAL_NAMES`` of the paper's model (1),
  the only place their order is written (``V1``..``V4`` index ``ExternalSeries.v``).

Arrays are 1-D NumPy float arrays of equal length; sign conventions are stated on each field.
Pure Python: no rclpy.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

# The paper's model (1): states, inputs and external variables, in this order everywhere.
STATE_NAMES = ('x1_coolant_minus_ambient_k', 'x2_soc')
INPUT_NAMES = ('u1_pump', 'u2_fan', 'u3_generator')
EXTERNAL_NAMES = ('v1_heat_to_coolant_w', 'v2_charge_air_heat_w', 'v3_vehicle_speed_mps', 'v4_electrical_load_w')
N_X, N_U, N_V = len(STATE_NAMES), len(INPUT_NAMES), len(EXTERNAL_NAMES)
V1, V2, V3, V4 = range(N_V)   # column of each external variable in ExternalSeries.v


class RouteError(ValueError):
    """A route (file or position along it) that cannot be used; the message names it and the problem."""


@dataclasses.dataclass(frozen=True)
class Route:
    """A distance-indexed road profile; row k holds from distance_m[k] to distance_m[k+1]."""

    name: str
    distance_m: np.ndarray         # [m] strictly increasing, starting at 0
    altitude_m: np.ndarray         # [m] altitude at distance_m[k]
    grade: np.ndarray              # [-] rise over run on segment k, positive uphill
    speed_limit_mps: np.ndarray    # [m/s] speed limit on segment k
    stop_duration_s: np.ndarray    # [s] standstill time at distance_m[k] (0 for none)
    latitude_deg: np.ndarray | None = None   # [deg] WGS84, or None when unknown
    longitude_deg: np.ndarray | None = None  # [deg] WGS84, or None when unknown
    provenance: str = ''

    @property
    def length_m(self) -> float:
        return float(self.distance_m[-1])


def route_at(route: Route, distance_m) -> dict[str, np.ndarray]:
    """
    Road properties at positions along a route (NumPy, vectorised).

    Returns ``grade`` and ``speed_limit_mps`` of the segment holding each position (piecewise
    constant, as the formats define), ``altitude_m`` linearly interpolated between rows, and
    ``latitude_deg``/``longitude_deg`` interpolated (NaN when the route has none). Positions are
    clipped to the route; a NaN or infinite position raises RouteError.
    """
    s = np.asarray(distance_m, dtype=float)
    bad = ~np.isfinite(s)
    if bad.any():
        raise RouteError(f'route {route.name}: position {s.ravel()[np.flatnonzero(bad.ravel())[0]]} m is NaN or '
                         'infinite')
    s = np.clip(s, 0.0, route.length_m)
    k = np.clip(np.searchsorted(route.distance_m, s, side='right') - 1, 0, len(route.distance_m) - 1)
    out = {
        'grade': route.grade[k],
        'speed_limit_mps': route.speed_limit_mps[k],
        'altitude_m': np.interp(s, route.distance_m, route.altitude_m),
    }
    if route.latitude_deg is not None and route.longitude_deg is not None:
        out['latitude_deg'] = np.interp(s, route.distance_m, route.latitude_deg)
        out['longitude_deg'] = np.interp(s, route.distance_m, route.longitude_deg)
    else:
        out['latitude_deg'] = np.full_like(s, np.nan)
        out['longitude_deg'] = np.full_like(s, np.nan)
    return out


# The fields of a VehicleTrace, in order, with units; the road bag's VehicleState carries the same.
TRACE_FIELDS = (
    'time_s',                    # [s] from 0, uniform step
    'distance_m',                # [m]
    'speed_mps',                 # [m/s]
    'acceleration_mps2',         # [m/s^2]
    'grade',                     # [-] rise over run
    'altitude_m',                # [m]
    'gear',                      # [-] 0 = neutral
    'engine_speed_rad_per_s',    # [rad/s]
    'engine_torque_nm',          # [N m] brake torque for traction, auxiliaries excluded
    'fuel_rate_kg_per_s',        # [kg/s] with the traction torque only (reference engine)
    'fuel_injected',             # [0/1] delta
    'drive_power_w',             # [W] at the wheels, negative when braking
    'retarder_power_w',          # [W] >= 0
    'brake_power_w',             # [W] service brakes, >= 0
    'engine_heat_to_coolant_w',  # [W] >= 0
    'retarder_heat_w',           # [W] >= 0 (all retarder braking power goes into the coolant)
    'charge_air_heat_w',         # [W] >= 0
    'ambient_temp_degc',         # [degC]
    'electrical_load_w',         # [W] other electrical consumers (v4), from the generator auxiliary's load model
)


@dataclasses.dataclass(frozen=True)
class VehicleTrace:
    """Time series of the longitudinal simulation of one route, one row per time step."""

    route_name: str
    time_s: np.ndarray
    distance_m: np.ndarray
    speed_mps: np.ndarray
    acceleration_mps2: np.ndarray
    grade: np.ndarray
    altitude_m: np.ndarray
    gear: np.ndarray
    engine_speed_rad_per_s: np.ndarray
    engine_torque_nm: np.ndarray
    fuel_rate_kg_per_s: np.ndarray
    fuel_injected: np.ndarray
    drive_power_w: np.ndarray
    retarder_power_w: np.ndarray
    brake_power_w: np.ndarray
    engine_heat_to_coolant_w: np.ndarray
    retarder_heat_w: np.ndarray
    charge_air_heat_w: np.ndarray
    ambient_temp_degc: np.ndarray
    electrical_load_w: np.ndarray

    def __post_init__(self):
        n = len(self.time_s)
        for name in TRACE_FIELDS:
            arr = getattr(self, name)
            if len(arr) != n:
                raise ValueError(f'VehicleTrace.{name} has {len(arr)} samples, time_s has {n}')

    def __len__(self) -> int:
        return len(self.time_s)

    @property
    def dt_s(self) -> float:
        return float(self.time_s[1] - self.time_s[0]) if len(self.time_s) > 1 else 1.0

    def slice(self, start: int, stop: int) -> 'VehicleTrace':  # noqa: A003 - public name, kept
        return dataclasses.replace(self, **{name: getattr(self, name)[start:stop] for name in TRACE_FIELDS})

    def as_dict(self) -> dict[str, np.ndarray]:
        return {name: getattr(self, name) for name in TRACE_FIELDS}


def external_columns(engine_heat_to_coolant_w, retarder_heat_w, charge_air_heat_w, speed_mps, electrical_load_w):
    """
    The external variables v [n, 4] in EXTERNAL_NAMES order from the vehicle's signals.
    v1 = engine heat to coolant + retarder heat, v2 = charge-air-cooler heat, v3 = speed, v4 = other
    electrical load.
    """
    return np.column_stack([np.asarray(engine_heat_to_coolant_w, dtype=float)
                            + np.asarray(retarder_heat_w, dtype=float),
                            charge_air_heat_w, speed_mps, electrical_load_w]).astype(float)


def external_variables(trace: VehicleTrace) -> tuple[np.ndarray, np.ndarray]:
    """
    The control model's external variables from a trace.
    (v [n, 4] in EXTERNAL_NAMES order, delta [n]), delta = fuel injected (0/1).
    """
    v = external_columns(trace.engine_heat_to_coolant_w, trace.retarder_heat_w, trace.charge_air_heat_w,
                         trace.speed_mps, trace.electrical_load_w)
    return v, np.asarray(trace.fuel_injected, dtype=float)


class ExternalSeriesError(ValueError):
    """External-variable data with the wrong shape or non-finite values."""


def _per_sample(values, field: str, what: str, n: int) -> np.ndarray:
    """An optional per-sample row of an ExternalSeries: shape (n,), finite and >= 0, else one line naming it."""
    arr = np.asarray(values, dtype=float)
    if arr.shape != (n,):
        raise ExternalSeriesError(f'{field} must have shape ({n},), got {arr.shape}')
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ExternalSeriesError(f'{what} must be finite and >= 0')
    return arr


@dataclasses.dataclass(frozen=True)
class ExternalSeries:
    """External variables on a uniform grid: sample k holds from k h to (k+1) h."""

    v: np.ndarray               # [N, 4] v1..v4 in EXTERNAL_NAMES order (W, W, m/s, W)
    delta: np.ndarray           # [N] 1 when fuel is injected, else 0 (a fraction on coarse grids)
    ambient_degc: float         # [degC] ambient temperature over the series
    braking_w: np.ndarray | None = None   # [N] W, retarder + service brakes (>= 0); None: unknown
    engine_speed_rad_per_s: np.ndarray | None = None   # [N] rad/s, crankshaft (>= 0); None: unknown
    end_step: int | None = None   # the first sample past the end of the route (held from there on); None: none

    def __post_init__(self):
        v = np.asarray(self.v, dtype=float)
        delta = np.asarray(self.delta, dtype=float)
        if v.ndim != 2 or v.shape[1] != N_V:
            raise ExternalSeriesError(f'external variables v must have shape (N, {N_V}), got {v.shape}')
        if delta.shape != (v.shape[0],):
            raise ExternalSeriesError(f'delta must have shape ({v.shape[0]},), got {delta.shape}')
        if not np.all(np.isfinite(v)) or not np.all(np.isfinite(delta)):
            raise ExternalSeriesError('external variables and delta must be finite')
        if np.any((delta < 0) | (delta > 1)):
            raise ExternalSeriesError('delta must be in [0, 1] (1: fuel injected; fractions on coarse grids)')
        if not math.isfinite(float(self.ambient_degc)):
            raise ExternalSeriesError('ambient temperature must be finite')
        for field, what in (('braking_w', 'braking power'), ('engine_speed_rad_per_s', 'engine speed')):
            if getattr(self, field) is not None:
                object.__setattr__(self, field, _per_sample(getattr(self, field), field, what, v.shape[0]))
        object.__setattr__(self, 'v', v)
        object.__setattr__(self, 'delta', delta)
        object.__setattr__(self, 'ambient_degc', float(self.ambient_degc))
        if self.end_step is not None:
            if not 0 <= int(self.end_step) or int(self.end_step) != self.end_step:
                raise ExternalSeriesError(f'end_step must be an integer >= 0, got {self.end_step!r}')
            object.__setattr__(self, 'end_step', int(self.end_step))

    def __len__(self) -> int:
        return self.v.shape[0]

    def window(self, start: int, n: int, pad_delta: float | None = None) -> 'ExternalSeries':
        """
        The n samples from start; past the end the last sample is held (delta there = pad_delta if given).

        The engine speed is held too: after the route's end the engine is taken to run on as at its
        last sample. ``pad_delta`` given (the caller says this series ends with the route) or ``end_step``
        set: the window's ``end_step`` is the first of its samples past that end (None if none is).
        """
        raw = np.arange(start, start + n)
        idx = np.minimum(raw, len(self) - 1)
        delta = self.delta[idx].copy()
        if pad_delta is not None:
            delta[raw >= len(self)] = pad_delta
        braking = None if self.braking_w is None else self.braking_w[idx]
        speed = None if self.engine_speed_rad_per_s is None else self.engine_speed_rad_per_s[idx]
        end = len(self) if self.end_step is None else min(self.end_step, len(self))
        marked = pad_delta is not None or self.end_step is not None
        end_step = max(end - start, 0) if marked and start + n > end else None
        return ExternalSeries(self.v[idx], delta, self.ambient_degc, braking, speed, end_step)
