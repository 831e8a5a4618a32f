"""Forecast resampling, the oracle's exactness, and the map forecaster's plumbing to the simulation."""
import math

import numpy as np
import pytest

from aux_common.interfaces import ForecastError, ForecastStart, PREDICTION_FIELDS
from aux_common.signals import TRACE_FIELDS, VehicleTrace
from aux_predictor import synthetic
from aux_predictor.forecast import MapForecaster, OracleForecaster, resample


def make_trace(n=1000, dt=1.0, seed=0, t0=0.0):
    """A recorded trace with distinct, irregular values in every field."""
    rng = np.random.default_rng(seed)
    t = t0 + dt * np.arange(n)
    speed = 20.0 + rng.uniform(-3, 3, n)
    fields = {name: rng.uniform(0.0, 1e5, n) for name in TRACE_FIELDS}
    fields.update(time_s=t, speed_mps=speed, distance_m=np.cumsum(speed * dt),
                  fuel_injected=(rng.random(n) < 0.7).astype(float), ambient_temp_degc=np.full(n, 25.0))
    return VehicleTrace('recorded', **fields)


def test_resample_on_the_simulation_grid_is_the_identity_and_coarser_grids_average():
    t = np.arange(0.0, 10.0)
    x = t ** 2
    assert np.array_equal(resample(t, x, np.arange(0.0, 10.0)), x)
    # Intervals of 2 s hold samples (0, 1), (2, 3), ...: their means.
    assert np.allclose(resample(t, x, np.arange(0.0, 10.0, 2.0)), [0.5, 6.5, 20.5, 42.5, 72.5])
    # A grid finer than the samples holds the latest sample; past the end, the last one.
    assert np.allclose(resample(t, x, np.array([0.0, 0.5, 1.0, 1.5])), [0, 0, 1, 1])
    assert np.allclose(resample(t, x, np.array([0.0, 12.0, 15.0])), [np.mean(x), 81, 81])


def test_oracle_returns_exactly_the_recorded_future():
    trace = make_trace()
    oracle = OracleForecaster(trace)
    grid = np.arange(0.0, 600.0, 1.0)
    fc = oracle.forecast(grid, ForecastStart(stamp_s=1234.0, distance_m=math.nan, speed_mps=math.nan, time_s=100.0))
    sl = slice(100, 700)
    assert np.array_equal(fc.v1_heat_to_coolant_w, trace.engine_heat_to_coolant_w[sl] + trace.retarder_heat_w[sl])
    assert np.array_equal(fc.v2_charge_air_heat_w, trace.charge_air_heat_w[sl])
    assert np.array_equal(fc.v3_vehicle_speed_mps, trace.speed_mps[sl])
    assert np.array_equal(fc.v4_electrical_load_w, trace.electrical_load_w[sl])
    assert np.array_equal(fc.fuel_injected, trace.fuel_injected[sl] > 0.5)
    assert np.array_equal(fc.distance_ahead_m, trace.distance_m[sl])
    assert np.array_equal(fc.drive_power_w, trace.drive_power_w[sl])
    assert fc.distance_m == trace.distance_m[100] and fc.confidence == 1.0 and fc.source == 'oracle'
    assert fc.stamp_s == 1234.0 and fc.ambient_temp_degc == 25.0


def test_oracle_on_a_coarse_grid_conserves_the_heat_energy():
    trace = make_trace()
    fc = OracleForecaster(trace).forecast(np.arange(0.0, 600.0, 10.0),
                                          ForecastStart(0.0, math.nan, math.nan, time_s=50.0))
    v1 = trace.engine_heat_to_coolant_w + trace.retarder_heat_w
    assert np.sum(fc.v1_heat_to_coolant_w) * 10.0 == pytest.approx(np.sum(v1[50:650]) * 1.0, rel=1e-12)


def test_oracle_by_distance_and_past_the_end():
    trace = make_trace(n=200)
    trace.fuel_injected[-5:] = 0.0   # the recording ends coasting: holding its last sample would promise free energy
    fc = OracleForecaster(trace).forecast(np.arange(0.0, 300.0), ForecastStart(0.0, trace.distance_m[150], math.nan))
    assert fc.v3_vehicle_speed_mps[0] == trace.speed_mps[150]
    assert np.all(fc.v3_vehicle_speed_mps[50:] == trace.speed_mps[-1])   # held past the end
    # up to the end the recorded fuel flag, past it fuel injected (no free charging after arrival)
    assert np.array_equal(fc.fuel_injected[:50], trace.fuel_injected[150:] > 0.5)
    assert not fc.fuel_injected[45:50].any()
    assert fc.fuel_injected[50:].all()


