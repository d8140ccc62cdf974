"""Every module of joystick_bridge imports (what `colcon test` checks first)."""

import importlib
import pkgutil

import joystick_bridge


def test_every_module_imports():
    prefix = joystick_bridge.__name__ + '.'
    names = [info.name for info in pkgutil.walk_packages(joystick_bridge.__path__, prefix)]
    assert names, 'no modules found'
    for name in names:
        importlib.import_module(name)
