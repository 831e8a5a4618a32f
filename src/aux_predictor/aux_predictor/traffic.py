"""
Traffic factor: the recent measured speed against what the map expected, decaying over the horizon.

The map forecaster drives its driver model on the digital map; a jam, a slow driver or an
unannounced stop is not on the map. The traffic factor f0 is the ratio of the distance-weighted mean
speed the truck made over the last ``window_s`` to the one the map's driver model makes over the
same stretch: the reference drive's time over the stretch divided by the measured time,

    f0 = (t_ref(s_now) - t_ref(s_then)) / (t_now - t_then)

with t_ref(s) the time at which the driver model, driven over the whole map from its start
(aux_truck.simulation.simulate_route), passes s. The forecast then drives the map with its speed
limits multiplied by

    f(t) = 1 + (f0 - 1) exp(-t / decay_tau_s)

t after the forecast's start: the disturbance is taken to fade with the time constant decay_tau_s
(its choice: doc/predictor.md, section 7). The limits are a function of the distance, the factor of
the time: in the reference drive's time u from the start (du/dt = f), u(t) = t + (f0 - 1) tau
(1 - exp(-t / tau)), inverted numerically, gives the time at which the forecast truck reaches each
point of the map. Pure NumPy, no rclpy.
"""
from __future__ import annotations

import collections
import dataclasses
import math

import numpy as np

from aux_common.signals import Route, route_at


@dataclasses.dataclass(frozen=True)
class TrafficConfig:
    """The traffic factor's settings (the predictor node reads them as traffic.* parameters)."""

    enabled: bool = True
    window_s: float = 60.0        # [s] the recent stretch the measured speed is averaged over (estimate)
    decay_tau_s: float = 180.0    # [s] time constant of the factor's decay toward 1 (doc/predictor.md, section 7)
    min_factor: float = 0.05      # [-] floor: a standing truck is forecast to creep, the simulation needs a limit > 0
    max_factor: float = 1.2       # [-] ceiling: faster than the map only where the limit is below the limiter
    deadband: float = 0.03        # [-] |f0 - 1| below this counts as 1 (the map forecast unchanged)
    min_reference_speed_mps: float = 5.0  # [m/s] no factor where the map's driver is slower at either end (see below)
    grid_m: float = 50.0          # [m] spacing of the map points the scaled limits are written on

    def __post_init__(self):
        for name in ('window_s', 'decay_tau_s', 'grid_m', 'min_reference_speed_mps'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'TrafficConfig.{name} must be finite and > 0, got {value}')
        if not (0.0 < self.min_factor <= 1.0 <= self.max_factor and math.isfinite(self.max_factor)):
            raise ValueError(f'TrafficConfig needs 0 < min_factor <= 1 <= max_factor, got '
                             f'{self.min_factor}, {self.max_factor}')
        if not (0.0 <= self.deadband < 1.0):
            raise ValueError(f'TrafficConfig.deadband must be in [0, 1), got {self.deadband}')


def decayed_factor(f0: float, t_s, tau_s: float) -> np.ndarray:
    """f(t) = 1 + (f0 - 1) exp(-t / tau): the factor t after the forecast's start."""
    return 1.0 + (float(f0) - 1.0) * np.exp(-np.asarray(t_s, dtype=float) / float(tau_s))


def reference_elapsed_s(f0: float, t_s, tau_s: float) -> np.ndarray:
    """u(t) = t + (f0 - 1) tau (1 - exp(-t / tau)): the reference drive's time covered by time t."""
    t = np.asarray(t_s, dtype=float)
    return t + (float(f0) - 1.0) * float(tau_s) * (1.0 - np.exp(-t / float(tau_s)))


def time_at_reference_elapsed(f0: float, u_s, tau_s: float) -> np.ndarray:
    """The inverse of reference_elapsed_s (u is increasing in t for f0 > 0), by interpolation on a fine grid."""
    u = np.asarray(u_s, dtype=float)
    f_min = min(float(f0), 1.0)
    t_end = float(np.max(u, initial=0.0)) / f_min + 10.0 * tau_s
    t_grid = np.linspace(0.0, t_end, 20001)
    return np.interp(u, reference_elapsed_s(f0, t_grid, tau_s), t_grid)