def test_message_fields_match_prediction_msg():
    import pathlib
    msg = pathlib.Path(__file__).resolve().parents[2] / 'aux_msgs' / 'msg' / 'Prediction.msg'
    names = [line.split()[1] for line in msg.read_text().splitlines()
             if line.strip() and not line.startswith('#') and 'header' not in line]
    assert tuple(names) == PREDICTION_FIELDS


class FakeSimulation:
    """A stand-in vehicle simulation with a known output, recording how it was called."""

    def __init__(self):
        self.calls = []

    def __call__(self, route, start_distance_m, start_speed_mps, duration_s, vehicle, dt_s, ambient_temp_degc):
        self.calls.append({'start_distance_m': start_distance_m, 'start_speed_mps': start_speed_mps,
                           'duration_s': duration_s, 'vehicle': vehicle, 'dt_s': dt_s,
                           'ambient_temp_degc': ambient_temp_degc})
        t = np.arange(0.0, duration_s + 1e-9, dt_s)
        n = len(t)
        fields = {name: np.zeros(n) for name in TRACE_FIELDS}
        fields.update(time_s=t, speed_mps=np.full(n, start_speed_mps),
                      distance_m=start_distance_m + start_speed_mps * t, engine_heat_to_coolant_w=1000.0 * t,
                      retarder_heat_w=np.full(n, 7.0),
                      fuel_injected=(t % 20.0 < 10.0).astype(float), ambient_temp_degc=np.full(n, ambient_temp_degc))
        return VehicleTrace(route.name, **fields)


def test_map_forecaster_starts_the_simulation_at_the_matched_state():
    route = synthetic.straight_route()
    sim = FakeSimulation()
    fc = MapForecaster(route, vehicle='truck', dt_s=0.5, simulate=sim).forecast(
        np.arange(0.0, 120.0, 2.0), ForecastStart(stamp_s=50.0, distance_m=3000.0, speed_mps=21.0,
                                                  ambient_temp_degc=31.0, confidence=0.8))
    assert sim.calls == [{'start_distance_m': 3000.0, 'start_speed_mps': 21.0, 'duration_s': 120.0, 'vehicle': 'truck',
                          'dt_s': 0.5, 'ambient_temp_degc': 31.0}]
    # Interval k = [2k, 2k+2) holds samples 2k, 2k+0.5, 2k+1, 2k+1.5: mean heat 1000 (2k + 0.75) + 7.
    k = np.arange(60)
    assert np.allclose(fc.v1_heat_to_coolant_w, 1000.0 * (2 * k + 0.75) + 7.0)
    assert np.allclose(fc.distance_ahead_m, 3000.0 + 21.0 * 2 * k)
    assert np.array_equal(fc.fuel_injected, (2 * k) % 20 < 10)
    assert fc.source == 'map' and fc.confidence == 0.8 and fc.distance_m == 3000.0


@pytest.mark.parametrize('grid, what', [
    (np.array([]), 'non-empty'),
    (np.array([1.0, 2.0]), 'start at 0'),
    (np.array([0.0, 2.0, 1.0]), 'strictly increasing'),
    (np.array([0.0, math.nan]), 'non-finite'),
])
def test_bad_grid_is_refused(grid, what):
    with pytest.raises(ForecastError, match=what):
        MapForecaster(synthetic.straight_route(), simulate=FakeSimulation()).forecast(grid, ForecastStart(0.0, 10.0,
                                                                                                          20.0))


@pytest.mark.parametrize('start, what', [
    (ForecastStart(0.0, -5.0, 20.0), 'distance_m'),
    (ForecastStart(0.0, 1e9, 20.0), 'distance_m'),
    (ForecastStart(0.0, 10.0, math.nan), 'speed_mps'),
    (ForecastStart(math.inf, 10.0, 20.0), 'stamp_s'),
])
def test_bad_start_is_refused(start, what):
    with pytest.raises(ForecastError, match=what):
        MapForecaster(synthetic.straight_route(), simulate=FakeSimulation()).forecast(np.arange(0.0, 10.0), start)


