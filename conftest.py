"""
Fixtures shared by every test (``tests/`` and ``src/*/test/``).

* A private DDS domain per test process: the id is reserved with domain_coordinator when this file is
  imported (once per pytest process, so once per pytest-xdist worker) and put in ``ROS_DOMAIN_ID``,
  which the nodes a test starts inherit; discovery stays on this machine.
* ``ros_context``: a private rclpy Context per test; ``repo_root``; ``bad_inputs``: the bad-input
  corpus directory (``tests/bad_inputs``).
* Session-scoped data read or made once per process: the bundled road bags on the controller's grid
  (``bundled_road``) and their routes (``bundled_route``), the short synthetic road bag of the graph
  tests (``short_hill_bag``).
* ``tests/`` goes on the import path, so that every test imports the shared helpers as
  ``support.<module>`` (``tests/support/``).
"""
import os
import pathlib
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT / 'tests'))


def _reserve_domain():
    from domain_coordinator import domain_id
    ctx = domain_id()
    return ctx, ctx.__enter__()


_DOMAIN_CTX, DOMAIN_ID = _reserve_domain()
os.environ['ROS_DOMAIN_ID'] = str(DOMAIN_ID)
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'


def pytest_sessionfinish(session, exitstatus):
    try:
        _DOMAIN_CTX.__exit__(None, None, None)
    except Exception:  # noqa: BLE001
        pass


@pytest.fixture(scope='session')
def domain_id():
    return DOMAIN_ID


@pytest.fixture(autouse=True)
def _own_domain_for_tests_that_start_nodes(request):
    """
    A test that starts nodes (marker ``processes``) gets a ROS domain of its own.

    A node an earlier test stopped or killed stays in DDS discovery for a while: in the same domain it
    was counted as a second publisher, or a publisher matched it and published before the new node
    had subscribed (both seen in full -n 2 runs).
    """
    if request.node.get_closest_marker('processes') is None:
        yield
        return
    from domain_coordinator import domain_id as reserve
    before = os.environ['ROS_DOMAIN_ID']
    with reserve() as dom:
        os.environ['ROS_DOMAIN_ID'] = str(dom)
        try:
            yield
        finally:
            os.environ['ROS_DOMAIN_ID'] = before


@pytest.fixture()
def ros_context():
    """A private rclpy Context, shut down after the test."""
    from rclpy.context import Context
    with Context() as ctx:
        yield ctx


@pytest.fixture(scope='session')
def repo_root():
    return ROOT


@pytest.fixture(scope='session')
def bad_inputs():
    """The bad-input corpus: ``routes/`` and ``params/`` (tests/bad_inputs/README.md lists the cases)."""
    return ROOT / 'tests' / 'bad_inputs'


def _bundled_bag(name):
    bag = ROOT / 'bags' / name
    if not bag.is_dir():
        pytest.skip(f'bundled road bag {name} not present')
    return bag


@pytest.fixture(scope='session')
def bundled_bag():
    """The path of a bundled road bag (bags/NAME); skips the test when it is not there."""
    return _bundled_bag


@pytest.fixture(scope='session')
def bundled_road():
    """
    A bundled road bag on the controller's grid (aux_bringup.closed_loop.RoadData), read once per session.

    Called as ``bundled_road('koblenz_trier')``. Tests take slices of it (``RoadData.slice``).
    """
    cache = {}

    def get(name):
        if name not in cache:
            from aux_bringup.closed_loop import read_road
            cache[name] = read_road(_bundled_bag(name))
        return cache[name]
    return get


@pytest.fixture(scope='session')
def bundled_route():
    """The route (from route/profile) of a bundled road bag, read once per session."""
    cache = {}

    def get(name):
        if name not in cache:
            from aux_common.road_bag import read_road_bag
            cache[name] = read_road_bag(_bundled_bag(name), require_route=True).route
        return cache[name]
    return get


@pytest.fixture(scope='session')
def short_hill_bag(tmp_path_factory):
    """
    The short synthetic road bag, written once per session.

    support.road_bags.short_hill_route, about 15 minutes of driving; tests read it, none writes into it.
    """
    from support.road_bags import write_short_hill_bag
    return write_short_hill_bag(tmp_path_factory.mktemp('road') / 'short_hill')


