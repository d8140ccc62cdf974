"""Every module of pusher_sim imports (what `colcon test` checks first)."""

import importlib
import pkgutil

import pusher_sim


def test_every_module_imports():
    prefix = pusher_sim.__name__ + '.'
    names = [info.name for info in pkgutil.walk_packages(pusher_sim.__path__, prefix)]
    assert names, 'no modules found'
    for name in names:
        importlib.import_module(name)