def test_oracle_starts_anywhere_on_the_recording_and_refuses_outside_it_with_one_line():
    """From the first to the last recorded instant, by time or by distance; outside: the message names the span."""
    trace = make_trace(n=11, t0=20.0)                  # recorded from 20 s to 30 s
    oracle = OracleForecaster(trace)
    grid = np.arange(0.0, 5.0)
    for t0, k in ((20.0, 0), (30.0, 10)):               # both ends belong to the recording
        fc = oracle.forecast(grid, ForecastStart(0.0, math.nan, math.nan, time_s=t0))
        assert fc.v3_vehicle_speed_mps[0] == trace.speed_mps[k] and fc.distance_m == trace.distance_m[k]
    for t0 in (19.9, 30.1):
        with pytest.raises(ForecastError) as exc:
            oracle.forecast(grid, ForecastStart(0.0, math.nan, math.nan, time_s=t0))
        assert str(exc.value) == f'start.time_s {t0:.1f} s is outside the recorded trace [20.0, 30.0] s'
    # by distance: past the last sample's distance, the last sample (the truck has arrived)
    fc = oracle.forecast(grid, ForecastStart(0.0, trace.distance_m[-1] + 50.0, math.nan))
    assert fc.distance_m == trace.distance_m[-1] and fc.v3_vehicle_speed_mps[0] == trace.speed_mps[-1]
    fc = oracle.forecast(grid, ForecastStart(0.0, trace.distance_m[3], math.nan))   # on a sample: that sample
    assert fc.distance_m == trace.distance_m[3]
    with pytest.raises(ForecastError) as exc:
        oracle.forecast(grid, ForecastStart(0.0, math.nan, math.nan))
    assert str(exc.value) == 'the oracle needs start.time_s or start.distance_m'
    with pytest.raises(ForecastError) as exc:
        oracle.forecast(grid, ForecastStart(math.inf, math.nan, math.nan, time_s=25.0))
    assert str(exc.value) == 'start.stamp_s is not finite (inf)'


def test_oracle_of_one_sample_holds_it_and_of_none_is_refused():
    one = make_trace(n=1, t0=5.0)
    fc = OracleForecaster(one).forecast(np.arange(0.0, 3.0), ForecastStart(0.0, math.nan, math.nan, time_s=5.0))
    assert np.all(fc.v3_vehicle_speed_mps == one.speed_mps[0]) and fc.fuel_injected[1:].all()
    with pytest.raises(ForecastError) as exc:
        OracleForecaster(one.slice(0, 0))
    assert str(exc.value) == 'the oracle needs a trace with at least one sample'


def _load_model(time_s, ambient_temp_degc):
    """A stand-in v4 model with a known value on the route's clock: 100 W per second of route time + ambient."""
    return 100.0 * np.asarray(time_s, dtype=float) + ambient_temp_degc


def test_the_map_forecast_carries_the_load_model_on_the_routes_clock():
    # The simulation counts from 0 at the start; the load model runs on the time since the route's start
    # (start.time_s): v4 at grid step k is the model at start.time_s + k.
    route = synthetic.straight_route()
    grid = np.arange(0.0, 60.0, 1.0)
    start = ForecastStart(stamp_s=9.0, distance_m=3000.0, speed_mps=20.0, ambient_temp_degc=25.0, time_s=500.0)
    fc = MapForecaster(route, simulate=FakeSimulation(), electrical_load=_load_model).forecast(grid, start)
    np.testing.assert_allclose(fc.v4_electrical_load_w, 100.0 * (500.0 + grid) + 25.0, rtol=1e-12)
    # route time unknown: the simulation's own v4 (zero in the stand-in)
    unknown = ForecastStart(stamp_s=9.0, distance_m=3000.0, speed_mps=20.0, ambient_temp_degc=25.0)
    fc = MapForecaster(route, simulate=FakeSimulation(), electrical_load=_load_model).forecast(grid, unknown)
    assert np.all(fc.v4_electrical_load_w == 0.0)
    # a stand-in simulation without a load model keeps its own v4, route time known or not
    fc = MapForecaster(route, simulate=FakeSimulation()).forecast(grid, start)
    assert np.all(fc.v4_electrical_load_w == 0.0)


