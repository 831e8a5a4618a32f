"""
Evaluation of the predictor: map-matching error and forecast error against what then happened.

GPS fixes are synthesised from a known trajectory (seeded RNG): the true position on the route's
polyline (geo.position_at_distance, the same geometry the road bags use) plus Gaussian noise per
axis, a share of outliers displaced 50-500 m in a random direction, and one dropout; the vehicle
speed fed to the matcher carries a 1 % scale error (a wheel-speed sensor's tyre-radius error,
estimate) so that dead reckoning through the dropout is not flattered. The figures and the
persistence baseline of the forecast errors: doc/predictor.md.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from aux_common.signals import Route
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
                     rng: np.random.Generator, base_fixes=None) -> GpsFixes:
    """
    GPS fixes along a trajectory (time_s, distance_m) degraded as the scenario says.

    The clean positions are the road's at the true distance (geo.position_at_distance) at
    scenario.rate_hz, or ``base_fixes = (time_s, lat_deg, lon_deg)`` (e.g. a road bag's noise-free
    fixes, whose own rate then holds) within the trajectory's time span.
    """
    time_s = np.asarray(time_s, dtype=float)
    polyline = route_polyline(route)
    if base_fixes is None:
        stamps = np.arange(time_s[0], time_s[-1] + 1e-9, 1.0 / scenario.rate_hz)
        lat = lon = None
    else:
        bt, blat, blon = (np.asarray(a, dtype=float) for a in base_fixes)
        inside = (bt >= time_s[0]) & (bt <= time_s[-1])
        stamps, lat, lon = bt[inside], blat[inside], blon[inside]
    keep = np.ones(len(stamps), dtype=bool)
    if math.isfinite(scenario.dropout_start_s):
        keep = ~((stamps >= scenario.dropout_start_s)
                 & (stamps < scenario.dropout_start_s + scenario.dropout_duration_s))
    stamps = stamps[keep]
    s_true = np.interp(stamps, time_s, distance_m)
    if lat is None:
        lat, lon = position_at_distance(route, s_true, polyline=polyline)
    else:
        lat, lon = lat[keep], lon[keep]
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
                 scenario: GpsScenario, seed: int = 0, config: MatcherConfig | None = None,
                 base_fixes=None) -> MatchingRun:
    """Feed the matcher synthetic fixes and speeds in stamp order; sample its estimate at 1 Hz."""
    rng = np.random.default_rng(seed)
    fixes = synthesize_fixes(route, time_s, distance_m, scenario, rng, base_fixes)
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
    """
    Matching figures: p95 and max of the along-route error, dropout error and recovery time.
    p95 / max of |along-route error| (after settle_s from the start), error at the end of the
    dropout, and the recovery time: from the end of the dropout until the error is below
    error_bound_m and stays there for 10 s (0 when it never left).
    """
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


# -- forecast error ---------------------------------------------------------------------------------

HORIZONS_S = (60.0, 120.0, 300.0, 600.0)


def feed_mass_estimator(estimator, trace, k_from: int, k_to: int) -> None:
    """The trace's samples k_from..k_to-1 as vehicle states into a MassEstimator, as the predictor feeds it."""
    estimator.update_from_trace(trace, k_from, k_to)


def mass_trajectory(trace, estimator) -> dict[str, np.ndarray]:
    """
    The estimate after each sample of the trace.

    Returns arrays time_s, distance_m, mass_kg, std_kg, n_samples (windows used), n_states (states in
    them) and trusted.
    """
    n = len(trace)
    out = {key: np.empty(n) for key in ('mass_kg', 'std_kg', 'n_samples', 'n_states', 'trusted')}
    for k in range(n):
        feed_mass_estimator(estimator, trace, k, k + 1)
        est = estimator.estimate()
        out['mass_kg'][k], out['std_kg'][k] = est.mass_kg, est.std_kg
        out['n_samples'][k], out['n_states'][k], out['trusted'][k] = est.n_samples, est.n_states, est.trusted
    out['time_s'] = np.asarray(trace.time_s, dtype=float)
    out['distance_m'] = np.asarray(trace.distance_m, dtype=float)
    return out


def settled_distance_m(trajectory: dict, truth_kg: float, tolerance: float = 0.02) -> float:
    """The distance from which the estimate stays within tolerance of truth_kg (inf: it never does)."""
    outside = np.flatnonzero(np.abs(trajectory['mass_kg'] / truth_kg - 1.0) > tolerance)
    if len(outside) == 0:
        return float(trajectory['distance_m'][0])
    if outside[-1] == len(trajectory['mass_kg']) - 1:
        return math.inf
    return float(trajectory['distance_m'][outside[-1] + 1])


