"""pusher_sim's executable answers --help from its PARAMETERS; all of its modules import.

``nextage_sim --help`` goes through the core's entry point and returns before ROS starts,
so it runs here without a graph (what `colcon test` checks first).
"""

import importlib
import pkgutil

import pusher_sim
from pusher_sim import nextage_sim_node


def test_nextage_sim_help_lists_every_parameter_and_exits_0(capsys):
    assert nextage_sim_node.main(['nextage_sim', '--help']) == 0
    shown = capsys.readouterr().out
    missing = [name for name in nextage_sim_node.PARAMETERS if f'  {name} ' not in shown]
    assert missing == []


def test_both_physics_and_every_module_import():
    for info in pkgutil.walk_packages(pusher_sim.__path__, 'pusher_sim.'):
        importlib.import_module(info.name)
    assert importlib.import_module('pusher_sim.simulation').PHYSICS == ('model', 'mujoco')