class ReferenceDrive:
    """
    t_ref(s): when the driver model, driven over the whole map, first reaches each point (the map's expectation).

    The clock is the reference drive's own, its standing at the map's scheduled stops included: a
    stretch over a scheduled stop is expected to take the stop's time too, as the truck stands there.
    """

    def __init__(self, distance_m, time_s, speed_mps=None):
        d = np.asarray(distance_m, dtype=float)
        t = np.asarray(time_s, dtype=float)
        if d.ndim != 1 or d.shape != t.shape or d.size < 2 or not np.all(np.diff(d) > 0.0):
            raise ValueError('the reference drive needs two 1-D arrays of the same length >= 2, '
                             'the distance strictly increasing')
        self.distance_m, self.time_s = d, t
        # [m/s] the reference's speed at each point (default: from the clock)
        self.speed_mps = np.gradient(d, t) if speed_mps is None else np.asarray(speed_mps, dtype=float)

    @classmethod
    def of_trace(cls, trace) -> 'ReferenceDrive':
        """From a whole-route VehicleTrace: the first sample at each distance (standing repeats one)."""
        d = np.asarray(trace.distance_m, dtype=float)
        keep = np.concatenate([[True], np.diff(d) > 1e-6])
        return cls(d[keep], np.asarray(trace.time_s, dtype=float)[keep],
                   np.asarray(trace.speed_mps, dtype=float)[keep])

    def speed_at(self, distance_m) -> np.ndarray:
        return np.interp(np.asarray(distance_m, dtype=float), self.distance_m, self.speed_mps)

    def time_at(self, distance_m) -> np.ndarray:
        return np.interp(np.asarray(distance_m, dtype=float), self.distance_m, self.time_s)


class TrafficEstimator:
    """
    The recent positions of the truck and the traffic factor f0 they give against the reference drive.

    ``observe(stamp_s, distance_m)`` in stamp order (matched positions); ``factor(stamp_s)`` is f0
    (clipped to [min_factor, max_factor], 1 inside the dead band, without half a window of history or
    where the reference drive is slower than min_reference_speed_mps at either end of the stretch);
    ``reset()`` forgets the history (done by observe after a jump of the position).
    """

    # [m/s] an advance faster than this between two positions is a jump of the matching: history dropped
    MAX_SPEED_MPS = 45.0

    def __init__(self, reference: ReferenceDrive | None, config: TrafficConfig | None = None):
        self.reference = reference
        self.config = config or TrafficConfig()
        self._history: collections.deque = collections.deque()

    def reset(self) -> None:
        self._history.clear()

    def observe(self, stamp_s: float, distance_m: float) -> None:
        stamp_s, distance_m = float(stamp_s), float(distance_m)
        if not (math.isfinite(stamp_s) and math.isfinite(distance_m)):
            return
        if self._history and stamp_s <= self._history[-1][0]:
            if stamp_s < self._history[-1][0]:
                return        # out of order: ignored
            self._history.pop()
        if self._history:
            t_last, s_last = self._history[-1]
            if abs(distance_m - s_last) > self.MAX_SPEED_MPS * (stamp_s - t_last) + 100.0:
                self._history.clear()
        self._history.append((stamp_s, distance_m))
        while len(self._history) > 2 and self._history[1][0] <= stamp_s - self.config.window_s:
            self._history.popleft()

    def ready(self) -> bool:
        """Whether the history spans half a window (the factor is then measured, else 1)."""
        return len(self._history) >= 2 and self._history[-1][0] - self._history[0][0] >= 0.5 * self.config.window_s

    def raw_factor(self, stamp_s: float | None = None) -> float:
        """f0 unclipped (NaN without half a window of history up to stamp_s, or without a reference)."""
        if not self.ready() or self.reference is None:
            return math.nan
        t_now, s_now = self._history[-1]
        if stamp_s is not None and stamp_s - t_now > self.config.window_s:
            return math.nan       # the history is stale
        t_then, s_then = self._history[0]
        # Where the map's driver itself is slow (starting from the route's start or a scheduled stop),
        # its clock is steep: a few metres of matching error are seconds of it. No factor there.
        if np.min(self.reference.speed_at([s_then, s_now])) < self.config.min_reference_speed_mps:
            return math.nan
        t_ref = self.reference.time_at([s_then, max(s_now, s_then)])
        return float((t_ref[1] - t_ref[0]) / (t_now - t_then))

    def factor(self, stamp_s: float | None = None) -> float:
        cfg = self.config
        f0 = self.raw_factor(stamp_s)
        if not cfg.enabled or not math.isfinite(f0):
            return 1.0
        f0 = min(max(f0, cfg.min_factor), cfg.max_factor)
        return 1.0 if abs(f0 - 1.0) < cfg.deadband else f0


