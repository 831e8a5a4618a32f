"""
The predictor: digital map + map matching + forecast, with input checks and a diagnostic status.

Pure Python (no rclpy); the ROS node is a thin shell that converts messages and calls:

    p = Predictor(PredictorConfig(mode='map'))
    p.set_route(route)                    # or p.set_route_profile(...) with RouteProfile.msg's arrays
    p.update_vehicle_state(stamp_s, speed_mps, ambient_temp_degc, time_s,   # VehicleState.msg
                           acceleration_mps2=..., grade=..., gear=..., drive_power_w=...,
                           fuel_injected=..., retarder_power_w=...)      # optional: the mass estimate
    p.update_fix(stamp_s, lat, lon, status, position_covariance, covariance_type)  # NavSatFix
    fc = p.predict(stamp_s, time_grid_s)  # Forecast or None (then p.status().last_error says why)
    st = p.status(stamp_s)                # level / message / key_values for /diagnostics

Nothing here raises on bad data: a bad route, fix or state is refused, the reason recorded in
``status().last_error`` / ``last_rejection``, and the previous good route and estimate kept.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Callable

import numpy as np

from aux_common.interfaces import Forecast, ForecastError, ForecastStart
from aux_common.road_bag import route_from_profile, RouteProfileError  # noqa: F401 - part of the API
from aux_common.signals import Route, VehicleTrace
from aux_predictor.forecast import MapForecaster, OracleForecaster
from aux_predictor.map_matching import FixResult, MapMatcher, MatcherConfig, RouteGeometryError, UNINITIALISED
from aux_predictor.mass_estimation import MassConfig, MassEstimate, MassEstimator
from aux_predictor.traffic import TrafficConfig, TrustConfig

# diagnostic_msgs/DiagnosticStatus levels.
OK, WARN, ERROR = 0, 1, 2

# sensor_msgs/NavSatStatus.STATUS_NO_FIX and NavSatFix.COVARIANCE_TYPE_UNKNOWN.
NAVSAT_STATUS_NO_FIX = -1
COVARIANCE_TYPE_UNKNOWN = 0

MODES = ('map', 'oracle')

# [m/s] below this the vehicle counts as standing (for the time already stood at a stop); estimate.
STANDING_MPS = 0.1


@dataclasses.dataclass(frozen=True)
class PredictorConfig:
    """Predictor settings (the node reads them from parameters)."""

    mode: str = 'map'                     # 'map' (GPS + digital map) or 'oracle' (recorded future)
    sim_dt_s: float = 1.0                 # [s] step of the forecast's vehicle simulation
    default_ambient_temp_degc: float = 20.0   # [degC] until a vehicle state reports one (estimate)
    max_fix_age_s: float = 30.0           # [s] status WARN when the last accepted fix is older
    min_confidence: float = 0.3           # [-] status WARN below this matching confidence
    max_state_age_s: float = 5.0          # [s] a vehicle speed older than this is not used as the start speed
    matcher: MatcherConfig = dataclasses.field(default_factory=MatcherConfig)
    traffic: TrafficConfig = dataclasses.field(default_factory=TrafficConfig)
    trust: TrustConfig = dataclasses.field(default_factory=TrustConfig)
    # estimate the gross mass online from speed and drive power and forecast with it once trusted
    # (doc/predictor.md, section 9); false: always the assumed vehicle's mass, as before
    estimate_mass: bool = True
    mass: MassConfig = dataclasses.field(default_factory=MassConfig)

    def __post_init__(self):
        if self.mode not in MODES:
            raise ValueError(f'PredictorConfig.mode must be one of {MODES}, got {self.mode!r}')
        if not isinstance(self.estimate_mass, bool):
            raise ValueError(f'PredictorConfig.estimate_mass must be true or false, got {self.estimate_mass!r}')
        for name in ('sim_dt_s', 'max_fix_age_s', 'max_state_age_s'):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ValueError(f'PredictorConfig.{name} must be finite and > 0, got {getattr(self, name)}')
        if not (0.0 <= self.min_confidence <= 1.0):
            raise ValueError(f'PredictorConfig.min_confidence must be in [0, 1], got {self.min_confidence}')


# The nested settings groups and their flat-name prefixes ('matcher.gps_sigma_m', 'traffic.decay_tau_s', ...).
_GROUPS = {'matcher': MatcherConfig, 'traffic': TrafficConfig, 'trust': TrustConfig, 'mass': MassConfig}


def _convert(value, kind):
    if kind in (bool, 'bool'):
        if not isinstance(value, bool):
            raise ValueError(f'must be true or false, got {value!r}')
        return value
    return int(value) if kind in (int, 'int') else float(value)


def config_from_parameters(params: dict) -> PredictorConfig:
    """
    A PredictorConfig from flat parameter names as a ROS node holds them.

    Names as 'mode', 'sim_dt_s', 'matcher.gps_sigma_m', 'traffic.decay_tau_s', 'trust.error_m', ...;
    missing names keep their defaults. Raises ValueError naming an unknown parameter or a bad value.
    """
    top = {f.name for f in dataclasses.fields(PredictorConfig)} - set(_GROUPS)
    fields = {group: {f.name: f.type for f in dataclasses.fields(cls)} for group, cls in _GROUPS.items()}
    top_values = {}
    group_values = {group: {} for group in _GROUPS}
    for key, value in params.items():
        group, _, name = key.partition('.')
        if key in top:
            top_values[key] = value
        elif group in fields and name in fields[group]:
            try:
                group_values[group][name] = _convert(value, fields[group][name])
            except (TypeError, ValueError) as exc:
                raise ValueError(f'predictor parameter {key}: {exc}') from None
        else:
            raise ValueError(f'unknown predictor parameter {key!r}')
    for key in ('sim_dt_s', 'default_ambient_temp_degc', 'max_fix_age_s', 'min_confidence', 'max_state_age_s'):
        if key in top_values:
            top_values[key] = float(top_values[key])
    return PredictorConfig(**{group: cls(**group_values[group]) for group, cls in _GROUPS.items()}, **top_values)


def parameter_defaults() -> dict:
    """Every parameter config_from_parameters accepts, with its default (for declaring them)."""
    cfg = PredictorConfig()
    out = {f.name: getattr(cfg, f.name) for f in dataclasses.fields(cfg) if f.name not in _GROUPS}
    for group in _GROUPS:
        sub = getattr(cfg, group)
        out.update({f'{group}.{f.name}': getattr(sub, f.name) for f in dataclasses.fields(sub)})
    return out


@dataclasses.dataclass(frozen=True)
class PredictorStatus:
    """What /diagnostics shows: a level (OK/WARN/ERROR), a one-line message and key values."""

    level: int
    message: str
    mode: str
    route_name: str
    matcher_state: str
    distance_m: float
    sigma_m: float
    confidence: float
    age_of_last_fix_s: float
    fixes_accepted: int
    fixes_rejected: int
    last_rejection: str
    last_error: str
    mass: MassEstimate | None = None     # the online mass estimate (None: not estimated)
    mass_in_use_kg: float = math.nan     # [kg] the mass the map forecast simulates with (NaN: the vehicle's)
    mass_last_rejection: str = ''        # why the last refused vehicle state was not a mass sample

    def key_values(self) -> list[tuple[str, str]]:
        """(key, value) string pairs for diagnostic_msgs/KeyValue."""
        mass = [] if self.mass is None else [
            ('mass_kg', f'{self.mass.mass_kg:.0f}'), ('mass_std_kg', f'{self.mass.std_kg:.0f}'),
            ('mass_samples', str(self.mass.n_samples)), ('mass_trusted', str(self.mass.trusted).lower()),
            ('mass_in_use_kg', f'{self.mass_in_use_kg:.0f}'), ('mass_last_rejection', self.mass_last_rejection)]
        return [('mode', self.mode), ('route', self.route_name), ('matcher_state', self.matcher_state),
                ('distance_m', f'{self.distance_m:.1f}'), ('sigma_m', f'{self.sigma_m:.1f}'),
                ('confidence', f'{self.confidence:.3f}'), ('age_of_last_fix_s', f'{self.age_of_last_fix_s:.1f}'),
                ('fixes_accepted', str(self.fixes_accepted)), ('fixes_rejected', str(self.fixes_rejected)),
                ('last_rejection', self.last_rejection), ('last_error', self.last_error)] + mass


class Predictor:
    """Map + matching + forecast; see the module doc for the call sequence."""

    def __init__(self, config: PredictorConfig | None = None, route: Route | None = None, vehicle=None,
                 simulate: Callable[..., VehicleTrace] | None = None, oracle_trace: VehicleTrace | None = None):
        self.config = config or PredictorConfig()
        self.vehicle = vehicle
        self._simulate = simulate
        self.route: Route | None = None
        self.matcher: MapMatcher | None = None
        self._forecaster = None
        self._oracle: OracleForecaster | None = None
        self.last_error = ''
        self._speed = (math.nan, math.nan)          # (stamp_s, speed_mps)
        self._route_time = (math.nan, math.nan)     # (stamp_s, time_s since the route's start)
        self._ambient_degc = self.config.default_ambient_temp_degc
        self._standing_since_s = math.nan           # stamp at which the vehicle stopped (NaN: moving)
        self._mass: MassEstimator | None = None     # built at the first mass sample
        self.mass_last_rejection = ''
        if route is not None:
            self.set_route(route)
        if oracle_trace is not None:
            self.set_oracle_trace(oracle_trace)

    # -- inputs ---------------------------------------------------------------------------------
    def _error(self, message: str) -> bool:
        self.last_error = message
        return False

    def set_route(self, route: Route) -> bool:
        """Use this route as the digital map; on a bad route keep the previous one and return False."""
        try:
            matcher = MapMatcher(route, self.config.matcher)
        except RouteGeometryError as exc:
            return self._error(f'route refused: {exc}')
        if self.route is not None and self.route.name == route.name and self.matcher is not None \
                and np.array_equal(self.route.distance_m, route.distance_m):
            # The same map again (latched topic re-delivered): keep the estimate.
            matcher = self.matcher
        self.route, self.matcher = route, matcher
        self._forecaster = MapForecaster(route, self.vehicle, self.config.sim_dt_s, self._simulate,
                                         traffic=self.config.traffic, trust=self.config.trust)
        return True

    def set_route_profile(self, name: str, distance_m, altitude_m, grade, speed_limit_mps, stop_duration_s,
                          latitude_deg=(), longitude_deg=()) -> bool:
        """set_route from RouteProfile.msg's fields."""
        try:
            route = route_from_profile(name, distance_m, altitude_m, grade, speed_limit_mps, stop_duration_s,
                                       latitude_deg, longitude_deg)
        except RouteProfileError as exc:
            return self._error(f'route refused: {exc}')
        return self.set_route(route)

    def set_oracle_trace(self, trace: VehicleTrace) -> bool:
        """The recorded trace the oracle mode reads its future from."""
        try:
            self._oracle = OracleForecaster(trace)
        except ForecastError as exc:
            return self._error(f'oracle trace refused: {exc}')
        return True

    def update_vehicle_state(self, stamp_s: float, speed_mps: float, ambient_temp_degc: float = math.nan,
                             time_s: float = math.nan, *, acceleration_mps2=None, grade=None, gear=None,
                             drive_power_w=None, fuel_injected=None, retarder_power_w=None) -> bool:
        """
        A VehicleState: speed for dead reckoning and as the forecast's start speed; ambient; route time.

        With drive_power_w (and the other keyword fields of VehicleState.msg) the state is also a
        sample of the online mass estimate (estimate_mass); a sample that is bad input is refused
        with the reason in status().mass_last_rejection and does not make the state refused. The
        estimate works on speed changes, so acceleration_mps2 is accepted but not used.
        """
        stamp_s, speed_mps = float(stamp_s), float(speed_mps)
        if not math.isfinite(stamp_s):
            return self._error(f'vehicle state refused: stamp_s is not finite ({stamp_s})')
        if math.isfinite(float(ambient_temp_degc)) and -60.0 <= float(ambient_temp_degc) <= 70.0:
            self._ambient_degc = float(ambient_temp_degc)
        if math.isfinite(float(time_s)):
            self._route_time = (stamp_s, float(time_s))
        if not (math.isfinite(speed_mps) and speed_mps >= -0.5):
            return self._error(f'vehicle state refused: speed_mps {speed_mps} is not a speed')
        self._speed = (stamp_s, max(speed_mps, 0.0))
        if speed_mps >= STANDING_MPS:
            self._standing_since_s = math.nan
        elif not math.isfinite(self._standing_since_s):
            self._standing_since_s = stamp_s
        if self.matcher is not None:
            self.matcher.update_speed(stamp_s, speed_mps)
        if drive_power_w is not None and self.config.estimate_mass and self.config.mode == 'map':
            reason = self._mass_estimator().update(
                stamp_s, speed_mps, grade, gear, drive_power_w,
                True if fuel_injected is None else bool(fuel_injected),
                0.0 if retarder_power_w is None else retarder_power_w)
            if reason.startswith('mass sample refused'):
                self.mass_last_rejection = reason
        return True

    def _mass_estimator(self) -> MassEstimator:
        if self._mass is None:
            vehicle = self.vehicle
            if vehicle is None:
                from aux_truck.vehicle import load_vehicle    # the forecast's default vehicle
                vehicle = load_vehicle()
            self._mass = MassEstimator(vehicle, config=self.config.mass)
        return self._mass

    def mass_estimate(self) -> MassEstimate | None:
        """The online mass estimate (None before the first mass sample or with estimate_mass off)."""
        return None if self._mass is None else self._mass.estimate()

    def _mass_for_forecast(self) -> float | None:
        est = self.mass_estimate()
        return None if est is None else est.mass_for_forecast_kg

    def update_fix(self, stamp_s: float, latitude_deg: float, longitude_deg: float,
                   status: int = 0, position_covariance=None,
                   covariance_type: int = COVARIANCE_TYPE_UNKNOWN) -> FixResult:
        """A NavSatFix: status.status, position_covariance (9, ENU row-major) and its type as the message has them."""
        if self.matcher is None:
            self.last_error = 'fix ignored: no route yet'
            return FixResult(False, 'no route yet')
        if int(status) <= NAVSAT_STATUS_NO_FIX:
            return self.matcher.record_rejection(f'receiver reports no fix (status {int(status)})')
        sigma = None
        if covariance_type != COVARIANCE_TYPE_UNKNOWN and position_covariance is not None:
            cov = np.asarray(position_covariance, dtype=float).ravel()
            if cov.size == 9 and np.all(np.isfinite(cov[[0, 4]])) and cov[0] > 0 and cov[4] > 0:
                sigma = math.sqrt(0.5 * (cov[0] + cov[4]))
        return self.matcher.update_fix(stamp_s, latitude_deg, longitude_deg, sigma)

    # -- outputs --------------------------------------------------------------------------------
    def _start(self, stamp_s: float) -> ForecastStart | None:
        est = self.matcher.estimate(stamp_s)
        if est.state == UNINITIALISED:
            self.last_error = 'no prediction: no position on the route yet'
            return None
        t_speed, v_speed = self._speed
        if math.isfinite(t_speed) and abs(stamp_s - t_speed) <= self.config.max_state_age_s:
            speed = v_speed
        else:
            speed = est.speed_mps
        t_stamp, t_route = self._route_time
        time_s = t_route + (stamp_s - t_stamp) if math.isfinite(t_stamp) else math.nan
        standstill = stamp_s - self._standing_since_s if math.isfinite(self._standing_since_s) else 0.0
        return ForecastStart(stamp_s=stamp_s, distance_m=est.distance_m, speed_mps=max(speed, 0.0),
                             ambient_temp_degc=self._ambient_degc, time_s=time_s, confidence=est.confidence,
                             standstill_s=max(standstill, 0.0))

    def predict(self, stamp_s: float, time_grid_s) -> Forecast | None:
        """The forecast from stamp_s on the grid, or None (reason in status().last_error)."""
        stamp_s = float(stamp_s)
        if not math.isfinite(stamp_s):
            self.last_error = f'no prediction: stamp_s is not finite ({stamp_s})'
            return None
        try:
            if self.config.mode == 'oracle':
                if self._oracle is None:
                    self.last_error = 'no prediction: oracle mode without a recorded trace'
                    return None
                t_stamp, t_route = self._route_time
                time_s = t_route + (stamp_s - t_stamp) if math.isfinite(t_stamp) else math.nan
                if not math.isfinite(time_s):
                    self.last_error = 'no prediction: oracle mode needs a vehicle state with time_s'
                    return None
                fc = self._oracle.forecast(time_grid_s, ForecastStart(stamp_s, math.nan, math.nan,
                                                                      self._ambient_degc, time_s))
                return _cut_at_trace_end(fc, float(self._oracle.trace.time_s[-1]) - time_s)
            if self.matcher is None:
                self.last_error = 'no prediction: no route yet'
                return None
            start = self._start(stamp_s)
            if start is None:
                return None
            if self.config.estimate_mass:
                self._forecaster.set_mass_kg(self._mass_for_forecast())
            return self._forecaster.forecast(time_grid_s, start)
        except ForecastError as exc:
            self.last_error = f'no prediction: {exc}'
            return None

    def status(self, stamp_s: float | None = None) -> PredictorStatus:
        """The diagnostic status at stamp_s (default: the matcher's time)."""
        cfg = self.config
        if self.matcher is None:
            msg = 'no route' if not self.last_error else self.last_error
            level = OK if cfg.mode == 'oracle' and self._oracle is not None else ERROR
            return PredictorStatus(level, msg, cfg.mode, '', UNINITIALISED, math.nan, math.inf, 0.0, math.inf,
                                   0, 0, '', self.last_error)
        est = self.matcher.estimate(stamp_s)
        if cfg.mode == 'oracle':
            level, msg = (OK, 'oracle: recorded future') if self._oracle is not None \
                else (ERROR, 'oracle mode without a recorded trace')
        elif est.state == UNINITIALISED:
            level, msg = WARN, 'waiting for a GPS fix on the route'
        elif est.age_of_last_fix_s > cfg.max_fix_age_s:
            level, msg = WARN, f'last GPS fix {est.age_of_last_fix_s:.0f} s old: dead reckoning'
        elif est.confidence < cfg.min_confidence:
            level, msg = WARN, f'low matching confidence {est.confidence:.2f} ({est.state})'
        else:
            level, msg = OK, f'{est.state} at {est.distance_m:.0f} m'
        in_use = self._mass_for_forecast() if cfg.estimate_mass else None
        return PredictorStatus(level, msg, cfg.mode, self.route.name, est.state, est.distance_m, est.sigma_m,
                               est.confidence, est.age_of_last_fix_s, self.matcher.n_accepted,
                               self.matcher.n_rejected, est.last_rejection, self.last_error,
                               self.mass_estimate(), math.nan if in_use is None else in_use,
                               self.mass_last_rejection)


def _cut_at_trace_end(fc: Forecast, left_s: float) -> Forecast:
    """
    The oracle's forecast without the samples past the recorded trace's end (left_s ahead of the stamp).

    The forecaster holds the last sample there; cut, the message is shorter than the controller's horizon,
    which tells the controller that the route ends (aux_common.messages.prediction), as the in-process
    closed loop's oracle marks it. At least two samples are kept (the message's least).
    """
    grid = np.asarray(fc.time_from_stamp_s, dtype=float)
    n = max(int(np.count_nonzero(grid <= left_s + 1e-9)), 2)
    if n >= grid.size:
        return fc
    cut = {f.name: getattr(fc, f.name)[:n] for f in dataclasses.fields(fc)
           if isinstance(getattr(fc, f.name), np.ndarray) and getattr(fc, f.name).shape[:1] == grid.shape}
    return dataclasses.replace(fc, **cut)
