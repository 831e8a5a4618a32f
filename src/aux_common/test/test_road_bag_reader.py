"""Reading a road bag back: route profile, trace for the oracle, GPS fixes."""
import numpy as np
import pytest
from support import road_bags

from aux_common.bagio import BagError
from aux_common.road_bag import read_road_bag
from aux_predictor import synthetic
from aux_predictor.geo import position_at_distance

EPOCH_S = 1_700_000_000


def write_bag(path, route, n=20, with_profile=True):
    """
    A road bag on ``route`` from 500 m at 20 m/s, with a GPS dropout at k = 5.

    The writer writes every fix with a fix, so the dropout (no fix) is made in a copy; unless ``with_profile``, the copy
    has no route/profile.
    """
    t = np.arange(n, dtype=float)
    s = 500.0 + 20.0 * t
    lat, lon = position_at_distance(route, s)
    k = np.arange(n)
    trace = road_bags.vehicle_trace(
        t, distance_m=s, speed_mps=20.0, altitude_m=100.0, engine_speed_rad_per_s=120.0, engine_torque_nm=900.0,
        fuel_rate_kg_per_s=0.01, fuel_injected=(k % 3).astype(bool), drive_power_w=1e5,
        engine_heat_to_coolant_w=1e3 * k, retarder_heat_w=5.0, charge_air_heat_w=2e4, ambient_temp_degc=22.0,
        electrical_load_w=900.0 + k)
    road_bags.write(path.with_name(path.name + '_valid'), route, trace)

    def no_fix_at_5(topic, k, msg):
        if topic == 'gps/fix' and k == 5:
            msg.status.status = -1          # STATUS_NO_FIX
    road_bags.copy_bag(path.with_name(path.name + '_valid'), path, edit=no_fix_at_5,
                       drop_topics=() if with_profile else ('route/profile',))
    return t, s, lat, lon


def test_read_road_bag_round_trip(tmp_path):
    route = synthetic.straight_route(length_m=5000.0)
    t, s, lat, lon = write_bag(tmp_path / 'bag', route)
    bag = read_road_bag(tmp_path / 'bag')
    assert bag.route.name == 'straight' and np.array_equal(bag.route.distance_m, route.distance_m)
    assert np.array_equal(bag.trace.time_s, t) and np.array_equal(bag.trace.distance_m, s)
    assert np.array_equal(bag.trace.electrical_load_w, 900.0 + np.arange(20))
    assert np.array_equal(bag.trace.engine_heat_to_coolant_w, 1e3 * np.arange(20))
    assert bag.stamp_offset_s == pytest.approx(EPOCH_S)
    # The no-fix message (k = 5) is dropped.
    assert len(bag.fix_time_s) == 19 and 5.0 not in bag.fix_time_s
    assert np.allclose(bag.fix_latitude_deg, np.delete(lat, 5))


def test_bag_without_route_profile_is_refused(tmp_path):
    write_bag(tmp_path / 'bag', synthetic.straight_route(length_m=5000.0), with_profile=False)
    with pytest.raises(BagError, match='route/profile'):
        read_road_bag(tmp_path / 'bag', require_route=True)
    bag = read_road_bag(tmp_path / 'bag')          # the vehicle part alone (calibration recordings)
    assert bag.route is None and len(bag.trace) == 20


def test_read_road_bag_without_fixes_has_the_same_trace_and_route(tmp_path):
    route = synthetic.straight_route(length_m=5000.0)
    write_bag(tmp_path / 'bag', route)
    full = read_road_bag(tmp_path / 'bag', require_route=True)
    bag = read_road_bag(tmp_path / 'bag', require_route=True, with_fixes=False)
    for field in ('time_s', 'distance_m', 'speed_mps', 'fuel_injected', 'electrical_load_w',
                  'engine_heat_to_coolant_w'):
        assert np.array_equal(getattr(bag.trace, field), getattr(full.trace, field)), field
    assert np.array_equal(bag.stamps_ns, full.stamps_ns) and bag.stamp_offset_s == full.stamp_offset_s
    assert np.array_equal(bag.route.distance_m, route.distance_m)
    assert len(full.fix_time_s) == 19 and len(bag.fix_time_s) == 0 and len(bag.fix_latitude_deg) == 0


def test_the_route_profile_read_alone_is_the_route_of_the_whole_bag(tmp_path):
    from aux_common.road_bag import read_route_profile
    route = synthetic.straight_route(length_m=5000.0)
    write_bag(tmp_path / 'bag', route)
    alone, full = read_route_profile(tmp_path / 'bag'), read_road_bag(tmp_path / 'bag').route
    assert alone.name == full.name == 'straight'
    for field in ('distance_m', 'altitude_m', 'grade', 'speed_limit_mps', 'latitude_deg', 'longitude_deg'):
        assert np.array_equal(getattr(alone, field), getattr(full, field)), field
    write_bag(tmp_path / 'bare', route, with_profile=False)
    assert read_route_profile(tmp_path / 'bare') is None
    with pytest.raises(BagError, match='not a rosbag2 bag'):
        read_route_profile(tmp_path / 'nothing')