def scaled_route(route: Route, start_distance_m: float, f0: float, config: TrafficConfig,
                 reference: ReferenceDrive, horizon_s: float) -> Route:
    """
    The map with its speed limits multiplied by the decaying factor from start_distance_m on.

    Points every config.grid_m are added from the start over the stretch the reference drive covers
    in horizon_s plus 5 decay times (beyond it the factor is within exp(-5) of 1 and left at 1); the
    added points carry the segment's grade and limit, the interpolated altitude and position, no stop.
    """
    tau = config.decay_tau_s
    u_end = horizon_s + 5.0 * tau
    t0_ref = float(reference.time_at(start_distance_m))
    s_end = float(np.interp(t0_ref + u_end, reference.time_s, reference.distance_m))
    s_end = min(max(s_end, start_distance_m), route.length_m)
    fine = np.arange(start_distance_m, s_end, config.grid_m)
    d = np.union1d(route.distance_m, fine)
    at = route_at(route, d)
    orig = np.isin(d, route.distance_m)
    stops = np.zeros_like(d)
    stops[orig] = route.stop_duration_s[np.searchsorted(route.distance_m, d[orig])]
    # Row k holds from d[k] to d[k+1]: its factor is the one when the forecast truck enters it.
    u = reference.time_at(d) - t0_ref
    inside = (d >= start_distance_m - 1e-9) & (d < s_end)
    factor = np.ones_like(d)
    factor[inside] = decayed_factor(f0, time_at_reference_elapsed(f0, u[inside], tau), tau)
    from aux_truck.driver import SPEED_LIMITER_MPS
    limit = np.minimum(at['speed_limit_mps'], SPEED_LIMITER_MPS) * factor
    limit = np.where(inside, limit, at['speed_limit_mps'])
    lat = lon = None
    if route.latitude_deg is not None and route.longitude_deg is not None:
        lat, lon = at['latitude_deg'], at['longitude_deg']
    return dataclasses.replace(route, distance_m=d, altitude_m=at['altitude_m'], grade=at['grade'],
                               speed_limit_mps=limit, stop_duration_s=stops, latitude_deg=lat, longitude_deg=lon)


@dataclasses.dataclass(frozen=True)
class TrustConfig:
    """How far ahead the forecast is trusted, from its recent position error (doc/predictor.md, section 7)."""

    enabled: bool = True
    window_s: float = 60.0        # [s] the forecast compared with where the truck is is the one about this old
    error_m: float = 250.0        # [m] the position error at which the forecast stops being trusted (estimate)

    def __post_init__(self):
        for name in ('window_s', 'error_m'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'TrustConfig.{name} must be finite and > 0, got {value}')


class TrustedHorizon:
    """
    The trusted horizon from the recent forecast error.

    ``record(stamp_s, time_from_stamp_s, distance_ahead_m)`` keeps each forecast's position ahead;
    ``horizon_s(stamp_s, distance_m)`` compares where the truck is with where the forecast made about
    window_s ago put it: the error e over the elapsed time a grows at e / a, so the forecast is trusted
    for error_m a / e (inf when the error is zero or there is no forecast old enough to compare, i.e.
    at least half a window old and at most two).
    """

    def __init__(self, config: TrustConfig | None = None):
        self.config = config or TrustConfig()
        self._forecasts: collections.deque = collections.deque()

    def reset(self) -> None:
        self._forecasts.clear()

    def record(self, stamp_s: float, time_from_stamp_s, distance_ahead_m) -> None:
        if self._forecasts and stamp_s <= self._forecasts[-1][0]:
            self._forecasts.clear()      # time went back (a new run): start over
        self._forecasts.append((float(stamp_s), np.asarray(time_from_stamp_s, dtype=float),
                                np.asarray(distance_ahead_m, dtype=float)))
        while len(self._forecasts) > 1 and self._forecasts[0][0] < stamp_s - 2.0 * self.config.window_s:
            self._forecasts.popleft()

    def horizon_s(self, stamp_s: float, distance_m: float) -> float:
        cfg = self.config
        if not cfg.enabled or not math.isfinite(distance_m):
            return math.inf
        best = None
        for t, grid, ahead in self._forecasts:
            age = stamp_s - t
            if 0.5 * cfg.window_s <= age <= 2.0 * cfg.window_s and age <= grid[-1] and (
                    best is None or abs(age - cfg.window_s) < abs(stamp_s - best[0] - cfg.window_s)):
                best = (t, grid, ahead)
        if best is None:
            return math.inf
        age = stamp_s - best[0]
        error = abs(float(distance_m) - float(np.interp(age, best[1], best[2])))
        return math.inf if error <= 0.0 else cfg.error_m * age / error
