"""Lint of this package as `colcon test` runs it: ruff, with the repository's ruff.toml.

ruff finds the nearest ruff.toml above the files it checks (the repository's, which holds
the ROS linters' style: 99 columns, single quotes, Google import order).
"""

from pathlib import Path
import shutil
import subprocess
import xml.etree.ElementTree as ElementTree

import pytest

PACKAGE_DIR = Path(__file__).resolve().parents[1]


def test_ruff_finds_nothing():
    ruff = shutil.which('ruff')
    if ruff is None:
        pytest.skip('ruff is not installed (pip install ruff==0.17.7)')
    result = subprocess.run([ruff, 'check', '--no-cache', str(PACKAGE_DIR)],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_package_xml_is_format_3_and_names_this_package():
    root = ElementTree.parse(PACKAGE_DIR / 'package.xml').getroot()
    assert root.get('format') == '3'
    assert root.findtext('name') == 'shared_autonomy_planner'
    assert root.findtext('export/build_type') == 'ament_python'