def forecast_errors(route: Route, trace, horizons_s=HORIZONS_S, every_s: float = 60.0, grid_dt_s: float = 1.0,
                    start_distance_m=None, forecaster=None, mass_estimator=None
                    ) -> dict[float, dict[str, float]]:
    """
    Forecast error against what then happened, per horizon length.

    Every every_s along the recorded trace (while the longest horizon fits), the map forecaster
    (default: MapForecaster on the route, the road bags' vehicle simulation) is started from the
    position ``start_distance_m(t)`` (default: the true one; pass the matched one to include the
    matching error) and the recorded speed and ambient at t; the truth is the OracleForecaster on
    the same grid. A persistence baseline (today's v1, v3 and delta held over the horizon) puts the
    figures in context. Returns {horizon_s: {rmse_v1_kw, rmse_v3_mps, delta_right_share,
    persist_rmse_v1_kw, persist_rmse_v3_mps, persist_delta_right_share, rmse_v2_kw, rmse_v4_w,
    n_starts, n_failed, first_failed_s}}; a start the map forecaster refuses (ForecastError) is left out of
    the figures and counted in n_failed. With ``mass_estimator`` (a MassEstimator) the trace's states
    up to each start are fed to it and the forecaster simulates with its mass once it is trusted, as
    the predictor does.
    """
    from aux_common.interfaces import ForecastStart
    from aux_predictor.forecast import ForecastError, MapForecaster, OracleForecaster
    forecaster = forecaster or MapForecaster(route)
    oracle = OracleForecaster(trace)
    t = np.asarray(trace.time_s, dtype=float)
    h_max = max(horizons_s)
    grid = np.arange(0.0, h_max, grid_dt_s)
    starts = np.arange(t[0], t[-1] - h_max + 1e-9, every_s)
    err_v1, err_v3, right, p_v1, p_v3, p_right, err_v2, err_v4 = [], [], [], [], [], [], [], []
    failed = []
    k_fed = 0
    for t0 in starts:
        k = int(np.searchsorted(t, t0 - 1e-9))
        if mass_estimator is not None:
            feed_mass_estimator(mass_estimator, trace, k_fed, k + 1)
            k_fed = k + 1
            est = mass_estimator.estimate()
            forecaster.set_mass_kg(est.mass_for_forecast_kg)
        s0 = float(trace.distance_m[k]) if start_distance_m is None else float(start_distance_m(t0))
        moving = np.flatnonzero(np.asarray(trace.speed_mps[:k + 1]) >= 0.1)
        standstill = 0.0 if len(moving) and moving[-1] == k else float(t[k] - (t[moving[-1]] if len(moving) else t[0]))
        start = ForecastStart(stamp_s=t0, distance_m=min(max(s0, 0.0), route.length_m),
                              speed_mps=float(trace.speed_mps[k]),
                              ambient_temp_degc=float(trace.ambient_temp_degc[k]), time_s=t0,
                              standstill_s=standstill)
        try:
            fc = forecaster.forecast(grid, start)
        except ForecastError:   # e.g. a matched position at the route's end while the truck stands mid-route
            failed.append(float(t0))
            continue
        truth = oracle.forecast(grid, start)
        err_v1.append(fc.v1_heat_to_coolant_w - truth.v1_heat_to_coolant_w)
        err_v3.append(fc.v3_vehicle_speed_mps - truth.v3_vehicle_speed_mps)
        right.append(fc.fuel_injected == truth.fuel_injected)
        err_v2.append(fc.v2_charge_air_heat_w - truth.v2_charge_air_heat_w)
        err_v4.append(fc.v4_electrical_load_w - truth.v4_electrical_load_w)
        p_v1.append(truth.v1_heat_to_coolant_w[0] - truth.v1_heat_to_coolant_w)
        p_v3.append(truth.v3_vehicle_speed_mps[0] - truth.v3_vehicle_speed_mps)
        p_right.append(truth.fuel_injected[0] == truth.fuel_injected)
    arrays = [np.array(a) for a in (err_v1, err_v3, right, p_v1, p_v3, p_right, err_v2, err_v4)]
    out = {}
    for h in horizons_s:
        sel = grid < h

        def rms(a):
            return float(np.sqrt(np.mean(a[:, sel] ** 2)))
        out[float(h)] = {
            'rmse_v1_kw': rms(arrays[0]) / 1e3, 'rmse_v3_mps': rms(arrays[1]),
            'delta_right_share': float(np.mean(arrays[2][:, sel])),
            'persist_rmse_v1_kw': rms(arrays[3]) / 1e3, 'persist_rmse_v3_mps': rms(arrays[4]),
            'persist_delta_right_share': float(np.mean(arrays[5][:, sel])),
            'rmse_v2_kw': rms(arrays[6]) / 1e3, 'rmse_v4_w': rms(arrays[7]),
            'n_starts': len(starts) - len(failed), 'n_failed': len(failed),
            'first_failed_s': failed[0] if failed else math.nan,
        }
    return out


