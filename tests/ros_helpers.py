"""Helpers shared by the tests: spinning with a deadline, installed executables."""

from pathlib import Path
import time

REPO_ROOT = Path(__file__).resolve().parents[1]
INSTALL_DIR = REPO_ROOT / 'ros2_ws' / 'install'


def spin_until(executor, predicate, timeout_s):
    """Spin ``executor`` until ``predicate()`` is true; return whether it became true."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        executor.spin_once(timeout_sec=0.05)
    return predicate()


def installed_executable(package, executable):
    """Path of an ament_python executable after the colcon build."""
    return INSTALL_DIR / package / 'lib' / package / executable