class StopSimulation:
    """A stand-in simulation of a truck at a scheduled stop: 1 m/s to the stop, stands its duration, then 10 m/s."""

    def __init__(self, stop_m, stop_s, stands=True):
        self.stop_m, self.stop_s, self.stands, self.calls = stop_m, stop_s, stands, []

    def __call__(self, route, start_distance_m, start_speed_mps, duration_s, vehicle, dt_s, ambient_temp_degc):
        self.calls.append((start_distance_m, start_speed_mps, duration_s))
        t = np.arange(0.0, duration_s + 1e-9, dt_s)
        arrive = max(self.stop_m - start_distance_m, 0.0) / 1.0 if start_distance_m < self.stop_m else 0.0
        leave = arrive + (self.stop_s if self.stands and start_distance_m <= self.stop_m else 0.0)
        speed = np.where(t < arrive, 1.0, np.where(t < leave, 0.0, 10.0))
        if not self.stands:
            speed = np.where(t < arrive, 1.0, 10.0)
        distance = start_distance_m + np.concatenate([[0.0], np.cumsum(speed[:-1] * dt_s)])
        fields = {name: np.zeros(len(t)) for name in TRACE_FIELDS}
        fields.update(time_s=100.0 + t, speed_mps=speed, distance_m=distance,
                      ambient_temp_degc=np.full(len(t), ambient_temp_degc))
        return VehicleTrace(route.name, **fields)


def _route_with_stop(stop_m, stop_s):
    import dataclasses
    route = synthetic.straight_route()
    stops = np.where(np.isclose(route.distance_m, stop_m), stop_s, 0.0)
    assert stops.max() == stop_s
    return dataclasses.replace(route, stop_duration_s=stops)


@pytest.mark.parametrize('stood_s', [0.0, 30.0, 119.0, math.nan])
def test_standing_at_a_stop_the_simulation_starts_just_before_it_and_the_forecast_stands_the_rest(stood_s):
    # A 120 s stop at 5000 m; the truck stands 10 m short of it (within the snap distance) having stood stood_s.
    route = _route_with_stop(5000.0, 120.0)
    sim = StopSimulation(5000.0, 120.0)
    grid = np.arange(0.0, 200.0, 1.0)
    start = ForecastStart(stamp_s=0.0, distance_m=4990.0, speed_mps=0.0, standstill_s=stood_s)
    fc = MapForecaster(route, simulate=sim).forecast(grid, start)
    assert len(sim.calls) == 1
    s0, v0, duration = sim.calls[0]
    assert 4990.0 < s0 < 5000.0 and v0 == 0.0          # just before the stop, from standstill
    assert duration >= grid[-1] + 1.0 + 120.0           # long enough for the whole stop and the horizon after it
    rest = 120.0 - (0.0 if math.isnan(stood_s) else stood_s)
    standing = fc.v3_vehicle_speed_mps == 0.0
    np.testing.assert_array_equal(standing, grid < rest)
    assert np.all(fc.v3_vehicle_speed_mps[~standing] == 10.0)


def test_a_simulation_that_does_not_stand_at_the_stop_gives_the_moving_off_forecast():
    route = _route_with_stop(5000.0, 120.0)
    sim = StopSimulation(5000.0, 120.0, stands=False)
    grid = np.arange(0.0, 60.0, 1.0)
    fc = MapForecaster(route, simulate=sim).forecast(grid, ForecastStart(stamp_s=0.0, distance_m=4990.0,
                                                                         speed_mps=0.0))
    assert len(sim.calls) == 2 and sim.calls[1] == (4990.0, 0.0, 60.0)   # the second from where it stands
    assert fc.v3_vehicle_speed_mps[0] == 1.0