# -- whole-route evaluation -------------------------------------------------------------------------

DEFAULT_ROUTES = ('koblenz_trier', 'sodertalje_norrkoping')


def evaluate_route(route: Route, trace, seed: int = 0, scenario: GpsScenario | None = None,
                   every_s: float = 60.0, horizons_s=HORIZONS_S, forecaster=None, base_fixes=None,
                   mass_estimator=None) -> dict:
    """
    Matching figures for two runs and the forecast errors started from the matched position.
    The runs: the whole trace with a dropout mid-route; a start at a random point with a dropout
    10 min later. ``base_fixes`` (time_s, lat, lon): clean fixes to degrade (a road bag's) instead
    of the road's. ``mass_estimator``: as forecast_errors.
    """
    rng = np.random.default_rng(seed)
    t = np.asarray(trace.time_s, dtype=float)
    base = scenario or GpsScenario()
    runs = {}
    mid = float(t[0] + 0.5 * (t[-1] - t[0]))
    sc_full = dataclasses.replace(base, dropout_start_s=mid)
    run_full = run_matching(route, t, trace.distance_m, trace.speed_mps, sc_full, seed=seed, base_fixes=base_fixes)
    runs['full'] = matching_figures(run_full, sc_full)
    k0 = int(rng.integers(0, max(1, len(t) - int(1200.0 / max(trace.dt_s, 1e-9)))))
    sub = slice(k0, None)
    sc_any = dataclasses.replace(base, dropout_start_s=float(t[k0] + 600.0))
    run_any = run_matching(route, t[sub], trace.distance_m[sub], trace.speed_mps[sub], sc_any, seed=seed + 1,
                           base_fixes=base_fixes)
    runs['start_anywhere'] = matching_figures(run_any, sc_any)
    runs['start_anywhere']['start_distance_m'] = float(trace.distance_m[k0])
    matched = run_full

    def start_distance(t0):
        return float(np.interp(t0, matched.stamp_s, np.nan_to_num(matched.estimate_m, nan=0.0)))
    forecast = forecast_errors(route, trace, horizons_s, every_s, start_distance_m=start_distance,
                               forecaster=forecaster, mass_estimator=mass_estimator)
    return {'matching': runs, 'forecast': forecast}


def format_tables(results: dict[str, dict]) -> str:
    """The matching and forecast tables as plain text (Markdown pipes)."""
    lines = ['Map matching (5 m noise, 1 % outliers 50-500 m, one 30 s dropout, speed 1 % off):', '',
             '| route | run | p95 error [m] | max error [m] | max in dropout [m] | recovery [s] | '
             'outliers (accepted) |',
             '|---|---|---|---|---|---|---|']
    for name, res in results.items():
        for run, f in res['matching'].items():
            lines.append(f"| {name} | {run} | {f['p95_error_m']:.1f} | {f['max_error_m']:.1f} | "
                         f"{f.get('max_error_in_dropout_m', math.nan):.1f} | {f.get('recovery_s', math.nan):.0f} | "
                         f"{f['outliers']} ({f['outliers_accepted']}) |")
    lines += ['', 'Forecast from the matched position vs what then happened (persistence baseline in brackets):', '',
              '| route | horizon [s] | RMSE v1 [kW] | RMSE v3 [m/s] | delta right [%] | RMSE v2 [kW] | RMSE v4 [W] | '
              'starts |',
              '|---|---|---|---|---|---|---|---|']
    for name, res in results.items():
        for h, f in res['forecast'].items():
            lines.append(f"| {name} | {h:.0f} | {f['rmse_v1_kw']:.1f} ({f['persist_rmse_v1_kw']:.1f}) | "
                         f"{f['rmse_v3_mps']:.2f} ({f['persist_rmse_v3_mps']:.2f}) | "
                         f"{100 * f['delta_right_share']:.1f} ({100 * f['persist_delta_right_share']:.1f}) | "
                         f"{f['rmse_v2_kw']:.1f} | {f['rmse_v4_w']:.0f} | {f['n_starts']}"
                         + (f" ({f['n_failed']} refused, first at {f['first_failed_s']:.0f} s)"
                            if f.get('n_failed') else '')
                         + ' |')
    return '\n'.join(lines)


def load_route_and_trace(name: str, truth_mass_kg: float | None = None):
    """
    The bundled route and its trace from the road bags' vehicle simulation (what the bags hold).
    With truth_mass_kg, the truth is simulated with that gross mass while the predictor keeps
    assuming the default vehicle (an unknown payload).
    """
    import dataclasses

    from aux_truck.routes import load_route
    from aux_truck.vehicle import load_vehicle
    from aux_truck.simulation import simulate_route
    route = load_route(name)
    vehicle = None if truth_mass_kg is None else dataclasses.replace(load_vehicle(), mass_kg=float(truth_mass_kg))
    return route, simulate_route(route, vehicle)
