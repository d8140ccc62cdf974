"""joystick_bridge stands alone: every module imports and none loads a package of ours.

The modules are imported in a fresh interpreter, so that what ends up loaded is the
package's own doing and not this test process's (what `colcon test` checks first).
"""

import subprocess
import sys

OTHER_PACKAGES_OF_OURS = {'shared_autonomy_planner', 'pusher_sim'}
IMPORT_ALL = """
import importlib, pkgutil, sys
import joystick_bridge
for info in pkgutil.walk_packages(joystick_bridge.__path__, 'joystick_bridge.'):
    importlib.import_module(info.name)
    print('module', info.name)
print('loaded', *sorted({name.split('.')[0] for name in sys.modules}))
"""


def test_every_module_imports_without_another_package_of_ours():
    result = subprocess.run([sys.executable, '-c', IMPORT_ALL], capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    lines = [line.split() for line in result.stdout.splitlines()]
    modules = {words[1] for words in lines if words[0] == 'module'}
    loaded = {name for words in lines if words[0] == 'loaded' for name in words[1:]}
    assert {'joystick_bridge.nodes.joy_bridge', 'joystick_bridge.nodes.key_joy'} <= modules
    assert loaded & OTHER_PACKAGES_OF_OURS == set()