def test_a_stop_already_stood_out_or_out_of_reach_is_forecast_as_moving_off():
    route = _route_with_stop(5000.0, 120.0)
    grid = np.arange(0.0, 60.0, 1.0)
    for start in (ForecastStart(stamp_s=0.0, distance_m=4990.0, speed_mps=0.0, standstill_s=120.0),  # stood out
                  ForecastStart(stamp_s=0.0, distance_m=4900.0, speed_mps=0.0),      # 100 m short: not at it
                  ForecastStart(stamp_s=0.0, distance_m=4990.0, speed_mps=2.0)):     # moving
        sim = StopSimulation(5000.0, 120.0)
        MapForecaster(route, simulate=sim).forecast(grid, start)
        assert sim.calls == [(start.distance_m, start.speed_mps, 60.0)]
    # a stop at the very start of the route: no room to start the simulation before it
    sim = StopSimulation(0.0, 120.0)
    MapForecaster(_route_with_stop(0.0, 120.0), simulate=sim).forecast(grid, ForecastStart(0.0, 0.0, 0.0))
    assert sim.calls == [(0.0, 0.0, 60.0)]


def test_the_oracle_is_sure_of_its_start_whatever_the_matcher_was():
    trace = make_trace(n=50)
    start = ForecastStart(3.0, math.nan, math.nan, time_s=10.0, confidence=0.4)
    fc = OracleForecaster(trace).forecast(np.arange(0.0, 10.0), start)
    assert fc.confidence == 1.0 and fc.distance_m == trace.distance_m[10] and fc.stamp_s == 3.0


class ScriptedStop:
    """
    A stand-in simulation at a stop (no fuel injected anywhere).

    1 m/s up to the stop, the arrival sample at arrival_mps, standing stand_s from the arrival, then 10 m/s;
    ``reach_m`` (default: the stop) is as far as it gets before standing.
    """

    def __init__(self, stop_m, stand_s, arrival_mps=0.0, reach_m=None):
        self.stop_m, self.stand_s, self.arrival_mps = stop_m, stand_s, arrival_mps
        self.reach_m = stop_m if reach_m is None else reach_m
        self.calls = []

    def __call__(self, route, start_distance_m, start_speed_mps, duration_s, vehicle, dt_s, ambient_temp_degc):
        self.calls.append((start_distance_m, start_speed_mps, duration_s))
        t = np.arange(0.0, duration_s + 1e-9, dt_s)
        arrive = max(self.reach_m - start_distance_m, 0.0)
        speed = np.where(t < arrive, 1.0, np.where(t < arrive + self.stand_s, 0.0, 10.0))
        distance = start_distance_m + np.concatenate([[0.0], np.cumsum(speed[:-1] * dt_s)])
        speed[np.isclose(t, arrive)] = self.arrival_mps
        if self.reach_m < self.stop_m:
            speed, distance = np.minimum(speed, 1.0), np.minimum(distance, self.reach_m)
        fields = {name: np.zeros(len(t)) for name in TRACE_FIELDS}
        fields.update(time_s=t, speed_mps=speed, distance_m=distance, ambient_temp_degc=np.full(len(t), 20.0))
        return VehicleTrace(route.name, **fields)


def test_at_a_stop_the_simulation_starts_one_metre_before_it_for_the_horizon_the_stop_and_a_minute_more():
    # The stand-in reaches the stop 1 s after its start; stood 30 s of 120, the forecast is the 90 s left, then on.
    # Every sample comes from the simulation (no fuel in it: past its end fuel would be taken as injected).
    route = _route_with_stop(5000.0, 120.0)
    sim = ScriptedStop(5000.0, 120.0)
    grid = np.arange(0.0, 200.0, 1.0)
    start = ForecastStart(stamp_s=0.0, distance_m=4990.0, speed_mps=0.0, standstill_s=30.0, time_s=500.0,
                          ambient_temp_degc=25.0)
    fc = MapForecaster(route, simulate=sim, electrical_load=_load_model).forecast(grid, start)
    assert sim.calls == [(4999.0, 0.0, 200.0 + 120.0 + 60.0)]
    np.testing.assert_array_equal(fc.v3_vehicle_speed_mps, np.where(grid < 90.0, 0.0, 10.0))
    assert not fc.fuel_injected.any() and fc.source == 'map'
    # the load model on the route's clock: grid step k is 500 s + k since the route's start
    np.testing.assert_allclose(fc.v4_electrical_load_w, 100.0 * (500.0 + grid) + 25.0, rtol=1e-12)


