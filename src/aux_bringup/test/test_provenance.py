"""What the summaries name besides the figures: the route of a road bag, the software version."""
import pathlib
import subprocess

from aux_bringup.results import run_provenance, software_version


def test_route_name_and_length_come_from_the_road_bags_profile(short_hill_bag):
    from aux_common.road_bag import read_road_bag
    route = read_road_bag(short_hill_bag).route
    p = run_provenance(road_bag=short_hill_bag)
    assert p['route'] == route.name
    assert abs(p['route_length_km'] - (route.distance_m[-1] - route.distance_m[0]) / 1e3) < 1e-12
    assert 15.0 < p['route_length_km'] < 25.0          # the short hill route is about 20 km


def test_the_software_version_is_git_describe_in_a_checkout():
    here = pathlib.Path(__file__).resolve().parent
    git = subprocess.run(['git', 'describe', '--always', '--dirty', '--tags'], cwd=here, capture_output=True,
                         text=True)
    expected = git.stdout.strip() if git.returncode == 0 else None
    version = software_version()
    if expected:
        assert version == expected
    else:
        assert version and version != 'unknown'
