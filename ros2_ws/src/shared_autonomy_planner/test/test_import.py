"""Every module of shared_autonomy_planner imports (what `colcon test` checks first)."""

import importlib
import pkgutil

import shared_autonomy_planner


def test_every_module_imports():
    prefix = shared_autonomy_planner.__name__ + '.'
    names = [info.name for info in pkgutil.walk_packages(shared_autonomy_planner.__path__, prefix)]
    assert names, 'no modules found'
    for name in names:
        importlib.import_module(name)
