"""Test harness: isolated DDS per session, one rclpy Context per test.

Before rclpy or any child process starts, the session claims a ROS_DOMAIN_ID that no
other live test session, demo or benchmark on this machine holds
(shared_autonomy_planner.harness.domain) and keeps discovery on the loopback, so that
parallel runs and stray nodes never see each other's traffic.
"""

import os
import sys

import pytest
from ros_helpers import INSTALL_DIR, REPO_ROOT

try:
    from shared_autonomy_planner.harness.domain import claim_free_domain_id
except ImportError:
    raise SystemExit('the colcon overlay is not sourced: run the suite with `make test` '
                     '(or `source env.sh` first)') from None

DOMAIN_ID = claim_free_domain_id()
os.environ['ROS_DOMAIN_ID'] = str(DOMAIN_ID)
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_STATIC_PEERS', None)
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
os.environ.setdefault('MPLBACKEND', 'Agg')
os.environ['PYTHONUNBUFFERED'] = '1'


def pytest_configure(config):
    if str(INSTALL_DIR) not in os.environ.get('AMENT_PREFIX_PATH', ''):
        raise pytest.UsageError(
            'the colcon overlay is not sourced: run the suite with `make test` '
            '(or `source env.sh` first)')


def pytest_report_header(config):
    return f'ROS_DOMAIN_ID={DOMAIN_ID} ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST'


@pytest.fixture
def ros_context():
    """A fresh rclpy Context, initialised for this test alone and shut down after it."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        context.try_shutdown()


@pytest.fixture
def ros_executor(ros_context):
    """A single-threaded executor bound to the test's own Context."""
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor(context=ros_context)
    try:
        yield executor
    finally:
        executor.shutdown(timeout_sec=1.0)


@pytest.fixture
def child_env():
    """Environment for child processes: the session's domain, unbuffered output."""
    env = dict(os.environ)
    env['PYTHONUNBUFFERED'] = '1'
    return env


@pytest.fixture
def python_exe():
    return sys.executable


# The pushing tests' shared problem: fig4 with the shipped joystick session.

@pytest.fixture(scope='module')
def fig4_short():
    """fig4 at 45 intervals (tests stay fast; bench/push.py runs the full 60)."""
    from dataclasses import replace

    from shared_autonomy_planner.problems.pushing.scenario import Horizon, load_push_scenario

    scenario = load_push_scenario(REPO_ROOT / 'config' / 'scenarios' / 'fig4_channel.yaml')
    return replace(scenario, horizon=Horizon(45, scenario.horizon.duration))


@pytest.fixture(scope='module')
def demonstration(fig4_short):
    """The shipped session data/sessions/fig4_a as a demonstration on ``fig4_short``."""
    from shared_autonomy_planner.heuristics.joystick import (
        demonstration_from_joy_samples,
        read_joy_samples,
    )

    session = REPO_ROOT / 'data' / 'sessions' / 'fig4_a'
    return demonstration_from_joy_samples(read_joy_samples(session), fig4_short)