@pytest.mark.parametrize('stand_s, arrival_mps, stands', [
    (5.0, 0.0, True),       # the first 5 s of the stop (or all of a shorter one) standing: taken as standing
    (4.0, 0.0, False),      # moving off within them: not
    (120.0, 0.5, False),    # arriving at 0.5 m/s is not standing
    (120.0, 0.49, True),
])
def test_the_simulation_stands_at_the_stop_if_its_first_five_seconds_there_are_below_half_a_metre_per_second(
        stand_s, arrival_mps, stands):
    route = _route_with_stop(5000.0, 120.0)
    sim = ScriptedStop(5000.0, stand_s, arrival_mps)
    fc = MapForecaster(route, simulate=sim).forecast(np.arange(0.0, 60.0), ForecastStart(0.0, 4990.0, 0.0))
    if stands:
        assert len(sim.calls) == 1 and fc.v3_vehicle_speed_mps[0] == arrival_mps
    else:
        assert len(sim.calls) == 2 and sim.calls[1] == (4990.0, 0.0, 60.0)     # the moving-off forecast


def test_a_simulation_that_never_reaches_the_stop_gives_the_moving_off_forecast():
    route = _route_with_stop(5000.0, 120.0)
    sim = ScriptedStop(5000.0, 120.0, reach_m=4999.5)
    MapForecaster(route, simulate=sim).forecast(np.arange(0.0, 60.0), ForecastStart(0.0, 4990.0, 0.0))
    assert sim.calls == [(4999.0, 0.0, 60.0 + 120.0 + 60.0), (4990.0, 0.0, 60.0)]


@pytest.mark.parametrize('distance_m, speed_mps, at_stop', [
    (4970.0, 0.0, True),      # 30 m short: within STOP_SNAP_M
    (4969.5, 0.0, False),     # 30.5 m short: not
    (4972.0, 0.0, True),      # nearer the map's point at 4950 m (no stop) than the stop, still within 30 m of it
    (4990.0, 0.5, True),      # 0.5 m/s is standing
    (4990.0, 0.6, False),
])
def test_a_truck_is_at_the_stop_standing_within_thirty_metres_of_it(distance_m, speed_mps, at_stop):
    route = _route_with_stop(5000.0, 120.0)
    sim = ScriptedStop(5000.0, 120.0)
    MapForecaster(route, simulate=sim).forecast(np.arange(0.0, 60.0), ForecastStart(0.0, distance_m, speed_mps))
    assert sim.calls[0] == ((4999.0, 0.0, 240.0) if at_stop else (distance_m, speed_mps, 60.0))


def test_a_stop_one_metre_from_the_route_start_is_approached_from_the_start():
    import dataclasses
    route = synthetic.straight_route(length_m=200.0, step_m=1.0)
    route = dataclasses.replace(route, stop_duration_s=np.where(route.distance_m == 1.0, 120.0, 0.0))
    sim = ScriptedStop(1.0, 120.0)
    MapForecaster(route, simulate=sim).forecast(np.arange(0.0, 60.0), ForecastStart(0.0, 0.0, 0.0))
    assert sim.calls == [(0.0, 0.0, 240.0)]


def test_the_map_forecast_is_trusted_as_far_as_the_error_of_the_one_a_minute_before_allows():
    # The stand-in drives on at the start's speed. A minute after a forecast from 3000 m at 20 m/s the truck is
    # 100 m short of where it put it: the error grows at 100 m a minute, so 250 m (TrustConfig.error_m) are reached
    # 150 s ahead. A horizon that long or shorter is trusted all through (inf, as the message says).
    route = synthetic.straight_route()
    fcr = MapForecaster(route, simulate=FakeSimulation(), traffic=None)
    first = fcr.forecast(np.arange(0.0, 300.0), ForecastStart(0.0, 3000.0, 20.0))
    assert first.trusted_horizon_s == math.inf                       # nothing to compare with yet
    second = fcr.forecast(np.arange(0.0, 300.0), ForecastStart(60.0, 3000.0 + 20.0 * 60.0 - 100.0, 20.0))
    assert second.trusted_horizon_s == pytest.approx(150.0, rel=1e-12)
    third = fcr.forecast(np.arange(0.0, 150.0), ForecastStart(120.0, 4100.0 + 20.0 * 60.0 - 100.0, 20.0))
    assert third.trusted_horizon_s == math.inf                       # 150 s of 150 s: all of it
    untrusting = MapForecaster(route, simulate=FakeSimulation(), traffic=None, trust=None)
    for stamp, d in ((0.0, 3000.0), (60.0, 4100.0)):
        assert untrusting.forecast(np.arange(0.0, 300.0), ForecastStart(stamp, d, 20.0)).trusted_horizon_s == math.inf


