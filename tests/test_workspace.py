"""The workspace builds what setup.py promises, colcon.meta takes effect, lint is clean."""

import ast
import os
from pathlib import Path
import shutil
import subprocess
import xml.etree.ElementTree as ElementTree

import pytest
from ros_helpers import console_scripts, INSTALL_DIR, installed_executable, REPO_ROOT, SRC_DIR

PACKAGES = ('joystick_bridge', 'shared_autonomy_planner', 'pusher_sim')


ALL_EXECUTABLES = [(pkg, exe) for pkg in PACKAGES for exe in console_scripts(pkg)]


@pytest.mark.parametrize('package', PACKAGES)
def test_package_is_ament_python_format_3(package):
    root = ElementTree.parse(SRC_DIR / package / 'package.xml').getroot()
    assert root.get('format') == '3'
    assert root.findtext('name') == package
    assert root.find('export/build_type').text == 'ament_python'
    assert (SRC_DIR / package / 'resource' / package).is_file()
    depends = {element.text for element in root.findall('exec_depend')}
    assert 'rclpy' in depends
    assert (INSTALL_DIR / package / 'share' / package / 'package.xml').exists()


@pytest.mark.parametrize(('package', 'executable'), ALL_EXECUTABLES)
def test_every_console_script_is_installed_where_ros2_run_looks(package, executable):
    path = installed_executable(package, executable)
    assert path.is_file(), f'{path} missing after colcon build'
    assert os.access(path, os.X_OK)


def test_colcon_meta_hook_puts_cli_directory_on_path():
    # colcon.meta adds a hook to shared_autonomy_planner; without colcon-metadata the
    # file is silently ignored and this directory would not be on PATH.
    cli_dir = INSTALL_DIR / 'shared_autonomy_planner' / 'lib' / 'shared_autonomy_planner'
    dsv = INSTALL_DIR / 'shared_autonomy_planner' / 'share' / 'shared_autonomy_planner'
    assert 'hook/cli_path.dsv' in (dsv / 'package.dsv').read_text()
    path = subprocess.run(
        ['bash', '-c', f'source {INSTALL_DIR}/setup.bash && echo "$PATH"'],
        capture_output=True, text=True, check=True, env={'PATH': '/usr/bin:/bin'},
    ).stdout
    assert str(cli_dir) in path.strip().split(':')


ROS_LAYER = ('nodes', 'harness')   # the ROS side of shared_autonomy_planner


def test_core_imports_no_ros():
    """The core library is ROS-free: only nodes/ and harness/ import rclpy or messages."""
    core = SRC_DIR / 'shared_autonomy_planner' / 'shared_autonomy_planner'
    ros_modules = ('rclpy', 'sensor_msgs', 'trajectory_msgs', 'geometry_msgs', 'std_msgs',
                   'diagnostic_msgs', 'visualization_msgs', 'builtin_interfaces',
                   'pusher_sim', 'joystick_bridge')
    offenders = []
    for path in core.rglob('*.py'):
        if path.relative_to(core).parts[0] in ROS_LAYER:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            offenders += [f'{path.name}: {n}' for n in names if n.split('.')[0] in ros_modules]
    assert offenders == []


def _imported_modules(path):
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            yield node.module


def test_no_node_imports_the_harness():
    """The graph harness (watcher, domain claim, processes) serves tests and demos only."""
    node_files = [*(SRC_DIR / 'shared_autonomy_planner' / 'shared_autonomy_planner' / 'nodes')
                  .glob('*.py'), *(SRC_DIR / 'pusher_sim' / 'pusher_sim').glob('*.py')]
    offenders = [f'{path.name}: {name}' for path in node_files
                 for name in _imported_modules(path)
                 if name.startswith('shared_autonomy_planner.harness')]
    assert offenders == []


def test_every_node_declares_through_the_shared_helpers():
    """One parameter declaration, one entry point and one set of converters for all nodes."""
    modules = [*(SRC_DIR / 'shared_autonomy_planner' / 'shared_autonomy_planner' / 'nodes')
               .glob('*_node.py'), SRC_DIR / 'pusher_sim' / 'pusher_sim' / 'nextage_sim_node.py']
    for path in modules:
        text = path.read_text()
        imported = set(_imported_modules(path))
        assert 'shared_autonomy_planner.nodes.parameters' in imported, path.name
        assert 'shared_autonomy_planner.nodes.entry' in imported, path.name
        for private_copy in ('QoSProfile(', 'ParameterDescriptor(', 'InvalidParameterType',
                             'def _quaternion', 'def _trajectory_lists'):
            assert private_copy not in text, f'{path.name} has its own {private_copy}'


def test_ruff_lint_is_clean():
    ruff = shutil.which('ruff')
    assert ruff, 'ruff is pinned in requirements.txt and must be in the venv'
    result = subprocess.run([ruff, 'check', '--no-cache', str(REPO_ROOT)],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_requirements_are_exact_pins():
    for name in ('requirements.in', 'requirements.txt'):
        for line in Path(REPO_ROOT / name).read_text().splitlines():
            line = line.split('#')[0].strip()
            if line:
                assert '==' in line, f'{name}: {line!r} is not pinned to an exact version'


def test_repository_config_and_sessions_are_links_into_the_packages():
    """One copy of each file: config/ and data/sessions/ only point into the packages."""
    for top in ('config', 'data/sessions'):
        for path in (REPO_ROOT / top).rglob('*'):
            if path.is_dir() and not path.is_symlink():
                continue
            assert path.is_symlink(), f'{path} is a file of its own: move it into its package'
            target = path.resolve()
            assert target.is_relative_to(SRC_DIR), f'{path} -> {target}'
            assert not Path(os.readlink(path)).is_absolute(), f'{path}: use a relative link'


@pytest.mark.parametrize('package', PACKAGES)
def test_data_files_come_from_inside_the_package(package):
    text = (SRC_DIR / package / 'setup.py').read_text()
    assert '../' not in text, f'{package}/setup.py installs a file from outside the package'


OUR_PACKAGES = PACKAGES


def _project_imports(path: Path) -> set:
    """Every module of our packages that ``path`` imports, at any depth of the file."""
    modules = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        else:
            continue
        modules.update(name for name in names if name.split('.')[0] in OUR_PACKAGES)
    return modules


@pytest.mark.parametrize('script', sorted(
    str(path.relative_to(REPO_ROOT))
    for folder in ('bench', 'scripts') for path in (REPO_ROOT / folder).glob('*.py')))
def test_bench_and_script_imports_of_our_packages_resolve(script):
    """A module moved inside a package must not leave a script that fails at run time.

    The scripts import some modules inside their functions (after parsing arguments),
    so a broken import shows only when the script runs: resolve each one here.
    """
    import importlib.util

    missing = []
    for module in sorted(_project_imports(REPO_ROOT / script)):
        try:
            found = importlib.util.find_spec(module) is not None
        except ModuleNotFoundError:
            found = False
        if not found:
            missing.append(module)
    assert not missing, f'{script} imports modules that do not exist: {missing}'
