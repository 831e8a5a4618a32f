"""The Predictor facade: call sequence, bad input kept out, diagnostic status, oracle mode."""
import math

import numpy as np
import pytest
from test_forecast import FakeSimulation, make_trace

from aux_common.road_bag import route_from_profile, RouteProfileError
from aux_predictor import synthetic
from aux_predictor.geo import position_at_distance
from aux_predictor.predictor import ERROR, OK, Predictor, PredictorConfig, WARN


@pytest.fixture()
def route():
    return synthetic.straight_route()


def drive(p, route, t_end, t0=0.0, s0=1000.0, v=20.0):
    """Vehicle states at 10 Hz and exact fixes at 1 Hz from s0 at speed v."""
    for t in np.arange(t0, t_end, 0.1):
        p.update_vehicle_state(t, v, ambient_temp_degc=28.0, time_s=t)
        if abs(t - round(t)) < 1e-6:
            lat, lon = position_at_distance(route, s0 + v * (t - t0))
            p.update_fix(t, float(lat), float(lon))


def test_predict_starts_from_the_matched_position_and_measured_speed(route):
    sim = FakeSimulation()
    p = Predictor(PredictorConfig(sim_dt_s=1.0), route=route, simulate=sim)
    assert p.predict(0.0, np.arange(0.0, 60.0)) is None and 'no position' in p.status().last_error
    drive(p, route, 30.0)
    fc = p.predict(30.0, np.arange(0.0, 60.0))
    assert fc is not None and fc.source == 'map'
    assert sim.calls[-1]['start_distance_m'] == pytest.approx(1000.0 + 20.0 * 30.0, abs=1.0)
    assert sim.calls[-1]['start_speed_mps'] == pytest.approx(20.0)
    assert sim.calls[-1]['ambient_temp_degc'] == 28.0
    assert fc.confidence > 0.9
    st = p.status(30.0)
    assert st.level == OK and st.matcher_state == 'locked'
    assert dict(st.key_values())['route'] == 'straight'


def test_bad_route_profile_is_refused_and_the_previous_route_kept(route):
    p = Predictor(route=route, simulate=FakeSimulation())
    drive(p, route, 10.0)
    before = p.status(10.0).distance_m
    assert not p.set_route_profile('one', [0.0], [0.0], [0.0], [20.0], [0.0])
    assert 'at least 2' in p.status().last_error
    assert p.route.name == 'straight' and p.status(10.0).distance_m == before
    # The same map delivered again (latched topic) keeps the estimate.
    assert p.set_route_profile(route.name, route.distance_m, route.altitude_m, route.grade, route.speed_limit_mps,
                               route.stop_duration_s, route.latitude_deg, route.longitude_deg)
    assert p.status(10.0).distance_m == before


@pytest.mark.parametrize('kwargs, what', [
    ({'distance_m': [0.0, 1.0], 'altitude_m': [0.0], 'grade': [0, 0], 'speed_limit_mps': [1, 1],
      'stop_duration_s': [0, 0]}, 'altitude_m has 1'),
    ({'distance_m': [0.0, 0.0], 'altitude_m': [0, 0], 'grade': [0, 0], 'speed_limit_mps': [1, 1],
      'stop_duration_s': [0, 0]}, 'increase'),
    ({'distance_m': [0.0, 1.0], 'altitude_m': [0, math.nan], 'grade': [0, 0], 'speed_limit_mps': [1, 1],
      'stop_duration_s': [0, 0]}, 'non-finite'),
    ({'distance_m': [0.0, 1.0], 'altitude_m': [0, 0], 'grade': [0, 0], 'speed_limit_mps': [1, 1],
      'stop_duration_s': [0, 0], 'latitude_deg': [50.0, 50.0], 'longitude_deg': []}, 'both or neither'),
])
def test_route_profile_checks(kwargs, what):
    with pytest.raises(RouteProfileError, match=what):
        route_from_profile('r', **kwargs)


def test_bad_fixes_are_diagnosed_and_the_estimate_kept(route):
    p = Predictor(route=route, simulate=FakeSimulation())
    drive(p, route, 20.0)
    before = p.status(20.0)
    res = p.update_fix(20.0, math.nan, 8.0)
    assert not res.accepted and 'not finite' in p.status(20.0).last_rejection
    res = p.update_fix(20.0, 51.0, 8.0)   # ~100 km away
    assert not res.accepted and 'from the road' in res.reason
    res = p.update_fix(20.0, 50.0, 8.0, status=-1)
    assert not res.accepted and 'no fix' in res.reason
    after = p.status(20.0)
    assert after.distance_m == before.distance_m and after.fixes_rejected == before.fixes_rejected + 3
    assert after.level == OK


def test_receiver_covariance_widens_the_gate(route):
    s_true = 1000.0 + 20.0 * 20.0
    lat, lon = position_at_distance(route, s_true + 60.0)     # 60 m ahead of the truth
    results = {}
    for name, cov in (('default', None), ('wide', [1e4, 0, 0, 0, 1e4, 0, 0, 0, 1e4])):
        p = Predictor(route=route, simulate=FakeSimulation())
        drive(p, route, 20.0)
        results[name] = p.update_fix(20.0, float(lat), float(lon), position_covariance=cov,
                                     covariance_type=0 if cov is None else 2).accepted
    assert results == {'default': False, 'wide': True}


def test_status_levels(route):
    p = Predictor(simulate=FakeSimulation())
    assert p.status().level == ERROR
    p.set_route(route)
    assert p.status(0.0).level == WARN and 'waiting' in p.status(0.0).message
    drive(p, route, 10.0)
    assert p.status(10.0).level == OK
    for t in np.arange(10.0, 60.0, 0.1):
        p.update_vehicle_state(t, 20.0)
    st = p.status(60.0)
    assert st.level == WARN and 'dead reckoning' in st.message and st.age_of_last_fix_s == pytest.approx(51.0)


