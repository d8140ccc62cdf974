"""Each package.xml declares exactly what the package's code imports, as rosdep keys."""

import ast
from pathlib import Path
import sys
import xml.etree.ElementTree as ElementTree

import pytest
from ros_helpers import REPO_ROOT
import yaml

SRC_DIR = REPO_ROOT / 'ros2_ws' / 'src'
PACKAGES = ('joystick_bridge', 'pusher_sim', 'shared_autonomy_planner')
# Python module -> rosdep key (ROS packages keep their names). The pip-only ones use the
# `-pip` keys that ros2_ws/rosdep.yaml defines.
ROSDEP_KEYS = {
    'numpy': 'python3-numpy',
    'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib',
    'tqdm': 'python3-tqdm',
    'pinocchio': 'pinocchio',
    'casadi': 'python3-casadi-pip',
    'ompl': 'python3-ompl-pip',
    'rosbags': 'python3-rosbags-pip',
    'mujoco': 'python3-mujoco-pip',
    'dask': 'python3-dask-pip',
    'distributed': 'python3-dask-pip',
}


def imported_top_level_modules(package):
    modules = set()
    for path in (SRC_DIR / package / package).rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                modules |= {alias.name.split('.')[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                modules.add(node.module.split('.')[0])
    return {name for name in modules
            if name not in sys.stdlib_module_names and name != package}


def exec_depends(package, kind='exec_depend'):
    root = ElementTree.parse(SRC_DIR / package / 'package.xml').getroot()
    return {element.text for element in root.findall(kind)}


@pytest.mark.parametrize('package', PACKAGES)
def test_package_xml_declares_every_import_and_nothing_else(package):
    needed = {ROSDEP_KEYS.get(name, name) for name in imported_top_level_modules(package)}
    declared = exec_depends(package)
    assert needed - declared == set(), f'{package}: imported but not declared'
    assert declared - needed == set(), f'{package}: declared but not imported'


def test_joystick_bridge_stands_alone_and_the_core_needs_no_package_of_ours_but_itself():
    assert 'shared_autonomy_planner' not in imported_top_level_modules('joystick_bridge')
    assert 'pusher_sim' not in imported_top_level_modules('joystick_bridge')
    assert imported_top_level_modules('shared_autonomy_planner').isdisjoint(
        {'pusher_sim', 'joystick_bridge'})


def test_every_pip_key_is_defined_for_rosdep_and_documented():
    defined = yaml.safe_load((REPO_ROOT / 'ros2_ws' / 'rosdep.yaml').read_text())
    install_doc = (REPO_ROOT / 'docs' / 'ros-install.md').read_text()
    readme = (REPO_ROOT / 'README.md').read_text()
    pip_keys = {key for package in PACKAGES for kind in ('exec_depend', 'test_depend')
                for key in exec_depends(package, kind) if key.endswith('-pip')}
    assert pip_keys == set(defined)
    for key in pip_keys:
        assert defined[key]['ubuntu']['pip']['packages'], key
        assert key in install_doc, f'{key} is not documented in docs/ros-install.md'
        for name in defined[key]['ubuntu']['pip']['packages']:
            pinned = [line for line in Path(REPO_ROOT / 'requirements.txt').read_text()
                      .splitlines() if line.lower().startswith(f'{name}==')]
            assert pinned, f'{name} is not pinned in requirements.txt'
            assert pinned[0] in install_doc, f'docs/ros-install.md must pin {pinned[0]}'
            assert pinned[0] in readme, f"README's full-install steps must pin {pinned[0]}"


def test_the_bag_recovery_both_packages_carry_is_one_file():
    # decision 0012: neither package may import the other, so each carries bag_recovery.py
    bridge = SRC_DIR / 'joystick_bridge' / 'joystick_bridge' / 'bag_recovery.py'
    core = SRC_DIR / 'shared_autonomy_planner' / 'shared_autonomy_planner' / 'bag_recovery.py'
    assert core.read_bytes() == bridge.read_bytes(), \
        'the two copies of bag_recovery.py differ: change both alike'
    assert imported_top_level_modules_of(core) <= sys.stdlib_module_names


def imported_top_level_modules_of(path):
    modules = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            modules |= {alias.name.split('.')[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            modules.add(node.module.split('.')[0])
    return modules