@pytest.fixture(scope='session')
def route_profile_bag(tmp_path_factory):
    """
    A synthetic road bag of 900 s, written once per session: the closed-loop and run_route tests.

    aux_controller.scenarios.route_profile, seed 2 (flats, climbs, descents without fuel), as a road bag
    (support.road_bags).
    """
    from aux_controller.scenarios import route_profile
    from support.road_bags import write_external_series_bag
    return write_external_series_bag(tmp_path_factory.mktemp('road') / 'route_profile_2',
                                     route_profile(900.0, 1.0, seed=2), 'route_profile_2')


@pytest.fixture(scope='session')
def route_profile_road(route_profile_bag):
    """route_profile_bag on the controller's grid (aux_bringup.closed_loop.read_road)."""
    from aux_bringup.closed_loop import read_road
    return read_road(route_profile_bag)


@pytest.fixture(scope='session')
def route_profile_runs(route_profile_road):
    """
    The in-process closed loop on route_profile_road with three controllers, run once per session.

    (settings, {controller: run}) for traditional, rule_based and optimal control (horizon 300 s, control
    horizon 50 s, the stand-in plant), for the tests that read them (accounting, order, the horizon
    study's reference).
    """
    from aux_bringup.closed_loop import run_closed_loop
    from aux_controller.settings import ControllerSettings
    s = ControllerSettings().replace(horizon_s=300.0, control_horizon_s=50.0)
    return s, {c: run_closed_loop(route_profile_road, c, s) for c in ('traditional', 'rule_based', 'optimal')}


# ------------------------------------------------------------------------------------------------
# pytest-xdist (`python -m pytest -n 2 --dist loadgroup`): the tests go to the workers in units, and a
# unit runs on one worker. A unit is a test module (its module-scoped fixtures, a graph run, a model
# fit, solvers, are then built once), or one of the groups below. The tests that run the whole graph
# are one unit, so they run one after the other: in -n 2 runs where two graphs ran at once (with other
# work on the machine), the fault tests' timing failed (a killed controller that had not yet sent a
# command, stale predictions, a lossy run's energy 5.4 % off). The units are handed out in this order:
# the graph unit, the other tests that start processes, the other slow tests, the rest in collection
# order; so the longest unit starts at once and the other worker works through the rest beside it.
# Without -n none of this applies.

GROUPS = {   # node id prefix -> unit (first match)
    'tests/test_faults.py': 'graph',
    'tests/test_graph.py': 'graph',
    'src/aux_bringup/test/test_closed_loop.py': 'route_profile_runs',   # both read the session's runs
    'src/aux_bringup/test/test_studies.py': 'route_profile_runs',
}
FIRST = ('graph',)


def _unit(item):
    return next((g for prefix, g in GROUPS.items() if item.nodeid.startswith(prefix)), item.nodeid.split('::')[0])


def _rank(item):
    unit = _unit(item)
    if unit in FIRST:
        return FIRST.index(unit)
    if item.get_closest_marker('processes') is not None:
        return len(FIRST)
    if item.get_closest_marker('slow') is not None:
        return len(FIRST) + 1
    return len(FIRST) + 2


def _distributed(config):
    # the controller knows the --dist mode; its workers (which collect, so they order the tests) carry
    # the controller's command line in workerinput
    if hasattr(config, 'workerinput'):
        argv = config.workerinput.get('mainargv', [])
        return 'loadgroup' in argv or '--dist=loadgroup' in argv
    return getattr(config.option, 'dist', 'no') == 'loadgroup'


def pytest_configure(config):
    if _distributed(config):
        config.option.loadscopereorder = False     # keep the order below (xdist would sort units by size)


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(config, items):
    if not _distributed(config):
        return
    rank = {}
    for item in items:
        item.add_marker(pytest.mark.xdist_group(_unit(item)))
        rank[_unit(item)] = min(rank.get(_unit(item), 99), _rank(item))   # a unit's rank: its most urgent test's
    order = {id(item): k for k, item in enumerate(items)}
    items.sort(key=lambda item: (rank[_unit(item)], order[id(item)]))
