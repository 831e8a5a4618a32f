"""Shared fixtures of the launch-free integration tests: a private DDS domain per test process."""
import os
import pathlib
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(pathlib.Path(__file__).parent))


def _reserve_domain():
    from domain_coordinator import domain_id
    ctx = domain_id()
    return ctx, ctx.__enter__()


_DOMAIN_CTX, DOMAIN_ID = _reserve_domain()
os.environ['ROS_DOMAIN_ID'] = str(DOMAIN_ID)
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'


@pytest.fixture(scope='session')
def domain_id():
    return DOMAIN_ID


@pytest.fixture()
def ros_context():
    """A private rclpy Context, shut down after the test."""
    from rclpy.context import Context
    with Context() as ctx:
        yield ctx


@pytest.fixture(scope='session')
def repo_root():
    return ROOT


def pytest_sessionfinish(session, exitstatus):
    try:
        _DOMAIN_CTX.__exit__(None, None, None)
    except Exception:  # noqa: BLE001
        pass