def test_a_stop_of_one_second_is_stood_and_of_two_within_reach_the_nearer_one():
    import dataclasses
    route = synthetic.straight_route()
    one = dataclasses.replace(route, stop_duration_s=np.where(route.distance_m == 5000.0, 1.0, 0.0))
    sim = ScriptedStop(5000.0, 1.0)
    MapForecaster(one, simulate=sim).forecast(np.arange(0.0, 60.0), ForecastStart(0.0, 4990.0, 0.0))
    assert sim.calls[0] == (4999.0, 0.0, 60.0 + 1.0 + 60.0)
    # stops at 5000 m (120 s) and 5050 m (30 s); standing at 5030 m, both within 30 m: the one 20 m ahead
    two = dataclasses.replace(route, stop_duration_s=np.select([route.distance_m == 5000.0,
                                                                route.distance_m == 5050.0], [120.0, 30.0], 0.0))
    sim = ScriptedStop(5050.0, 30.0)
    MapForecaster(two, simulate=sim).forecast(np.arange(0.0, 60.0), ForecastStart(0.0, 5030.0, 0.0))
    assert sim.calls[0] == (5049.0, 0.0, 60.0 + 30.0 + 60.0)


def test_a_load_model_of_a_constant_is_held_over_the_whole_forecast():
    fc = MapForecaster(synthetic.straight_route(), simulate=FakeSimulation(), electrical_load=lambda t, a: 750.0) \
        .forecast(np.arange(0.0, 30.0), ForecastStart(0.0, 3000.0, 20.0, time_s=100.0))
    assert fc.v4_electrical_load_w.shape == (30,) and np.all(fc.v4_electrical_load_w == 750.0)


def test_the_assumed_mass_is_the_given_trucks_at_that_mass_and_a_stand_in_without_a_truck_gets_none():
    from aux_truck.vehicle import load_vehicle, VECTO_DIR
    truck = load_vehicle(VECTO_DIR)
    route, grid = synthetic.straight_route(), np.arange(0.0, 10.0)
    sim = FakeSimulation()
    mf = MapForecaster(route, vehicle=truck, simulate=sim)
    mf.set_mass_kg(30000.0)
    mf.forecast(grid, ForecastStart(0.0, 3000.0, 20.0))
    at_30t = sim.calls[-1]['vehicle']
    assert at_30t.mass_kg == 30000.0 and at_30t.cda_m2 == truck.cda_m2
    mf.set_mass_kg(30000.0)                          # the same mass again: the same truck, not built anew
    mf.forecast(grid, ForecastStart(1.0, 3000.0, 20.0))
    assert sim.calls[-1]['vehicle'] is at_30t
    for mass in (None, truck.mass_kg, 5000.0):      # its own mass, by None or by value; not a gross mass: its own
        mf.set_mass_kg(30000.0)
        mf.set_mass_kg(mass)
        mf.forecast(grid, ForecastStart(2.0, 3000.0, 20.0))
        assert sim.calls[-1]['vehicle'] is truck
    bare = FakeSimulation()
    mf = MapForecaster(route, simulate=bare)          # a stand-in without a truck: left without one
    mf.set_mass_kg(30000.0)
    mf.forecast(grid, ForecastStart(0.0, 3000.0, 20.0))
    assert bare.calls[-1]['vehicle'] is None


