"""Which arm pushes, where its tool is and where the table lies: the configuration of the IK.

The kinematics read nothing robot-specific from code: joint and frame names come from the
URDF and from an ``ArmConfig``, usually loaded from a robot file such as
``config/robot.yaml``:

    root_frame: WAIST                  # frame the table pose is given in (fixed to the world)
    tool:                              # tool tip in the arm's tool parent frame (the flange)
      xyz: [-0.13, 0.0, 0.0]           # m
      rpy: [0.0, -1.5707963267948966, 0.0]   # rad; the tool's +z points out of the tip
    tool_height: 0.02                  # m, tip above the table surface while pushing
    arms:
      right:
        tool_parent: RARM_JOINT5_Link
        ik_joints: [CHEST_JOINT0, RARM_JOINT0, ...]   # the joints the IK may move
        home: {CHEST_JOINT0: 0.0, ...}                # rad, every joint of the robot

The table pose (``table_xyz``, ``table_yaw``) belongs to the cell, not to the robot file,
so it is passed in by whoever loads the file (the nodes read it from their parameters).
"""

from dataclasses import dataclass, field
import math
from pathlib import Path
from types import MappingProxyType

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.scenario_io import load_yaml_mapping


@dataclass(frozen=True)
class ArmConfig:
    """The arm that pushes: its tool, the joints the IK moves, the table it pushes on."""

    tool_parent_frame: str                  # URDF frame the tool is fixed to (the flange)
    ik_joints: tuple[str, ...]              # joints the IK may move; all others hold
    root_frame: str                         # frame fixed to the world that table_xyz is in
    tool_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m, tip in the parent frame
    tool_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)  # rad, +z points out of the tip
    table_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m, table origin in root frame
    table_yaw: float = 0.0                  # rad, table frame about the root's z axis
    tool_height: float = 0.0                # m, tip height above the table while pushing
    home: MappingProxyType = field(default_factory=lambda: MappingProxyType({}))  # rad
    tool_frame: str = 'tool'                # name of the tool frame in the model
    table_frame: str = 'table'              # name of the table frame in the model

    def __post_init__(self):
        for name in ('tool_parent_frame', 'root_frame', 'tool_frame', 'table_frame'):
            value = getattr(self, name)
            if not isinstance(value, str) or not value:
                raise InputError(f'arm config: {name} must be a non-empty string, got {value!r}')
        object.__setattr__(self, 'ik_joints', _joint_names('ik_joints', self.ik_joints))
        for name in ('tool_xyz', 'tool_rpy', 'table_xyz'):
            object.__setattr__(self, name, _finite_vector(name, getattr(self, name), 3))
        object.__setattr__(self, 'table_yaw', _finite_number('table_yaw', self.table_yaw))
        height = _finite_number('tool_height', self.tool_height)
        if height < 0.0:
            raise InputError(f'arm config: tool_height must be >= 0 m, got {height}')
        object.__setattr__(self, 'tool_height', height)
        object.__setattr__(self, 'home', _joint_positions('home', self.home))


def load_arm_config(source, arm, table_xyz=(0.0, 0.0, 0.0), table_yaw=0.0) -> ArmConfig:
    """The ``ArmConfig`` of ``arm`` in a robot file (path or mapping); ``InputError`` if bad."""
    where = str(source) if isinstance(source, (str, Path)) else 'robot config'
    document = load_yaml_mapping(source) if isinstance(source, (str, Path)) else source
    if not isinstance(document, dict):
        raise InputError(f'{where}: expected a mapping at the top level')
    arms = document.get('arms')
    if not isinstance(arms, dict) or not arms:
        raise InputError(f'{where}: needs an `arms` mapping (arm name -> tool_parent, ...)')
    if arm not in arms:
        raise InputError(f'{where}: no arm {arm!r} (choose one of {", ".join(sorted(arms))})')
    arm_entry = arms[arm]
    if not isinstance(arm_entry, dict):
        raise InputError(f'{where}: arms.{arm} must be a mapping')
    tool = document.get('tool', {})
    if not isinstance(tool, dict):
        raise InputError(f'{where}: tool must be a mapping with xyz and rpy')
    try:
        return ArmConfig(
            tool_parent_frame=_required(arm_entry, 'tool_parent', f'arms.{arm}'),
            ik_joints=_required(arm_entry, 'ik_joints', f'arms.{arm}'),
            root_frame=_required(document, 'root_frame', 'the robot file'),
            tool_xyz=tool.get('xyz', (0.0, 0.0, 0.0)),
            tool_rpy=tool.get('rpy', (0.0, 0.0, 0.0)),
            table_xyz=table_xyz,
            table_yaw=table_yaw,
            tool_height=document.get('tool_height', 0.0),
            home=arm_entry.get('home', {}),
        )
    except InputError as error:
        raise InputError(f'{where}: {error}') from None


def _required(mapping, key, where):
    if key not in mapping:
        raise InputError(f'{where} needs `{key}`')
    return mapping[key]


def _finite_number(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(f'{name} must be a finite number, got {value!r}')
    return float(value)


def _finite_vector(name, values, size):
    if isinstance(values, (str, bytes)) or not hasattr(values, '__len__') or len(values) != size:
        raise InputError(f'{name} must be a list of {size} numbers, got {values!r}')
    return tuple(_finite_number(f'{name}[{i}]', value) for i, value in enumerate(values))


def _joint_names(name, values):
    if isinstance(values, (str, bytes)) or not hasattr(values, '__iter__'):
        raise InputError(f'{name} must be a list of joint names, got {values!r}')
    names = tuple(values)
    if not names or not all(isinstance(item, str) and item for item in names):
        raise InputError(f'{name} must be a non-empty list of joint names, got {values!r}')
    if len(set(names)) != len(names):
        raise InputError(f'{name} names a joint twice: {list(names)}')
    return names


def _joint_positions(name, values):
    if not hasattr(values, 'items'):
        raise InputError(f'{name} must map joint names to positions in rad, got {values!r}')
    positions = {}
    for joint, value in values.items():
        if not isinstance(joint, str) or not joint:
            raise InputError(f'{name} has a joint name that is not a string: {joint!r}')
        positions[joint] = _finite_number(f'{name}.{joint}', value)
    return MappingProxyType(positions)
