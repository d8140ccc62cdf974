"""The core of shared_autonomy_planner imports without ROS; its ROS side imports with it.

Everything outside ``nodes/`` and ``harness/`` is imported in a fresh interpreter, which
must end with no ROS client library or message package loaded: the one-way import rule
as the running code sees it (what `colcon test` checks first).
"""

import importlib
from pathlib import Path
import subprocess
import sys

import shared_autonomy_planner

ROS_SIDE = ('nodes', 'harness')
ROS_TOP_LEVEL = {'rclpy', 'rcl_interfaces', 'ament_index_python', 'builtin_interfaces',
                 'diagnostic_msgs', 'geometry_msgs', 'sensor_msgs', 'std_msgs',
                 'trajectory_msgs', 'visualization_msgs', 'pusher_sim', 'joystick_bridge'}
PACKAGE_DIR = Path(shared_autonomy_planner.__file__).parent


def module_names(inside_ros_side):
    """Dotted names of the package's modules inside (or outside) nodes/ and harness/."""
    for path in sorted(PACKAGE_DIR.rglob('*.py')):
        parts = path.relative_to(PACKAGE_DIR).with_suffix('').parts
        if parts[-1] == '__init__':
            parts = parts[:-1]
        if parts and (parts[0] in ROS_SIDE) == inside_ros_side:
            yield '.'.join(('shared_autonomy_planner', *parts))


def test_the_core_imports_without_loading_ros():
    core = list(module_names(inside_ros_side=False))
    probe = ('import importlib, sys\n'
             'for name in sys.argv[1:]:\n'
             '    importlib.import_module(name)\n'
             'print(*sorted({name.split(".")[0] for name in sys.modules}))\n')
    result = subprocess.run([sys.executable, '-c', probe, *core], capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert 'shared_autonomy_planner.trajectories' in core
    assert set(result.stdout.split()) & ROS_TOP_LEVEL == set()


def test_every_node_module_has_its_parameters_table_and_main():
    ros_side = list(module_names(inside_ros_side=True))
    nodes = [name for name in ros_side if name.endswith('_node')]
    assert len(nodes) >= 3, ros_side
    for name in ros_side:
        module = importlib.import_module(name)
        if name in nodes:
            assert module.PARAMETERS and callable(module.main), name