def test_with_the_default_simulation_the_forecast_is_the_given_or_default_trucks_at_the_assumed_mass():
    from aux_truck.simulation import simulate_from
    from aux_truck.vehicle import load_vehicle
    route, grid = synthetic.straight_route(), np.arange(0.0, 20.0)
    start = ForecastStart(0.0, 3000.0, 15.0)
    light = load_vehicle().at_mass(20000.0)
    want = simulate_from(route, 3000.0, 15.0, 20.0, light, 1.0, 20.0).speed_mps
    assert not np.allclose(want, simulate_from(route, 3000.0, 15.0, 20.0, load_vehicle(), 1.0, 20.0).speed_mps)
    given = MapForecaster(route, vehicle=light, traffic=None, trust=None).forecast(grid, start)
    np.testing.assert_array_equal(given.v3_vehicle_speed_mps, want)
    mf = MapForecaster(route, traffic=None, trust=None)
    mf.set_mass_kg(20000.0)                           # before any forecast: the default truck at 20 t
    np.testing.assert_array_equal(mf.forecast(grid, start).v3_vehicle_speed_mps, want)
    # a load model given with the default simulation runs on the route's clock
    clocked = ForecastStart(0.0, 3000.0, 15.0, ambient_temp_degc=25.0, time_s=500.0)
    fc = MapForecaster(route, electrical_load=_load_model, traffic=None, trust=None).forecast(grid, clocked)
    np.testing.assert_allclose(fc.v4_electrical_load_w, 100.0 * (500.0 + grid) + 25.0, rtol=1e-12)


class RouteRecordingSimulation(FakeSimulation):
    """The stand-in simulation, keeping the route each call was given (the traffic factor scales its limits)."""

    def __init__(self):
        super().__init__()
        self.routes = []

    def __call__(self, route, **kwargs):
        self.routes.append(route)
        return super().__call__(route, **kwargs)


def _flat(length_m=10000.0):
    d = np.arange(0.0, length_m + 1e-9, 100.0)
    from aux_common.signals import Route
    return Route('flat', d, np.zeros_like(d), np.zeros_like(d), np.full_like(d, 20.0), np.zeros_like(d))


def test_after_a_minute_at_half_the_reference_speed_the_simulation_gets_the_map_scaled_from_the_start():
    # The reference drives 20 m/s; the truck made 10 m/s for 60 s: factor 0.5, and the route handed to the simulation
    # is the map scaled from the start's position with that factor, the config, the reference and the horizon.
    from aux_predictor.traffic import ReferenceDrive, scaled_route, TrafficConfig
    route, grid, cfg = _flat(), np.arange(0.0, 120.0), TrafficConfig()
    d = np.linspace(0.0, 10000.0, 101)
    ref = ReferenceDrive(d, d / 20.0)
    sim = RouteRecordingSimulation()
    mf = MapForecaster(route, simulate=sim, traffic=cfg, reference=ref, trust=None)
    for t in np.arange(0.0, 61.0, 10.0):
        mf.forecast(grid, ForecastStart(stamp_s=t, distance_m=2000.0 + 10.0 * t, speed_mps=10.0))
    assert sim.routes[0] is route and mf.last_traffic_factor == pytest.approx(0.5)
    want = scaled_route(route, 2600.0, mf.last_traffic_factor, cfg, ref, 120.0)
    got = sim.routes[-1]
    np.testing.assert_array_equal(got.distance_m, want.distance_m)
    np.testing.assert_array_equal(got.speed_limit_mps, want.speed_limit_mps)
    assert got.speed_limit_mps.min() < 0.6 * 20.0
    # the factor off: the map as it is
    off = RouteRecordingSimulation()
    mf = MapForecaster(route, simulate=off, traffic=TrafficConfig(enabled=False), reference=ref, trust=None)
    for t in np.arange(0.0, 61.0, 10.0):
        mf.forecast(grid, ForecastStart(stamp_s=t, distance_m=2000.0 + 10.0 * t, speed_mps=10.0))
    assert all(r is route for r in off.routes) and mf.last_traffic_factor == 1.0


def test_without_a_reference_the_factor_is_against_the_simulated_drive_of_the_whole_route():
    from aux_predictor.traffic import ReferenceDrive, TrafficConfig, TrafficEstimator
    from aux_truck.simulation import simulate_route
    route, grid, cfg = _flat(), np.arange(0.0, 60.0), TrafficConfig()
    mf = MapForecaster(route, simulate=RouteRecordingSimulation(), traffic=cfg, trust=None)
    est = TrafficEstimator(ReferenceDrive.of_trace(simulate_route(route)), cfg)
    for t in np.arange(0.0, 61.0, 10.0):
        mf.forecast(grid, ForecastStart(stamp_s=t, distance_m=2000.0 + 12.0 * t, speed_mps=12.0))
        est.observe(t, 2000.0 + 12.0 * t)
    assert mf.last_traffic_factor == pytest.approx(est.factor(60.0), rel=1e-12)
    assert mf.last_traffic_factor < 0.8