def test_oracle_mode_reads_the_recorded_future_by_route_time(route):
    trace = make_trace()
    p = Predictor(PredictorConfig(mode='oracle'), route=route, oracle_trace=trace)
    assert p.predict(0.0, np.arange(0.0, 10.0)) is None and 'time_s' in p.status().last_error
    p.update_vehicle_state(1000.0, 20.0, time_s=200.0)     # stamp 1000 s is route time 200 s
    fc = p.predict(1010.0, np.arange(0.0, 10.0))
    assert np.array_equal(fc.v3_vehicle_speed_mps, trace.speed_mps[210:220])
    assert fc.source == 'oracle' and p.status().level == OK
    # near the trace's end the forecast stops with it (the message then tells the controller the route ends)
    n = len(trace)
    end_time_s = float(trace.time_s[-1])
    p.update_vehicle_state(2000.0, 20.0, time_s=end_time_s - 4.0)
    fc = p.predict(2000.0, np.arange(0.0, 10.0))
    assert len(fc.time_from_stamp_s) == 5 and len(fc.fuel_injected) == 5 and len(fc.drive_power_w) == 5
    assert np.array_equal(fc.v3_vehicle_speed_mps, trace.speed_mps[n - 5:])
    assert len(p.predict(2000.0, np.arange(0.0, 4.0)).time_from_stamp_s) == 4   # all inside: nothing cut


def test_parameters_round_trip_through_the_yaml_and_unknown_names_are_refused():
    import pathlib

    import yaml

    from aux_predictor.predictor import config_from_parameters, parameter_defaults
    path = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'predictor.yaml'
    doc = yaml.safe_load(path.read_text())['predictor']['ros__parameters']
    groups = ('matcher', 'traffic', 'trust', 'mass')
    flat = {k: v for k, v in doc.items() if k not in groups}
    for group in groups:
        flat.update({f'{group}.{k}': v for k, v in doc[group].items()})
    assert flat == parameter_defaults()
    assert config_from_parameters(flat) == PredictorConfig()
    cfg = config_from_parameters({'mode': 'oracle', 'matcher.gps_sigma_m': 3})
    assert cfg.mode == 'oracle' and cfg.matcher.gps_sigma_m == 3.0
    with pytest.raises(ValueError, match='matcher.nonsense'):
        config_from_parameters({'matcher.nonsense': 1.0})
    with pytest.raises(ValueError, match='mode'):
        config_from_parameters({'mode': 'crystal_ball'})
    with pytest.raises(ValueError, match='gps_sigma_m'):
        config_from_parameters({'matcher.gps_sigma_m': -1.0})
    cfg = config_from_parameters({'traffic.decay_tau_s': 300, 'trust.enabled': False})
    assert cfg.traffic.decay_tau_s == 300.0 and not cfg.trust.enabled
    with pytest.raises(ValueError, match='traffic.enabled'):
        config_from_parameters({'traffic.enabled': 'yes'})
    with pytest.raises(ValueError, match='decay_tau_s'):
        config_from_parameters({'traffic.decay_tau_s': -1.0})


@pytest.mark.parametrize('estimate_mass', [True, False])
def test_vehicle_states_with_drive_power_weigh_the_truck_and_the_forecast_uses_the_mass(route, estimate_mass):
    from test_mass_estimation import hand_samples

    from aux_truck.vehicle import load_vehicle
    veh = load_vehicle()
    sim = FakeSimulation()
    p = Predictor(PredictorConfig(estimate_mass=estimate_mass), route=route, vehicle=veh, simulate=sim)
    for t, v, grade, gear, power in hand_samples(veh, 52000.0, 300):
        assert p.update_vehicle_state(t, v, 28.0, t, acceleration_mps2=0.0, grade=grade, gear=gear,
                                      drive_power_w=power, fuel_injected=True, retarder_power_w=0.0)
    # a bad sample is refused for the estimate, named in the status, and the state itself still counts
    assert p.update_vehicle_state(300.0, 20.0, 28.0, 300.0, acceleration_mps2=0.2, grade=0.0, gear=12,
                                  drive_power_w=math.nan, fuel_injected=True, retarder_power_w=0.0)
    drive(p, route, 330.0, t0=300.0)
    assert p.predict(330.0, np.arange(0.0, 60.0)) is not None
    kv = dict(p.status(330.0).key_values())
    if estimate_mass:
        assert sim.calls[-1]['vehicle'].mass_kg == pytest.approx(52000.0, abs=2.0)
        assert kv['mass_trusted'] == 'true' and abs(float(kv['mass_kg']) - 52000.0) <= 2.0
        assert kv['mass_in_use_kg'] == kv['mass_kg']
        assert 'drive_power_w is not a finite number' in kv['mass_last_rejection']
    else:   # off: the assumed vehicle itself, nothing estimated
        assert sim.calls[-1]['vehicle'] is veh and 'mass_kg' not in kv and p.mass_estimate() is None


def test_vehicle_states_without_drive_power_keep_the_assumed_vehicle(route):
    from aux_truck.vehicle import load_vehicle
    veh = load_vehicle()
    sim = FakeSimulation()
    p = Predictor(PredictorConfig(), route=route, vehicle=veh, simulate=sim)
    drive(p, route, 30.0)
    assert p.predict(30.0, np.arange(0.0, 60.0)) is not None
    assert sim.calls[-1]['vehicle'] is veh and p.mass_estimate() is None
    with pytest.raises(ValueError, match='estimate_mass'):
        PredictorConfig(estimate_mass='yes')
