"""Evaluation of the predictor: map-matching error and forecast error against what then happened.

GPS fixes are synthesised from a known trajectory (seeded RNG): the true position on the route's
polyline (geo.position_at_distance, the same geometry the road bags use) plus Gaussian noise per
axis, a share of outliers displaced 50-500 m in a random direction, and one dropout; the vehicle
speed fed to the matcher carries a 1 % scale error (a wheel-speed sensor's tyre-radius error,
estimate) so that dead reckoning through the dropout is not flattered.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from aux_plant.trace import Route
from aux_predictor.geo import LocalProjection, position_at_distance, route_polyline
from aux_predictor.map_matching import MapMatcher, MatcherConfig


@dataclasses.dataclass(frozen=True)
class GpsScenario:
    """How the synthetic GPS fixes are degraded."""

    rate_hz: float = 1.0                 # [Hz] fix rate (consumer receivers: 1-10 Hz)
    noise_sigma_m: float = 5.0           # [m] per-axis Gaussian noise
    outlier_share: float = 0.01          # [-] share of fixes that are outliers
    outlier_range_m: tuple[float, float] = (50.0, 500.0)  # [m] outlier displacement, uniform
    dropout_start_s: float = math.nan    # [s] start of the dropout (NaN: none)
    dropout_duration_s: float = 30.0     # [s]
    speed_scale_error: float = 0.01      # [-] relative error of the speed fed to the matcher
    speed_rate_hz: float = 10.0          # [Hz] rate of vehicle-speed measurements


@dataclasses.dataclass(frozen=True)
class GpsFixes:
    stamp_s: np.ndarray
    latitude_deg: np.ndarray
    longitude_deg: np.ndarray
    true_distance_m: np.ndarray
    is_outlier: np.ndarray


def synthesize_fixes(route: Route, time_s: np.ndarray, distance_m: np.ndarray, scenario: GpsScenario,
                     rng: np.random.Generator) -> GpsFixes:
    """GPS fixes along a trajectory (time_s, distance_m) degraded as the scenario says."""
    time_s = np.asarray(time_s, dtype=float)
    stamps = np.arange(time_s[0], time_s[-1] + 1e-9, 1.0 / scenario.rate_hz)
    if math.isfinite(scenario.dropout_start_s):
        stamps = stamps[~((stamps >= scenario.dropout_start_s)
                          & (stamps < scenario.dropout_start_s + scenario.dropout_duration_s))]
    s_true = np.interp(stamps, time_s, distance_m)
    polyline = route_polyline(route)
    lat, lon = position_at_distance(route, s_true, polyline=polyline)
    proj = LocalProjection.about(*polyline)
    east, north = proj.to_local(lat, lon)
    east = east + rng.normal(0.0, scenario.noise_sigma_m, size=len(stamps))
    north = north + rng.normal(0.0, scenario.noise_sigma_m, size=len(stamps))
    outlier = rng.random(len(stamps)) < scenario.outlier_share
    r = rng.uniform(*scenario.outlier_range_m, size=len(stamps))
    a = rng.uniform(0.0, 2 * np.pi, size=len(stamps))
    east = np.where(outlier, east + r * np.cos(a), east)
    north = np.where(outlier, north + r * np.sin(a), north)
    lat_f, lon_f = proj.to_wgs84(east, north)
    return GpsFixes(stamps, lat_f, lon_f, s_true, outlier)


@dataclasses.dataclass(frozen=True)
class MatchingRun:
    """Estimate against truth on the fix-rate grid (including the dropout, where the filter dead-reckons)."""

    stamp_s: np.ndarray
    true_distance_m: np.ndarray
    estimate_m: np.ndarray
    confidence: np.ndarray
    n_accepted: int
    n_rejected: int
    n_outliers: int
    n_outliers_accepted: int


def run_matching(route: Route, time_s: np.ndarray, distance_m: np.ndarray, speed_mps: np.ndarray,
                 scenario: GpsScenario, seed: int = 0, config: MatcherConfig | None = None) -> MatchingRun:
    """Feed the matcher synthetic fixes and speeds in stamp order; sample its estimate at 1 Hz."""
    rng = np.random.default_rng(seed)
    fixes = synthesize_fixes(route, time_s, distance_m, scenario, rng)
    matcher = MapMatcher(route, config)
    speed_t = np.arange(time_s[0], time_s[-1] + 1e-9, 1.0 / scenario.speed_rate_hz)
    speed_v = np.interp(speed_t, time_s, speed_mps) * (1.0 + scenario.speed_scale_error)
    grid = np.arange(time_s[0], time_s[-1] + 1e-9, 1.0)
    # One merged event stream: (stamp, kind, index); kind 0 = speed, 1 = fix, 2 = sample the estimate.
    events = np.concatenate([
        np.column_stack([speed_t, np.zeros_like(speed_t), np.arange(len(speed_t))]),
        np.column_stack([fixes.stamp_s, np.ones_like(fixes.stamp_s), np.arange(len(fixes.stamp_s))]),
        np.column_stack([grid, np.full_like(grid, 2.0), np.arange(len(grid))]),
    ])
    events = events[np.lexsort((events[:, 1], events[:, 0]))]
    est = np.full(len(grid), np.nan)
    conf = np.zeros(len(grid))
    outliers_accepted = 0
    for stamp, kind, idx in events:
        i = int(idx)
        if kind == 0:
            matcher.update_speed(stamp, speed_v[i])
        elif kind == 1:
            res = matcher.update_fix(stamp, fixes.latitude_deg[i], fixes.longitude_deg[i])
            outliers_accepted += int(res.accepted and fixes.is_outlier[i])
        else:
            e = matcher.estimate(stamp)
            est[i], conf[i] = e.distance_m, e.confidence
    return MatchingRun(grid, np.interp(grid, time_s, distance_m), est, conf, matcher.n_accepted,
                       matcher.n_rejected, int(fixes.is_outlier.sum()), outliers_accepted)


def matching_figures(run: MatchingRun, scenario: GpsScenario, error_bound_m: float = 20.0,
                     settle_s: float = 10.0) -> dict[str, float]:
    """p95 / max of |along-route error| (after settle_s from the start), error at the end of the
    dropout, and the recovery time: from the end of the dropout until the error is below
    error_bound_m and stays there for 10 s (0 when it never left)."""
    err = np.abs(run.estimate_m - run.true_distance_m)
    t = run.stamp_s
    valid = (t >= t[0] + settle_s) & np.isfinite(err)
    fig = {
        'p95_error_m': float(np.percentile(err[valid], 95)),
        'max_error_m': float(np.max(err[valid])),
        'rms_error_m': float(np.sqrt(np.mean(err[valid] ** 2))),
        'outliers': run.n_outliers,
        'outliers_accepted': run.n_outliers_accepted,
    }
    if math.isfinite(scenario.dropout_start_s):
        t_end = scenario.dropout_start_s + scenario.dropout_duration_s
        in_drop = (t >= scenario.dropout_start_s) & (t < t_end)
        fig['max_error_in_dropout_m'] = float(np.max(err[in_drop])) if in_drop.any() else math.nan
        after = t >= t_end
        bad = after & (err >= error_bound_m)
        if not bad.any():
            fig['recovery_s'] = 0.0
        else:
            # Recovered at the first time after the dropout from which 10 s stay below the bound.
            recovered = math.inf
            for k in np.flatnonzero(after):
                window = (t >= t[k]) & (t < t[k] + 10.0)
                if np.all(err[window] < error_bound_m):
                    recovered = t[k] - t_end
                    break
            fig['recovery_s'] = float(recovered)
    return fig
