"""
Map matching: GPS fixes (and vehicle speed) -> position along the route.

``MapMatcher`` is a linear Kalman filter on [distance along the route, speed, speed-sensor bias]:
the vehicle speed is measured between fixes (dead reckoning through dropouts), each GPS fix is
projected onto the route polyline on the WGS84 ellipsoid (geo.RouteGeometry) and enters as a
distance measurement. Candidates are searched in a window around the prediction, or globally with
branch hypotheses (a return trip passes every point twice) when there is no estimate; fixes off the
road or failing the chi-square gate are rejected.
The filter declares lock after ``lock_fixes`` accepted fixes and is lost after
``lost_after_rejections`` rejections or when its distance std exceeds ``lost_sigma_m``. Bad input is
rejected with a reason string, never raised after construction; a route that cannot be matched on
raises RouteGeometryError at construction. The filter and its choices: doc/predictor.md.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from aux_common.signals import Route
from aux_predictor.geo import GeoError, LocalProjection, route_polyline  # noqa: F401
from aux_predictor.geo import RouteGeometry, RouteGeometryError  # noqa: F401 - part of this module's API


UNINITIALISED = 'uninitialised'
LOST = 'lost'
ACQUIRING = 'acquiring'
LOCKED = 'locked'

# Measurement rows of the filter (H) and the identity, built once.
_H_DISTANCE = np.array([1.0, 0.0, 0.0])
_H_SPEED = np.array([0.0, 1.0, 1.0])
_H_STANDSTILL = np.array([0.0, 1.0, 0.0])
_EYE3 = np.eye(3)


@dataclasses.dataclass(frozen=True)
class MatcherConfig:
    """Tuning of the map matcher; all values estimates for a consumer GPS receiver on a truck."""

    gps_sigma_m: float = 5.0             # [m] per-axis std of a fix when the receiver gives no covariance
    speed_sigma_mps: float = 0.2         # [m/s] white-noise std of the vehicle-speed measurement
    speed_bias_sigma_mps: float = 0.8    # [m/s] initial std of the speed bias (3 % of 95 km/h)
    speed_bias_drift_mps: float = 0.005  # [m/s/sqrt(s)] random-walk intensity of the speed bias
    standstill_mps: float = 0.2          # [m/s] a speed reading below this means standing still
    accel_sigma_mps2: float = 0.5        # [m/s^2] process noise: white acceleration (truck accelerations < 1 m/s^2)
    gate_chi2: float = 16.0              # [-] innovation gate, 4 sigma on the along-route innovation
    max_cross_track_m: float = 30.0      # [m] a fix further than this from the road is not on the route
    window_m: float = 300.0              # [m] minimum half-width of the search window around the prediction
    window_sigmas: float = 6.0           # [-] window half-width in units of sigma_s when that is larger
    lock_fixes: int = 3                  # consecutive accepted fixes to declare lock
    lost_after_rejections: int = 8       # consecutive rejected fixes after which the estimate is lost
    reinit_after_rejections: int = 2     # ... while still acquiring (the first fix may have been an outlier)
    lost_sigma_m: float = 1000.0         # [m] sigma_s beyond which the estimate counts as lost
    confidence_sigma_m: float = 20.0     # [m] sigma_s at which the confidence has halved
    max_stamp_lag_s: float = 0.5         # [s] a measurement this much older than the filter time is rejected
    max_speed_age_s: float = 2.0         # [s] a speed reading older than this is not used to start or prune
    initial_speed_sigma_mps: float = 15.0  # [m/s] speed std at initialisation without a speed measurement
    max_speed_mps: float = 35.0          # [m/s] no truck goes faster (bounds a hypothesis' advance without speed)
    max_ambiguous_fixes: int = 60        # fixes after which unresolved branch hypotheses are dropped

    def __post_init__(self):
        for name in ('gps_sigma_m', 'speed_sigma_mps', 'speed_bias_sigma_mps', 'speed_bias_drift_mps',
                     'standstill_mps', 'accel_sigma_mps2', 'gate_chi2', 'max_cross_track_m',
                     'window_m', 'window_sigmas', 'lost_sigma_m', 'confidence_sigma_m',
                     'initial_speed_sigma_mps', 'max_speed_age_s', 'max_speed_mps'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'MatcherConfig.{name} must be finite and > 0, got {value}')
        if not (math.isfinite(self.max_stamp_lag_s) and self.max_stamp_lag_s >= 0.0):
            raise ValueError(f'MatcherConfig.max_stamp_lag_s must be finite and >= 0, got {self.max_stamp_lag_s}')
        for name in ('lock_fixes', 'lost_after_rejections', 'reinit_after_rejections', 'max_ambiguous_fixes'):
            if int(getattr(self, name)) < 1:
                raise ValueError(f'MatcherConfig.{name} must be >= 1, got {getattr(self, name)}')


@dataclasses.dataclass(frozen=True)
class FixResult:
    """The outcome of one GPS fix: accepted or rejected with the reason."""

    accepted: bool
    reason: str = ''                   # empty when accepted
    candidate_distance_m: float = math.nan
    cross_track_m: float = math.nan


@dataclasses.dataclass(frozen=True)
class MatchEstimate:
    """The matcher's estimate at a stamp (predicted forward from the last update)."""

    stamp_s: float
    distance_m: float                  # [m] along the route; NaN when uninitialised
    speed_mps: float                   # [m/s]
    sigma_m: float                     # [m] std of distance_m (inf when uninitialised)
    confidence: float                  # [-] 0..1
    state: str                         # UNINITIALISED, LOST, ACQUIRING or LOCKED
    age_of_last_fix_s: float           # [s] since the last accepted fix (inf if none)
    last_rejection: str                # reason of the last rejected fix ('' if none yet)


