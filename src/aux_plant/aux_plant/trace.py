"""The shared data shapes: a route (distance-indexed) and a vehicle trace (time-indexed).

These are the interfaces between the vehicle simulation (producer), the road bags, the cooling
plant, the predictor and the controller (consumers). Arrays are 1-D NumPy float arrays of equal
length; sign conventions are stated on each field.
"""
from __future__ import annotations

import dataclasses

import numpy as np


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

    def slice(self, start: int, stop: int) -> 'VehicleTrace':
        return dataclasses.replace(self, **{name: getattr(self, name)[start:stop] for name in TRACE_FIELDS})

    def as_dict(self) -> dict[str, np.ndarray]:
        return {name: getattr(self, name) for name in TRACE_FIELDS}


def external_variables(trace: VehicleTrace) -> tuple[np.ndarray, np.ndarray]:
    """The control model's external variables from a trace: (v [n, 4] in EXTERNAL_NAMES order, delta [n]).

    v1 = engine heat to coolant + retarder heat, v2 = charge-air-cooler heat, v3 = speed,
    v4 = other electrical load; delta = fuel injected (0/1).
    """
    v = np.column_stack([
        trace.engine_heat_to_coolant_w + trace.retarder_heat_w,
        trace.charge_air_heat_w,
        trace.speed_mps,
        trace.electrical_load_w,
    ]).astype(float)
    return v, np.asarray(trace.fuel_injected, dtype=float)
