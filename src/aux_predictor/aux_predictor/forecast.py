"""
Forecast of the external variables v1..v4 and delta over the controller's horizon.

Two forecasters behind one call shape, ``forecast(time_grid_s, start) -> Forecast``:

- ``MapForecaster``: from the matched position and the measured speed forward, the vehicle and
  driver simulation of the road bags (``aux_truck.simulation.simulate_from``) on the digital map;
  nothing is read from the recorded future.
- ``OracleForecaster``: the recorded future of a trace (the paper's assumption of exact knowledge,
  section 4.2), resampled on the same grid in the same way.

Sample k of the grid holds from time_from_stamp_s[k] to [k+1]: continuous variables are the mean of
the simulation samples in the interval, delta is true when fuel is injected for at least half of it;
past the end of the trace the last sample is held with fuel injected (the engine speed too: the
engine is taken to run on as at the last sample). A vehicle standing at a
scheduled stop is forecast to stand for the rest of it. The map forecaster keeps the positions of
its starts and scales the map's speed limits by a traffic factor (aux_predictor.traffic): the recent
measured speed against the map's expectation, decaying toward 1 over the horizon. The rules in full:
doc/predictor.md.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Callable

import numpy as np

from aux_common.interfaces import Forecast, ForecastError, ForecastStart, PREDICTION_FIELDS  # noqa: F401 - re-exported
from aux_common.signals import Route, VehicleTrace
from aux_predictor.traffic import (ReferenceDrive, scaled_route, TrafficConfig, TrafficEstimator, TrustConfig,
                                   TrustedHorizon)


def validate_grid(time_grid_s) -> np.ndarray:
    """The time grid as a float array: 1-D, finite, starting at 0, strictly increasing."""
    grid = np.asarray(time_grid_s, dtype=float)
    if grid.ndim != 1 or grid.size < 1:
        raise ForecastError(f'time_grid_s must be a non-empty 1-D array, got shape {grid.shape}')
    if not np.all(np.isfinite(grid)):
        raise ForecastError('time_grid_s has non-finite values')
    if grid[0] != 0.0:
        raise ForecastError(f'time_grid_s must start at 0, starts at {grid[0]}')
    if np.any(np.diff(grid) <= 0.0):
        raise ForecastError('time_grid_s must be strictly increasing')
    return grid


def _interval_ends(grid: np.ndarray) -> np.ndarray:
    step = grid[-1] - grid[-2] if len(grid) > 1 else 1.0
    return np.append(grid[1:], grid[-1] + step)


def horizon_s(time_grid_s) -> float:
    """Length of time the grid covers: up to the end of its last interval."""
    grid = validate_grid(time_grid_s)
    return float(_interval_ends(grid)[-1])


class Resampler:
    """
    ``resample`` of any number of variables sampled at the same times onto the same grid.

    The interval of each grid sample (searches in the trace's times) is found once; a call takes
    one variable or several as the rows of a 2-D array (samples along the last axis). Without an
    interval of two or more samples (a grid as fine as the trace) no cumulative sum is needed.
    """

    def __init__(self, trace_time_s, grid: np.ndarray, ends: np.ndarray | None = None):
        t = np.asarray(trace_time_s, dtype=float)
        ends = _interval_ends(grid) if ends is None else ends
        self.lo = np.searchsorted(t, grid, side='left')
        self.hi = np.searchsorted(t, ends, side='left')
        count = self.hi - self.lo
        self.divisor = np.maximum(count, 1)
        self.many, self.one = count > 1, count == 1
        self.any_many, self.all_one = bool(self.many.any()), bool(self.one.all())
        self.held = np.clip(np.searchsorted(t, grid, side='right') - 1, 0, len(t) - 1)
        self.single = np.clip(self.lo, 0, len(t) - 1)    # exact (no cumulative-sum rounding) for one sample

    def __call__(self, values) -> np.ndarray:
        x = np.asarray(values, dtype=float)
        if self.all_one:
            return x[..., self.single]
        picked = np.where(self.one, x[..., self.single], x[..., self.held])
        if not self.any_many:
            return picked
        csum = np.concatenate([np.zeros(x.shape[:-1] + (1,)), np.cumsum(x, axis=-1)], axis=-1)
        mean = (csum[..., self.hi] - csum[..., self.lo]) / self.divisor
        return np.where(self.many, mean, picked)


def resample(trace_time_s: np.ndarray, values: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Mean of the samples (trace_time_s, values) in each grid interval; see the module doc."""
    return Resampler(trace_time_s, grid)(values)


# The trace's variables a forecast is resampled from, by the Forecast field they fill (v1 is a sum: below).
_FIELDS = {'v2_charge_air_heat_w': 'charge_air_heat_w', 'v3_vehicle_speed_mps': 'speed_mps',
           'v4_electrical_load_w': 'electrical_load_w', 'drive_power_w': 'drive_power_w',
           'retarder_power_w': 'retarder_power_w', 'engine_speed_rad_per_s': 'engine_speed_rad_per_s',
           'fuel_injected': 'fuel_injected'}
_ROWS = ('v1_heat_to_coolant_w',) + tuple(_FIELDS)      # TraceColumns.block's rows


class TraceColumns:
    """A trace's time, distance and forecast variables as float arrays (built once for a trace read many times)."""

    def __init__(self, trace: VehicleTrace):
        self.time_s = np.asarray(trace.time_s, dtype=float)
        self.last_time_s = trace.time_s[-1] if len(trace.time_s) else math.nan
        self.distance_m = np.asarray(trace.distance_m, dtype=float)
        v1 = np.asarray(trace.engine_heat_to_coolant_w, dtype=float) + np.asarray(trace.retarder_heat_w, dtype=float)
        # one row per forecast variable (_ROWS), resampled together
        self.block = np.array([v1] + [np.asarray(getattr(trace, name), dtype=float) for name in _FIELDS.values()])
        # time not decreasing: the samples from a start on are a suffix, and a horizon's a slice
        self.ordered = bool(len(self.time_s) and np.all(self.time_s[1:] >= self.time_s[:-1]))


def forecast_from_trace(source: str, trace: VehicleTrace, t0_s: float, grid: np.ndarray, start: ForecastStart,
                        columns: TraceColumns | None = None) -> Forecast:
    """
    Resample a trace from its time t0_s on (time_s - t0_s = 0 at the stamp) onto the grid.

    ``columns``: the trace's TraceColumns when kept (the oracle's). Only the samples up to the
    first at or past the horizon's end are read; they give the same result as the whole trace.
    """
    cols = TraceColumns(trace) if columns is None else columns
    rel = cols.time_s - t0_s
    ends = _interval_ends(grid)
    if cols.ordered:
        k0 = int(np.searchsorted(rel, -1e-9, side='left'))      # the first sample with rel >= -1e-9
        if k0 == len(rel):
            raise ForecastError(f'the trace ends at {cols.last_time_s:.1f} s, before the start {t0_s:.1f} s')
        last = rel[-1]
        k1 = min(len(rel), k0 + int(np.searchsorted(rel[k0:], ends[-1], side='left')) + 1)
        keep = slice(k0, k1)
    else:
        keep = rel >= -1e-9
        if not keep.any():
            raise ForecastError(f'the trace ends at {cols.last_time_s:.1f} s, before the start {t0_s:.1f} s')
        last = rel[keep][-1]
    rel = rel[keep]
    out = dict(zip(_ROWS, Resampler(rel, grid, ends)(cols.block[:, keep])))
    distance = np.interp(grid, rel, cols.distance_m[keep])
    # Past the end of the trace fuel is taken as injected (delta = 1), as the in-process closed loop's
    # oracle does (aux_bringup.closed_loop): the controller must not bank on free charging after arrival.
    out['fuel_injected'] = (out['fuel_injected'] >= 0.5) | (grid > last + 1e-9)
    return Forecast(
        source=source, stamp_s=float(start.stamp_s), confidence=float(start.confidence),
        distance_m=float(start.distance_m), time_from_stamp_s=grid.copy(), distance_ahead_m=distance,
        ambient_temp_degc=float(start.ambient_temp_degc), **out)


def _check_start(start: ForecastStart, route_length_m: float | None = None) -> None:
    if not math.isfinite(start.stamp_s):
        raise ForecastError(f'start.stamp_s is not finite ({start.stamp_s})')
    if not (math.isfinite(start.speed_mps) and start.speed_mps >= 0.0):
        raise ForecastError(f'start.speed_mps must be finite and >= 0, got {start.speed_mps}')
    if not math.isfinite(start.ambient_temp_degc):
        raise ForecastError(f'start.ambient_temp_degc is not finite ({start.ambient_temp_degc})')
    if route_length_m is not None and not (math.isfinite(start.distance_m)
                                           and 0.0 <= start.distance_m <= route_length_m):
        raise ForecastError(f'start.distance_m must be within [0, {route_length_m:.0f}] m, got {start.distance_m}')


def _default_simulator() -> Callable[..., VehicleTrace]:
    try:
        from aux_truck.simulation import simulate_from
    except ImportError as exc:
        raise ForecastError(f'the vehicle simulation aux_truck.simulation.simulate_from is not available ({exc})') \
            from None
    return simulate_from


class MapForecaster:
    """
    The vehicle and driver simulation on the digital map, from the current state forward.

    ``simulate(route, start_distance_m, start_speed_mps, duration_s, vehicle, dt_s, ambient_temp_degc)
    -> VehicleTrace`` defaults to aux_truck.simulation.simulate_from, the model the road bags are made
    with; ``vehicle`` is passed through (None: aux_truck.vehicle.load_vehicle(), loaded once).
    ``electrical_load(time_since_route_start_s, ambient_temp_degc) -> W`` is the v4 model evaluated on
    the route's clock when the start's time_s is known (default, with the default simulation:
    aux_truck.auxiliaries.default_electrical_load_w, the model the traces carry).

    Each forecast's start (stamp, distance) is kept as the recent drive; ``traffic`` (default
    TrafficConfig(); None: off) scales the map's limits by the traffic factor those positions give
    against ``reference`` (default: aux_truck.simulation.simulate_route of the route with ``vehicle``,
    built at the first forecast that has half a window of history); ``trust`` (default TrustConfig();
    None: off) sets each forecast's trusted_horizon_s from the error of the forecast made about a
    window before (aux_predictor.traffic.TrustedHorizon). Forecasts are therefore to be asked for in
    stamp order, as the predictor does.
    """

    source = 'map'

    def __init__(self, route: Route, vehicle=None, dt_s: float = 1.0,
                 simulate: Callable[..., VehicleTrace] | None = None,
                 electrical_load: Callable[..., np.ndarray] | None = None,
                 traffic: TrafficConfig | None = TrafficConfig(), reference: ReferenceDrive | None = None,
                 trust: TrustConfig | None = TrustConfig()):
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise ForecastError(f'dt_s must be finite and > 0, got {dt_s}')
        self.route = route
        self.vehicle = vehicle
        self.dt_s = float(dt_s)
        self._simulate = simulate
        self._electrical_load = electrical_load
        self.traffic_config = traffic
        self._reference = reference
        self._traffic: TrafficEstimator | None = None
        self.last_traffic_factor = 1.0     # [-] the factor of the last forecast (1: the map as it is)
        self._trust = TrustedHorizon(trust) if trust is not None else None
        self._assumed_vehicle = None       # the vehicle as given, before set_mass_kg

    def set_mass_kg(self, mass_kg: float | None) -> None:
        """
        Simulate with this gross mass from the next forecast on (None: the vehicle's own mass).
        The vehicle is the given (or default) one at that mass (VehicleParams.at_mass); a stand-in
        simulation without a vehicle is left as it is.
        """
        base = self.assumed_vehicle()
        if base is None:
            return
        if mass_kg is None or mass_kg == base.mass_kg:
            self.vehicle = base
        elif mass_kg != self.vehicle.mass_kg:
            try:
                self.vehicle = base.at_mass(float(mass_kg))
            except ValueError:     # not a gross mass of this truck (e.g. at or below its curb mass)
                self.vehicle = base

    def assumed_vehicle(self):
        """The vehicle as given (or the default one), whatever set_mass_kg said; None for a stand-in simulation."""
        if self._assumed_vehicle is None:
            self._assumed_vehicle = self._vehicle()
        return self._assumed_vehicle

    def _traffic_factor(self, start: ForecastStart) -> float:
        """Record the start's position and return the traffic factor f0 for this forecast."""
        cfg = self.traffic_config
        if cfg is None or not cfg.enabled:
            return 1.0
        if self._traffic is None:
            self._traffic = TrafficEstimator(self._reference, cfg)
        est = self._traffic
        est.observe(start.stamp_s, start.distance_m)
        if not est.ready():
            return 1.0
        if est.reference is None:
            from aux_truck.simulation import simulate_route
            self._reference = est.reference = ReferenceDrive.of_trace(simulate_route(self.route, self._vehicle()))
        return est.factor(start.stamp_s)

    def _vehicle(self):
        if self.vehicle is None and (self._simulate is None or self._simulate is _default_simulator()):
            from aux_truck.vehicle import load_vehicle   # once, not on every forecast
            self.vehicle = load_vehicle()
        return self.vehicle

    def _with_load_clock(self, trace: VehicleTrace, t0_s: float, start: ForecastStart) -> VehicleTrace:
        """
        The trace with v4 on the route's clock.
        The simulation counts time from 0, the load model (cab fridge cycling) runs on the time since
        the route's start, known from VehicleState.time_s.
        """
        if not math.isfinite(start.time_s):
            return trace
        load = self._electrical_load
        if load is None:
            if self._simulate is not None and self._simulate is not _default_simulator():
                return trace      # a stand-in simulation: keep its own v4
            from aux_truck.auxiliaries import default_electrical_load_w as load
        t_route = start.time_s + (np.asarray(trace.time_s, dtype=float) - t0_s)
        return dataclasses.replace(trace, electrical_load_w=np.asarray(
            load(t_route, start.ambient_temp_degc), dtype=float) * np.ones_like(t_route))

    def forecast(self, time_grid_s, start: ForecastStart) -> Forecast:
        grid = validate_grid(time_grid_s)
        _check_start(start, self.route.length_m)
        fc = self._forecast(grid, start)
        if self._trust is None:
            return fc
        trusted = self._trust.horizon_s(start.stamp_s, start.distance_m)
        self._trust.record(start.stamp_s, fc.time_from_stamp_s, fc.distance_ahead_m)
        # all of the horizon trusted: inf, as the message says
        return dataclasses.replace(fc, trusted_horizon_s=trusted if trusted < horizon_s(grid) else math.inf)

    def _forecast(self, grid: np.ndarray, start: ForecastStart) -> Forecast:
        stop = self._stop_at(start)
        f0 = self.last_traffic_factor = self._traffic_factor(start)
        if stop is not None:
            fc = self._forecast_from_stop(grid, start, *stop)
            if fc is not None:
                return fc
        route = self.route
        if f0 != 1.0:
            route = scaled_route(route, start.distance_m, f0, self.traffic_config, self._traffic.reference,
                                 horizon_s(grid))
        trace = self._run(start.distance_m, start.speed_mps, horizon_s(grid), start, route)
        return forecast_from_trace(self.source, self._with_load_clock(trace, 0.0, start), 0.0, grid, start)

    # A vehicle standing within STOP_SNAP_M of a scheduled stop is taken to be at that stop.
    STOP_SNAP_M = 30.0
    STANDING_MPS = 0.5

    def _stop_at(self, start: ForecastStart):
        if start.speed_mps > self.STANDING_MPS:
            return None
        d = np.asarray(self.route.distance_m, dtype=float)
        stops = np.flatnonzero((np.asarray(self.route.stop_duration_s, dtype=float) > 0.0)
                               & (np.abs(d - start.distance_m) <= self.STOP_SNAP_M))
        if len(stops) == 0:
            return None
        k = stops[np.argmin(np.abs(d[stops] - start.distance_m))]
        return float(d[k]), float(self.route.stop_duration_s[k])

    def _forecast_from_stop(self, grid, start: ForecastStart, stop_m: float, duration_s: float):
        """
        Standing at a scheduled stop: the rest of the stop, then on.
        The simulation is started just before the stop, so it stands for the whole stop; the part
        already stood (standstill_s) is cut.
        """
        elapsed = min(max(float(start.standstill_s), 0.0), duration_s) if math.isfinite(start.standstill_s) else 0.0
        if elapsed >= duration_s:
            return None
        approach_m = 1.0
        if stop_m < approach_m:
            return None
        trace = self._run(stop_m - approach_m, 0.0, horizon_s(grid) + duration_s + 60.0, start)
        t = np.asarray(trace.time_s, dtype=float) - float(trace.time_s[0])
        arrived = np.flatnonzero(np.asarray(trace.distance_m) >= stop_m - 0.01)
        if len(arrived) == 0:
            return None
        t_cut = t[arrived[0]] + elapsed
        standing = (t >= t[arrived[0]]) & (t < t[arrived[0]] + min(duration_s, 5.0))
        if not np.all(np.asarray(trace.speed_mps)[standing] < self.STANDING_MPS):
            return None     # this simulation does not stand at the stop: forecast as if moving off
        trace = self._with_load_clock(dataclasses.replace(trace, time_s=t), t_cut, start)
        return forecast_from_trace(self.source, trace, t_cut, grid, start)

    def _run(self, start_distance_m: float, start_speed_mps: float, duration_s: float, start: ForecastStart,
             route: Route | None = None):
        if self._simulate is None:
            self._simulate = _default_simulator()
            self._vehicle()
        try:
            trace = self._simulate(route or self.route, start_distance_m=float(start_distance_m),
                                   start_speed_mps=float(start_speed_mps), duration_s=float(duration_s),
                                   vehicle=self.vehicle, dt_s=self.dt_s,
                                   ambient_temp_degc=float(start.ambient_temp_degc))
        except ValueError as exc:     # the simulation's own input checks (VehicleError)
            raise ForecastError(f'the vehicle simulation refused the start: {exc}') from None
        if len(trace) == 0:
            raise ForecastError(f'the vehicle simulation returned no samples from {start_distance_m:.0f} m')
        t = np.asarray(trace.time_s, dtype=float)
        return dataclasses.replace(trace, time_s=t - t[0])


class OracleForecaster:
    """
    The recorded future of a trace (exact knowledge), on the same grid as MapForecaster.

    The start is located by ``start.time_s`` (time since the route's start, as VehicleState.time_s)
    or, when that is NaN, by the first sample at or past ``start.distance_m``.
    """

    source = 'oracle'

    def __init__(self, trace: VehicleTrace):
        if len(trace) < 1:
            raise ForecastError('the oracle needs a trace with at least one sample')
        self.trace = trace
        self._columns = TraceColumns(trace)

    def forecast(self, time_grid_s, start: ForecastStart) -> Forecast:
        grid = validate_grid(time_grid_s)
        if not math.isfinite(start.stamp_s):
            raise ForecastError(f'start.stamp_s is not finite ({start.stamp_s})')
        t = np.asarray(self.trace.time_s, dtype=float)
        if math.isfinite(start.time_s):
            t0 = float(start.time_s)
        elif math.isfinite(start.distance_m):
            k = int(np.searchsorted(np.asarray(self.trace.distance_m, dtype=float), start.distance_m, side='left'))
            t0 = float(t[min(k, len(t) - 1)])
        else:
            raise ForecastError('the oracle needs start.time_s or start.distance_m')
        if t0 < t[0] - 1e-9 or t0 > t[-1] + 1e-9:
            raise ForecastError(f'start.time_s {t0:.1f} s is outside the recorded trace [{t[0]:.1f}, {t[-1]:.1f}] s')
        k0 = int(np.clip(np.searchsorted(t, t0 - 1e-9, side='left'), 0, len(t) - 1))
        # The oracle knows the truth at the start too: position, speed and ambient from the trace.
        true_start = dataclasses.replace(start, confidence=1.0, distance_m=float(self.trace.distance_m[k0]),
                                         speed_mps=float(self.trace.speed_mps[k0]),
                                         ambient_temp_degc=float(self.trace.ambient_temp_degc[k0]), time_s=t0)
        return forecast_from_trace(self.source, self.trace, t0, grid, true_start, self._columns)