def window_choice(cand: list, cross: list, s_pred: float, max_cross_track_m: float) -> int:
    """
    The candidate a fix is matched to among a search window's segments (lists as project_window gives).

    Among the local minima of the distance to the road (each a branch of the road passing the fix)
    within max_cross_track_m, the one closest to the prediction s_pred; without one, the nearest
    point. Ties go to the first, as NumPy's argmin.
    """
    padded = [math.inf] + cross + [math.inf]
    near = [k for k, c in enumerate(cross) if c <= padded[k] and c <= padded[k + 2] and c <= max_cross_track_m]
    if near:
        return min(near, key=lambda k: abs(cand[k] - s_pred))
    return min(range(len(cross)), key=cross.__getitem__)


class MapMatcher:
    """
    Position along the route from GPS fixes and vehicle speed; see the module doc.

    Feed measurements in stamp order: ``update_speed(stamp_s, speed_mps)`` and
    ``update_fix(stamp_s, lat_deg, lon_deg, sigma_m=None)``; query ``estimate(stamp_s)``.
    """

    def __init__(self, route: Route, config: MatcherConfig | None = None):
        self.config = config or MatcherConfig()
        self.geometry = RouteGeometry(route)
        self._fq_dt, self._fq = math.nan, None
        self.reset()

    def reset(self) -> None:
        """Forget the estimate (keeps the route)."""
        self._x = np.zeros(3)
        self._p = np.diag([np.inf, np.inf, np.inf])
        self._t_s = -math.inf
        self._state = UNINITIALISED
        self._accepted_in_row = 0
        self._rejected_in_row = 0
        self._last_fix_stamp_s = -math.inf
        self._last_rejection = ''
        self._last_speed_mps = math.nan
        self._last_speed_stamp_s = -math.inf
        self._hyps: list[float] = []       # branch hypotheses (distance along the route) while ambiguous
        self._hyp_stamp_s = math.nan
        self._ambiguous_fixes = 0
        self.n_accepted = 0
        self.n_rejected = 0

    # -- Kalman filter -------------------------------------------------------------------------
    def _transition(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(F, Q) over dt; the last pair is kept (the steps are nearly all the same)."""
        if dt != self._fq_dt:
            f = np.array([[1.0, dt, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
            qa = self.config.accel_sigma_mps2 ** 2
            q = np.array([[qa * dt ** 3 / 3.0, qa * dt ** 2 / 2.0, 0.0],
                          [qa * dt ** 2 / 2.0, qa * dt, 0.0],
                          [0.0, 0.0, self.config.speed_bias_drift_mps ** 2 * dt]])
            self._fq_dt, self._fq = dt, (f, f.T, q)
        return self._fq

    def _predicted(self, stamp_s: float) -> tuple[np.ndarray, np.ndarray]:
        dt = max(0.0, stamp_s - self._t_s) if math.isfinite(self._t_s) else 0.0
        f, f_t, q = self._transition(dt)
        x = f @ self._x
        p = f @ self._p @ f_t + q
        x[0] = min(max(x[0], 0.0), self.geometry.length_m)
        x[1] = max(x[1], 0.0)
        return x, p

    def _advance(self, stamp_s: float) -> None:
        if self._state == UNINITIALISED:
            self._t_s = max(self._t_s, stamp_s)
            return
        if stamp_s > self._t_s:
            self._x, self._p = self._predicted(stamp_s)
            self._t_s = stamp_s
            if self._p[0, 0] > self.config.lost_sigma_m ** 2 and self._state != LOST:
                self._state = LOST
                self._accepted_in_row = 0

    def _update(self, z: float, h: np.ndarray, r: float) -> None:
        s = float(h @ self._p @ h) + r
        k = self._p @ h / s
        self._x = self._x + k * (z - float(h @ self._x))
        # Joseph form keeps P symmetric positive semi-definite.
        a = _EYE3 - k[:, None] * h          # np.outer(k, h), without its per-call cost
        self._p = a @ self._p @ a.T + r * (k[:, None] * k)
        self._x[0] = min(max(self._x[0], 0.0), self.geometry.length_m)
        self._x[1] = max(self._x[1], 0.0)

    def _stamp_problem(self, stamp_s: float) -> str:
        if not math.isfinite(stamp_s):
            return f'stamp_s is not finite ({stamp_s})'
        if math.isfinite(self._t_s) and stamp_s < self._t_s - self.config.max_stamp_lag_s:
            return f'stamp_s {stamp_s:.3f} s is older than the filter time {self._t_s:.3f} s'
        return ''

    # -- measurements ---------------------------------------------------------------------------
    def update_speed(self, stamp_s: float, speed_mps: float) -> bool:
        """A vehicle-speed measurement; returns False (and ignores it) when it is unusable."""
        stamp_s, speed_mps = float(stamp_s), float(speed_mps)
        if self._stamp_problem(stamp_s) or not math.isfinite(speed_mps) or speed_mps < -0.5:
            return False
        speed_mps = max(speed_mps, 0.0)
        self._last_speed_mps = speed_mps
        self._last_speed_stamp_s = stamp_s
        self._advance(stamp_s)
        if self._state != UNINITIALISED:  # also when lost: the dead-reckoned estimate is kept
            if speed_mps < self.config.standstill_mps:
                self._update(0.0, _H_STANDSTILL, (0.1 * self.config.standstill_mps) ** 2)
            else:
                self._update(speed_mps, _H_SPEED, self.config.speed_sigma_mps ** 2)
        return True

    def record_rejection(self, reason: str) -> FixResult:
        """Count a fix refused before it reached the matcher (e.g. the receiver reports no fix)."""
        return self._reject(reason)

    def _reject(self, reason: str, candidate: float = math.nan, cross: float = math.nan) -> FixResult:
        self.n_rejected += 1
        self._last_rejection = reason
        return FixResult(False, reason, candidate, cross)

    def update_fix(self, stamp_s: float, latitude_deg: float, longitude_deg: float,
                   sigma_m: float | None = None) -> FixResult:
        """One GPS fix; sigma_m is the per-axis std [m] if the receiver reports one (else the config's)."""
        cfg = self.config
        try:
            stamp_s, lat, lon = float(stamp_s), float(latitude_deg), float(longitude_deg)
        except (TypeError, ValueError):
            return self._reject(f'fix values are not numbers: {stamp_s!r}, {latitude_deg!r}, {longitude_deg!r}')
        problem = self._stamp_problem(stamp_s)
        if problem:
            return self._reject(problem)
        if not math.isfinite(lat) or not math.isfinite(lon):
            return self._reject(f'fix coordinates are not finite (latitude_deg={lat}, longitude_deg={lon})')
        if abs(lat) > 90.0 or abs(lon) > 180.0:
            return self._reject(f'fix coordinates out of range (latitude_deg={lat}, longitude_deg={lon})')
        sigma = cfg.gps_sigma_m if sigma_m is None or not math.isfinite(sigma_m) or sigma_m <= 0 \
            else float(sigma_m)
        r = sigma ** 2
        self._advance(stamp_s)

        if self._state in (UNINITIALISED, LOST):
            return self._initialise(stamp_s, lat, lon, r)
        if len(self._hyps) > 1:
            result = self._prune_hypotheses(stamp_s, lat, lon, r)
            if result is not None:
                return result

        s_pred, p_ss = float(self._x[0]), float(self._p[0, 0])
        half = max(cfg.window_m, cfg.window_sigmas * math.sqrt(p_ss))
        i0, i1 = self.geometry.segment_range(s_pred - half, s_pred + half)
        cand, cross = self.geometry.project_window(lat, lon, i0, i1)
        best = window_choice(cand, cross, s_pred, cfg.max_cross_track_m)
        z, d_cross = cand[best], cross[best]
        r_s = r * float(self.geometry.stretch[i0 + best]) ** 2      # along-route noise in route metres
        s_innov = p_ss + r_s
        innov2 = (z - s_pred) ** 2 / s_innov
        if d_cross > cfg.max_cross_track_m or innov2 > cfg.gate_chi2:
            if d_cross > cfg.max_cross_track_m:
                reason = (f'fix is {d_cross:.0f} m from the road near the predicted position '
                          f'(limit {cfg.max_cross_track_m:.0f} m)')
            else:
                reason = (f'fix innovation {z - s_pred:+.0f} m along the route fails the gate '
                          f'({math.sqrt(innov2):.1f} sigma > {math.sqrt(cfg.gate_chi2):.1f})')
            self._rejected_in_row += 1
            self._accepted_in_row = 0
            limit = cfg.reinit_after_rejections if self._state == ACQUIRING else cfg.lost_after_rejections
            if self._rejected_in_row >= limit:
                self._state = LOST
            return self._reject(reason, z, d_cross)
        self._update(z, _H_DISTANCE, r_s)
        return self._accept(stamp_s, z, d_cross)

    def _accept(self, stamp_s: float, z: float, cross: float) -> FixResult:
        self._rejected_in_row = 0
        self._accepted_in_row += 1
        if self._accepted_in_row >= self.config.lock_fixes and len(self._hyps) <= 1:
            self._state = LOCKED
        self._last_fix_stamp_s = stamp_s
        self.n_accepted += 1
        return FixResult(True, '', z, cross)

    def _branches(self, lat: float, lon: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """
        Every branch of the road passing the fix within max_cross_track_m: (s, cross, stretch).
        Nearest first; local minima of the distance within 50 m of route of each other are merged.
        """
        cand, cross = self.geometry.project(lat, lon)
        padded = np.concatenate([[np.inf], cross, [np.inf]])
        idx = np.flatnonzero((cross <= padded[:-2]) & (cross <= padded[2:])
                             & (cross <= self.config.max_cross_track_m))
        idx = idx[np.argsort(cross[idx])]
        kept: list[int] = []
        for i in idx:
            if all(abs(cand[i] - cand[j]) > 50.0 for j in kept):
                kept.append(int(i))
        kept_arr = np.array(kept, dtype=int)
        return cand[kept_arr], cross[kept_arr], self.geometry.stretch[kept_arr]

    def _recent_speed(self, stamp_s: float) -> float:
        """The last speed reading if it is recent, else NaN."""
        if stamp_s - self._last_speed_stamp_s <= self.config.max_speed_age_s:
            return self._last_speed_mps
        return math.nan

    def _init_filter(self, stamp_s: float, z: float, r_s: float) -> None:
        cfg = self.config
        if self.n_accepted > 0 and math.isfinite(self._p[2, 2]):
            b, pb = float(self._x[2]), float(self._p[2, 2])   # re-initialising: keep the learnt bias
        else:
            b, pb = 0.0, cfg.speed_bias_sigma_mps ** 2
        speed = self._recent_speed(stamp_s)
        if math.isfinite(speed):
            # v = reading - b: v and b are correlated through the reading.
            v, pv, pvb = speed - b, cfg.speed_sigma_mps ** 2 + pb, -pb
        else:
            v, pv, pvb = 0.0, cfg.initial_speed_sigma_mps ** 2, 0.0
        self._x = np.array([z, max(v, 0.0), b])
        self._p = np.array([[r_s, 0.0, 0.0], [0.0, pv, pvb], [0.0, pvb, pb]])
        self._t_s = stamp_s
        self._state = ACQUIRING
        self._accepted_in_row = 0

    def _initialise(self, stamp_s: float, lat: float, lon: float, r: float) -> FixResult:
        s_b, cross_b, stretch_b = self._branches(lat, lon)
        if len(s_b) == 0:
            cand, cross = self.geometry.project(lat, lon)
            best = int(np.argmin(cross))
            return self._reject(f'fix is {cross[best]:.0f} m from the route (nearest point at '
                                f'{cand[best]:.0f} m along it; limit {self.config.max_cross_track_m:.0f} m)',
                                float(cand[best]), float(cross[best]))
        # The road may pass here more than once (a return trip on the other carriageway): keep every
        # branch as a hypothesis until the motion along the route tells them apart.
        self._hyps = [float(x) for x in s_b] if len(s_b) > 1 else []
        self._hyp_stamp_s = stamp_s
        self._ambiguous_fixes = 0
        self._init_filter(stamp_s, float(s_b[0]), r * float(stretch_b[0]) ** 2)
        return self._accept(stamp_s, float(s_b[0]), float(cross_b[0]))

    def _prune_hypotheses(self, stamp_s: float, lat: float, lon: float, r: float) -> FixResult | None:
        """
        Advance each branch hypothesis to this fix; drop those the motion rules out.
        Returns a result when the fix was used to re-initialise, else None (the fix goes on to the
        filter).
        """
        cfg = self.config
        dt = max(stamp_s - self._hyp_stamp_s, 0.0)
        s_b, _, stretch_b = self._branches(lat, lon)
        self._ambiguous_fixes += 1
        if len(s_b) == 0:
            return None                   # an outlier: the filter's gate will say so
        noise = 4.0 * math.sqrt(2.0 * r) * float(np.max(stretch_b))
        v = self._recent_speed(stamp_s)
        if math.isfinite(v):
            lo = hi = v * dt
            slack = noise + (2.0 + 0.05 * v) * dt
        else:
            lo, hi, slack = -2.0 * dt, cfg.max_speed_mps * dt, noise
        survivors: list[float] = []
        for h in self._hyps:
            adv = s_b - h
            ok = (adv >= lo - slack) & (adv <= hi + slack)
            if ok.any():
                c = float(s_b[ok][np.argmin(np.abs(adv[ok] - 0.5 * (lo + hi)))])
                if all(abs(c - x) > 50.0 for x in survivors):
                    survivors.append(c)
        self._hyp_stamp_s = stamp_s
        if not survivors:
            return self._initialise(stamp_s, lat, lon, r)
        s_kf = float(self._x[0])
        on_survivor = min(abs(s_kf - x) for x in survivors) <= max(cfg.window_m, slack)
        if len(survivors) == 1 or self._ambiguous_fixes >= cfg.max_ambiguous_fixes:
            self._hyps = []
        else:
            self._hyps = survivors
        if not on_survivor:
            best = survivors[0]
            k = int(np.argmin(np.abs(s_b - best)))
            self._init_filter(stamp_s, best, r * float(stretch_b[k]) ** 2)
            return self._accept(stamp_s, best, math.nan)
        return None

    # -- queries --------------------------------------------------------------------------------
    @property
    def state(self) -> str:
        return self._state

    def estimate(self, stamp_s: float | None = None) -> MatchEstimate:
        """The estimate at stamp_s (default: the filter time), predicted forward without changing the filter."""
        t = self._t_s if stamp_s is None or not math.isfinite(float(stamp_s)) else float(stamp_s)
        age = t - self._last_fix_stamp_s if math.isfinite(self._last_fix_stamp_s) else math.inf
        if self._state == UNINITIALISED:
            return MatchEstimate(t, math.nan, math.nan, math.inf, 0.0, self._state, age, self._last_rejection)
        x, p = self._predicted(t) if t > self._t_s else (self._x.copy(), self._p.copy())
        sigma = math.sqrt(max(float(p[0, 0]), 0.0))
        trust = {LOCKED: 1.0, ACQUIRING: 0.5}.get(self._state, 0.0) / max(1, len(self._hyps))
        confidence = trust / (1.0 + (sigma / self.config.confidence_sigma_m) ** 2)
        return MatchEstimate(t, float(x[0]), float(x[1]), sigma, confidence, self._state, age,
                             self._last_rejection)
