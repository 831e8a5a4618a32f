"""Read a road bag back into the predictor's inputs: the route profile, the recorded trace (for the
oracle) and the GPS fixes. Pure Python (rosbags through aux_plant.bagio), no rclpy.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from aux_plant.bagio import BagError, read_messages
from aux_plant.trace import TRACE_FIELDS, Route, VehicleTrace
from aux_predictor.predictor import RouteProfileError, route_from_profile

# VehicleState fields copied into the trace (the trace's own names).
_STATE_FIELDS = tuple(f for f in TRACE_FIELDS if f not in ('brake_power_w', 'electrical_load_w'))


@dataclasses.dataclass(frozen=True)
class RoadBag:
    route: Route
    trace: VehicleTrace                  # time_s from VehicleState.time_s
    fix_time_s: np.ndarray               # [s] route time of each GPS fix (from the stamps)
    fix_latitude_deg: np.ndarray
    fix_longitude_deg: np.ndarray
    stamp_offset_s: float                # header stamp [s] = route time [s] + stamp_offset_s


def read_road_bag(path) -> RoadBag:
    """Route profile, vehicle states (+ v4 from the external variables) and GPS fixes of a road bag.

    brake_power_w is not in VehicleState: NaN in the trace. Raises BagError naming the bag and
    what is missing.
    """
    profile = None
    states: dict[str, list] = {name: [] for name in _STATE_FIELDS}
    stamps: list[float] = []
    ext_stamp: list[float] = []
    ext_v4: list[float] = []
    fixes: list[tuple[float, float, float]] = []
    for topic, _, msg in read_messages(path, ['route/profile', 'vehicle/state', 'vehicle/external_variables',
                                               'gps/fix']):
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        if topic == 'route/profile':
            profile = msg
        elif topic == 'vehicle/state':
            stamps.append(stamp)
            for name in _STATE_FIELDS:
                states[name].append(float(getattr(msg, name)))
        elif topic == 'vehicle/external_variables':
            ext_stamp.append(stamp)
            ext_v4.append(float(msg.v4_electrical_load_w))
        else:
            if int(msg.status.status) >= 0:
                fixes.append((stamp, float(msg.latitude), float(msg.longitude)))
    if profile is None:
        raise BagError(f'{path}: no route/profile message')
    if len(stamps) < 2:
        raise BagError(f'{path}: fewer than 2 vehicle/state messages')
    try:
        route = route_from_profile(profile.name, profile.distance_m, profile.altitude_m, profile.grade,
                                   profile.speed_limit_mps, profile.stop_duration_s, profile.latitude_deg,
                                   profile.longitude_deg)
    except RouteProfileError as exc:
        raise BagError(f'{path}: {exc}') from None
    arrays = {name: np.asarray(values, dtype=float) for name, values in states.items()}
    stamp_arr = np.asarray(stamps)
    offset = float(np.median(stamp_arr - arrays['time_s']))
    if ext_stamp:
        v4 = np.interp(stamp_arr, np.asarray(ext_stamp), np.asarray(ext_v4))
    else:
        v4 = np.full(len(stamp_arr), math.nan)
    trace = VehicleTrace(route.name, brake_power_w=np.full(len(stamp_arr), math.nan), electrical_load_w=v4, **arrays)
    fx = np.asarray(fixes, dtype=float).reshape(-1, 3)
    return RoadBag(route, trace, fx[:, 0] - offset, fx[:, 1], fx[:, 2], offset)
