"""Test harness: isolated DDS per session, one rclpy Context per test.

The session picks a ROS_DOMAIN_ID no other live test session on this machine holds and
keeps discovery on the loopback, before rclpy or any child process starts, so that
parallel runs and stray nodes never see each other's traffic.
"""

import fcntl
import os
from pathlib import Path
import sys

import pytest
from ros_helpers import INSTALL_DIR

# Domain IDs 1..100 keep every participant's ports inside the Linux default range.
_DOMAIN_IDS = range(1, 101)
_LOCK_DIR = Path('/tmp/sa_test_domain_locks')


def _claim_domain_id():
    """Hold an flock on one domain's lock file for the life of this process."""
    _LOCK_DIR.mkdir(exist_ok=True)
    start = os.getpid() % len(_DOMAIN_IDS)
    for offset in range(len(_DOMAIN_IDS)):
        domain_id = _DOMAIN_IDS[(start + offset) % len(_DOMAIN_IDS)]
        handle = open(_LOCK_DIR / f'{domain_id}.lock', 'w')  # noqa: SIM115 - kept open
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            continue
        return domain_id, handle
    raise RuntimeError('no free ROS_DOMAIN_ID in 1..100 for this test session')


DOMAIN_ID, _DOMAIN_LOCK = _claim_domain_id()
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
