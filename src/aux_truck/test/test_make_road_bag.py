"""Road bags: topics, one message per topic per step, stamps, exact GPS from the route, latched profile."""
import pathlib

import numpy as np
import pytest

from aux_common.bagio import read_messages, stamp_ns
from aux_common.road_bag import EPOCH_S, route_coordinates
from aux_common.signals import Route
from aux_truck.road_bag_cli import main as make_road_bag_main, make_road_bag
from aux_truck.routes import bundled_routes, load_route

TOPICS = ['/clock', 'vehicle/state', 'vehicle/external_variables', 'gps/fix', 'route/profile']
# as the bag stores them: fully qualified, as rosbag2 does
QUALIFIED = ['/' + t.lstrip('/') for t in TOPICS]


def short_route(with_coordinates=True):
    s = np.array([0.0, 1000.0, 2000.0, 3000.0])
    lat = np.array([50.0, 50.005, 50.01, 50.02]) if with_coordinates else None
    lon = np.array([7.0, 7.01, 7.02, 7.02]) if with_coordinates else None
    return Route(name='short', distance_m=s, altitude_m=np.array([100.0, 110.0, 110.0, 100.0]),
                 grade=np.array([0.01, 0.0, -0.01, -0.01]), speed_limit_mps=np.full(4, 80 / 3.6),
                 stop_duration_s=np.zeros(4), latitude_deg=lat, longitude_deg=lon)


def test_road_bag_contents(tmp_path):
    route = short_route()
    summary = make_road_bag(route, tmp_path / 'bag')
    n = summary['steps']
    assert summary['messages'] == {t: (1 if t == 'route/profile' else n) for t in TOPICS}
    msgs = list(read_messages(tmp_path / 'bag'))
    profile = [(t, m) for topic, t, m in msgs if topic == '/route/profile']
    assert len(profile) == 1 and profile[0][0] == EPOCH_S * 1_000_000_000
    assert profile[0][1].name == 'short'
    np.testing.assert_array_equal(profile[0][1].latitude_deg, route.latitude_deg)
    states = [(t, m) for topic, t, m in msgs if topic == '/vehicle/state']
    fixes = [(t, m) for topic, t, m in msgs if topic == '/gps/fix']
    clocks = [(t, m) for topic, t, m in msgs if topic == '/clock']
    for t, m in states + fixes:
        assert stamp_ns(m) == t                                    # log time = header stamp
    for k, (t, m) in enumerate(clocks):
        assert t == EPOCH_S * 1_000_000_000 + k * 1_000_000_000
        assert m.clock.sec == EPOCH_S + k
    dist = np.array([m.distance_m for _, m in states])
    lat = np.array([m.latitude for _, m in fixes])
    lon = np.array([m.longitude for _, m in fixes])
    np.testing.assert_array_equal(lat, np.interp(dist, route.distance_m, route.latitude_deg))   # exact, no noise
    np.testing.assert_array_equal(lon, np.interp(dist, route.distance_m, route.longitude_deg))
    assert all(np.isfinite([m.altitude for _, m in fixes]))
    ext = [m for topic, _, m in msgs if topic == '/vehicle/external_variables']
    assert [e.v3_vehicle_speed_mps for e in ext] == [m.speed_mps for _, m in states]


def test_bag_refuses_to_overwrite(tmp_path, capsys):
    (tmp_path / 'bag').mkdir()
    assert make_road_bag_main(['--route', 'vecto_long_haul', '--output', str(tmp_path / 'bag')]) == 2
    assert 'already exists' in capsys.readouterr().err


def test_synthetic_polyline_when_route_has_no_coordinates():
    route = short_route(with_coordinates=False)
    lat, lon = route_coordinates(route)
    assert np.all(np.isfinite(lat)) and np.all(np.isfinite(lon))
    # Great-circle distance between rows equals the road distance (small-angle check).
    r = 6_371_000.0
    dn = np.deg2rad(np.diff(lat)) * r
    de = np.deg2rad(np.diff(lon)) * r * np.cos(np.deg2rad(lat[:-1]))
    np.testing.assert_allclose(np.hypot(dn, de), np.diff(route.distance_m), rtol=1e-3)


BAGS = pathlib.Path(__file__).resolve().parents[3] / 'bags'


@pytest.mark.parametrize('name', bundled_routes())
def test_committed_bags_exist(name):
    bag = BAGS / name
    if not BAGS.is_dir():
        pytest.skip('no bags/ directory beside the sources (installed package)')
    assert (bag / 'metadata.yaml').is_file()
    text = (bag / 'metadata.yaml').read_text()
    for topic in QUALIFIED:
        assert f'name: {topic}' in text
    assert load_route(name).name == name
