"""A repository script (bench/, scripts/) loaded as a module by the tests that check it."""

import importlib.util
from pathlib import Path
from types import ModuleType

REPO = Path(__file__).resolve().parents[1]


def script_module(relative_path: str, name: str) -> ModuleType:
    """The script at ``relative_path`` (from the repository root) executed as the module
    ``name``; its own imports by path (bench/machine.py, bench/sessions.py) work as when a
    user runs it."""
    spec = importlib.util.spec_from_file_location(name, REPO / relative_path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
