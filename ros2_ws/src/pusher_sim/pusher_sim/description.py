"""The robot description nextage_sim publishes: the URDF with the cell's table and tool.

The shipped ``urdf/nextage.urdf`` carries a ``table`` frame and a ``tool`` frame at the
default configuration. The table pose and the tool (its parent flange and offset) are
configuration, so before publishing the node rewrites both fixed joints from the
``ArmConfig`` it runs with; whoever reads /robot_description then sees the same frames the
simulator uses (and ``RobotKinematics`` refuses a configuration that disagrees with them).
"""

from pathlib import Path
import xml.etree.ElementTree as ElementTree

from ament_index_python.packages import get_package_share_directory
import numpy as np
import pinocchio as pin

from shared_autonomy_planner.errors import InputError

TABLE_JOINT = 'table_joint'
TOOL_JOINT = 'tool_joint'
ROD_RADIUS_M = 0.005


def installed_urdf_path() -> Path:
    """``share/pusher_sim/urdf/nextage.urdf`` of the installed package."""
    return Path(get_package_share_directory('pusher_sim')) / 'urdf' / 'nextage.urdf'


def cell_description(urdf_text, config) -> str:
    """``urdf_text`` with the table and tool frames placed as ``config`` says."""
    try:
        root = ElementTree.fromstring(urdf_text)
    except ElementTree.ParseError as error:
        raise InputError(f'robot description is not valid XML: {error}') from None
    if root.tag != 'robot':
        raise InputError(f'robot description has <{root.tag}> at the top, not <robot>')
    links = {link.get('name') for link in root.findall('link')}
    for frame in (config.root_frame, config.tool_parent_frame):
        if frame not in links:
            raise InputError(f'robot description has no link {frame!r}')
    _set_fixed_joint(root, TABLE_JOINT, config.root_frame, config.table_frame,
                     config.table_xyz, (0.0, 0.0, config.table_yaw))
    tool_link = _set_fixed_joint(root, TOOL_JOINT, config.tool_parent_frame,
                                 config.tool_frame, config.tool_xyz, config.tool_rpy)
    _set_rod_visual(tool_link, config.tool_xyz, config.tool_rpy)
    return ElementTree.tostring(root, encoding='unicode')


def _set_fixed_joint(root, joint_name, parent, child, xyz, rpy):
    """Place (or add) the fixed joint ``parent`` -> ``child``; returns the child link."""
    joint = next((j for j in root.findall('joint') if j.get('name') == joint_name), None)
    if joint is None:
        joint = ElementTree.SubElement(root, 'joint', name=joint_name, type='fixed')
    joint.set('type', 'fixed')
    for tag, link in (('parent', parent), ('child', child)):
        element = joint.find(tag)
        if element is None:
            element = ElementTree.SubElement(joint, tag)
        element.set('link', link)
    origin = joint.find('origin')
    if origin is None:
        origin = ElementTree.SubElement(joint, 'origin')
    origin.set('xyz', _numbers(xyz))
    origin.set('rpy', _numbers(rpy))
    link = next((item for item in root.findall('link') if item.get('name') == child), None)
    if link is None:
        link = ElementTree.SubElement(root, 'link', name=child)
    return link


def _set_rod_visual(tool_link, tool_xyz, tool_rpy):
    """The rod from the flange to the tip, drawn in the tool frame as a cylinder."""
    for visual in tool_link.findall('visual'):
        if visual.find('geometry/cylinder') is not None:
            tool_link.remove(visual)
    rotation = pin.rpy.rpyToMatrix(*tool_rpy)
    flange_in_tool = -rotation.T @ np.asarray(tool_xyz, dtype=float)
    length = float(np.linalg.norm(flange_in_tool))
    if length < 1e-6:
        return
    direction = flange_in_tool / length
    axis = np.cross([0.0, 0.0, 1.0], direction)
    angle = float(np.arctan2(np.linalg.norm(axis), direction[2]))
    if np.linalg.norm(axis) < 1e-12:
        axis = np.array([1.0, 0.0, 0.0])
    orientation = pin.AngleAxis(angle, axis / np.linalg.norm(axis)).matrix()
    visual = ElementTree.SubElement(tool_link, 'visual')
    ElementTree.SubElement(visual, 'origin', xyz=_numbers(flange_in_tool / 2.0),
                           rpy=_numbers(pin.rpy.matrixToRpy(orientation)))
    geometry = ElementTree.SubElement(visual, 'geometry')
    ElementTree.SubElement(geometry, 'cylinder', radius=f'{ROD_RADIUS_M:g}',
                           length=f'{length:.9g}')
    ElementTree.SubElement(visual, 'material', name='tool_red')


def _numbers(values):
    return ' '.join(f'{float(value):.17g}' for value in values)
