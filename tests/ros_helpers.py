"""Helpers shared by the tests: spinning with a deadline, installed executables."""

import ast
from pathlib import Path
import time

REPO_ROOT = Path(__file__).resolve().parents[1]
INSTALL_DIR = REPO_ROOT / 'ros2_ws' / 'install'
SRC_DIR = REPO_ROOT / 'ros2_ws' / 'src'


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


def console_scripts(package):
    """Executable names from the package's setup.py, read without running it."""
    tree = ast.parse((SRC_DIR / package / 'setup.py').read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values, strict=True):
                if isinstance(key, ast.Constant) and key.value == 'console_scripts':
                    return [ast.literal_eval(item).split('=')[0].strip() for item in value.elts]
    return []


def wait_for_line(process, text, timeout_s=90.0):
    """Read ``process``'s stdout until a line holds ``text``: (seen it, what was read).

    Stops early when the process ends; the child's stdout must be a text pipe.
    """
    deadline = time.monotonic() + timeout_s
    seen = []
    while time.monotonic() < deadline:
        line = process.stdout.readline()
        if not line and process.poll() is not None:
            break
        seen.append(line)
        if text in line:
            return True, ''.join(seen)
    return False, ''.join(seen)
