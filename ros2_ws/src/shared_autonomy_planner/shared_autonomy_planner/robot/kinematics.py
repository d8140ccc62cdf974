"""Forward kinematics, frame Jacobians and tool-path inverse kinematics on Pinocchio.

Everything robot-specific comes from the URDF and an ``ArmConfig``: joints are addressed by
name (the robot's own controller orders them differently from the URDF parser), the tool
and table frames are added to the model from the configuration, and the IK moves only the
configured joints. The IK is damped least squares on five task rows (tip position and the
two tilts of the tool axis; the spin about the axis is free), projected onto the joint
limits at every iteration, with the remaining freedom pulled towards the configured home
posture, and warm-started from one waypoint to the next.
"""

from dataclasses import dataclass
import math
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pinocchio as pin

from shared_autonomy_planner.errors import InputError, SolveError

_WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class KinematicsError(SolveError):
    """The IK could not produce a tool path within the robot's limits."""


class UnreachableWaypoint(KinematicsError):  # noqa: N818 - the contract's name
    """A waypoint of a tool path that the IK cannot reach (never clipped silently)."""

    def __init__(self, index, point, residual_m, residual_rad, iterations):
        self.index = index                  # waypoint index in the path
        self.point = tuple(point)           # (x, y, height) m in the table frame
        self.residual = residual_m          # m, tip distance to the target when IK gave up
        self.residual_rad = residual_rad    # rad, tool axis tilt from straight down
        self.iterations = iterations
        super().__init__(
            f'waypoint {index} at ({point[0]:.4f}, {point[1]:.4f}) m, height {point[2]:.4f} m '
            f'in the table frame is out of reach: tip {residual_m:.4f} m from it and tool '
            f'{math.degrees(residual_rad):.2f} deg from vertical after {iterations} iterations')


class JointVelocityLimitExceeded(KinematicsError):  # noqa: N818 - reads as a fact
    """A tool path whose timing asks a joint to move faster than its velocity limit."""

    def __init__(self, index, joint, velocity, limit):
        self.index = index
        self.joint = joint
        self.velocity = velocity            # rad/s needed
        self.limit = limit                  # rad/s allowed
        super().__init__(
            f'waypoint {index}: joint {joint} would move at {velocity:.3f} rad/s, above its '
            f'limit of {limit:.3f} rad/s (slow the path down)')


@dataclass(frozen=True)
class IKSettings:
    """Damped least-squares settings."""

    damping: float = 1e-3                 # lambda of (J J^T + lambda^2 I)
    max_iterations: int = 200             # per waypoint
    position_tolerance_m: float = 1e-6    # tip position error accepted
    tilt_tolerance_rad: float = 1e-5      # tool axis error from straight down accepted
    max_step_rad: float = 0.2             # largest joint step per iteration (inf-norm)
    posture_gain: float = 0.2             # null-space pull towards home per iteration, 0..1

    def __post_init__(self):
        for name in ('damping', 'position_tolerance_m', 'tilt_tolerance_rad', 'max_step_rad'):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0.0:
                raise InputError(f'IK settings: {name} must be a positive number, got {value}')
        if not 0.0 <= self.posture_gain <= 1.0:
            raise InputError(f'IK settings: posture_gain must be in [0, 1], got '
                             f'{self.posture_gain}')
        if self.max_iterations < 1:
            raise InputError(f'IK settings: max_iterations must be >= 1, got '
                             f'{self.max_iterations}')


@dataclass(frozen=True)
class FrameJacobian:
    """Jacobian of a frame, world-aligned axes at the frame's origin, one column per joint."""

    joint_names: tuple[str, ...]
    linear: np.ndarray                    # (3, n) m/rad: origin velocity in root axes
    angular: np.ndarray                   # (3, n) rad/rad: angular velocity in root axes

    def columns(self, joint_names) -> np.ndarray:
        """The (6, k) matrix [linear; angular] of the named joints, in the order given."""
        index = {name: i for i, name in enumerate(self.joint_names)}
        try:
            picked = [index[name] for name in joint_names]
        except KeyError as error:
            raise InputError(f'no joint {error.args[0]!r} in this Jacobian') from None
        return np.vstack((self.linear[:, picked], self.angular[:, picked]))


@dataclass(frozen=True)
class ToolPathSolution:
    """Joint trajectory of the IK joints that puts the tool tip on the path."""

    joint_names: tuple[str, ...]          # the IK joints; every other joint holds its start
    times: np.ndarray                     # (N,) s
    positions: np.ndarray                 # (N, k) rad, within the position limits
    velocities: np.ndarray                # (N, k) rad/s, within the velocity limits
    max_position_error_m: float           # largest tip distance to its waypoint
    max_tilt_rad: float                   # largest tool-axis angle from straight down
    iterations: np.ndarray                # (N,) IK iterations spent per waypoint


class RobotKinematics:
    """A URDF's kinematics with the configured tool and table frames, addressed by name."""

    def __init__(self, model, config, settings=None):
        self.config = config
        self.settings = settings or IKSettings()
        self._model = model
        self.joint_names = _single_dof_joint_names(model)
        self._q_index = {name: model.joints[model.getJointId(name)].idx_q
                         for name in self.joint_names}
        self._v_index = {name: model.joints[model.getJointId(name)].idx_v
                         for name in self.joint_names}
        self.lower_limits = self._by_name(model.lowerPositionLimit)
        self.upper_limits = self._by_name(model.upperPositionLimit)
        self.velocity_limits = self._by_name(model.velocityLimit)
        unknown = [name for name in config.ik_joints if name not in self._q_index]
        if unknown:
            raise InputError(f'IK joints not in the robot description: {", ".join(unknown)}')
        unknown = [name for name in config.home if name not in self._q_index]
        if unknown:
            raise InputError(f'home names joints not in the robot description: '
                             f'{", ".join(unknown)}')
        outside = [name for name, value in config.home.items()
                   if not self.lower_limits[name] <= value <= self.upper_limits[name]]
        if outside:
            raise InputError(f'home puts joints outside their limits: {", ".join(outside)}')
        self._table_id = _add_table_frame(model, config)
        self._tool_id = _add_tool_frame(model, config)
        self._data = model.createData()
        self._frame_names = _unique_frame_names(model)
        self._ik_q = np.array([self._q_index[name] for name in config.ik_joints])
        self._ik_v = np.array([self._v_index[name] for name in config.ik_joints])
        self._ik_lower = model.lowerPositionLimit[self._ik_q]
        self._ik_upper = model.upperPositionLimit[self._ik_q]
        self._ik_velocity_limit = model.velocityLimit[self._ik_v]
        pin.framesForwardKinematics(model, self._data, pin.neutral(model))
        self._world_table = self._data.oMf[self._table_id].homogeneous.copy()
        self._table_world = np.linalg.inv(self._world_table)
        # the IK's task rows from a frame Jacobian [linear; angular]: the tip's position
        # and the tool axis' two tilts away from straight down into the table
        self._down = -self._world_table[:3, 2]
        tilt_basis = _orthonormal_basis_perpendicular_to(self._down)
        self._task_rows = np.zeros((5, 6))
        self._task_rows[:3, :3] = np.eye(3)
        self._task_rows[3:, 3:] = tilt_basis
        self._tilt_basis = tuple(tuple(float(v) for v in row) for row in tilt_basis)
        # the two 5x5 systems of a step: damped (task) and undamped (null-space projector)
        self._step_damping = np.stack((self.settings.damping ** 2 * np.eye(5),
                                       np.zeros((5, 5))))

    @classmethod
    def from_urdf_file(cls, path, config, settings=None) -> 'RobotKinematics':
        """Kinematics of the URDF at ``path``; ``InputError`` if it cannot be read."""
        path = Path(path)
        if not path.is_file():
            raise InputError(f'{path}: no such URDF file')
        return cls.from_urdf_string(path.read_text(), config, settings, source=str(path))

    @classmethod
    def from_urdf_string(cls, text, config, settings=None,
                         source='URDF text') -> 'RobotKinematics':
        """Kinematics of a URDF document given as text (e.g. /robot_description)."""
        if not isinstance(text, str) or '<robot' not in text:
            raise InputError(f'{source}: not a URDF document (no <robot> element)')
        try:
            model = pin.buildModelFromXML(text)
        except (RuntimeError, ValueError) as error:
            first_line = str(error).strip().splitlines()[0] if str(error).strip() else 'error'
            raise InputError(f'{source}: Pinocchio cannot parse it: {first_line}') from None
        return cls(model, config, settings)

    @property
    def home_positions(self) -> MappingProxyType:
        """The configured home posture, every joint by name (unlisted joints at 0)."""
        return MappingProxyType({name: self.config.home.get(name, 0.0)
                                 for name in self.joint_names})

    @property
    def frame_names(self) -> tuple[str, ...]:
        """Names of every frame of the model."""
        return tuple(self._frame_names)

    def joint_vector(self, q_by_name) -> np.ndarray:
        """Configuration vector from a mapping that names every joint exactly once."""
        if not hasattr(q_by_name, 'items'):
            raise InputError('joint positions must be a mapping of joint name to rad')
        unknown = sorted(set(q_by_name) - set(self._q_index))
        if unknown:
            raise InputError(f'unknown joints: {", ".join(unknown)}')
        missing = [name for name in self.joint_names if name not in q_by_name]
        if missing:
            raise InputError(f'joint positions missing for: {", ".join(missing)}')
        q = np.empty(self._model.nq)
        for name, value in q_by_name.items():
            value = float(value)
            if not math.isfinite(value):
                raise InputError(f'joint {name}: position {value} is not finite')
            q[self._q_index[name]] = value
        return q

    def joint_indices(self, names) -> np.ndarray:
        """Indices of the named joints in a configuration vector (``joint_vector``'s order)."""
        unknown = [name for name in names if name not in self._q_index]
        if unknown:
            raise InputError(f'unknown joints: {", ".join(unknown)}')
        return np.array([self._q_index[name] for name in names], dtype=int)

    def positions_by_name(self, q) -> dict[str, float]:
        """Mapping joint name -> position of a configuration vector."""
        return {name: float(q[i]) for name, i in self._q_index.items()}

    def fk(self, q_by_name, frames=None) -> dict[str, np.ndarray]:
        """Poses (4x4, root = world) of the named frames, or of every frame."""
        q = self.joint_vector(q_by_name)
        pin.framesForwardKinematics(self._model, self._data, q)
        names = self._frame_names if frames is None else frames
        poses = {}
        for name in names:
            if name not in self._frame_names:
                raise InputError(f'no frame {name!r} in the robot description')
            poses[name] = self._data.oMf[self._frame_names[name]].homogeneous.copy()
        return poses

    def frame_jacobian(self, frame, q_by_name) -> FrameJacobian:
        """``FrameJacobian`` of ``frame`` at the configuration, columns by joint name."""
        if frame not in self._frame_names:
            raise InputError(f'no frame {frame!r} in the robot description')
        q = self.joint_vector(q_by_name)
        matrix = pin.computeFrameJacobian(
            self._model, self._data, q, self._frame_names[frame], _WORLD_ALIGNED)
        columns = [self._v_index[name] for name in self.joint_names]
        return FrameJacobian(self.joint_names, matrix[:3, columns].copy(),
                             matrix[3:, columns].copy())

    def tool_in_table(self, q_by_name) -> np.ndarray:
        """Pose (4x4) of the tool tip frame in the table frame."""
        return self.tool_in_table_from_vector(self.joint_vector(q_by_name))

    def tool_in_table_from_vector(self, q) -> np.ndarray:
        """``tool_in_table`` for a configuration vector in the model's order (hot loops)."""
        pin.forwardKinematics(self._model, self._data, q)
        world_tool = pin.updateFramePlacement(self._model, self._data, self._tool_id)
        return self._table_world @ world_tool.homogeneous

    def solve_tool_path(self, points_xy, times, q_start_by_name, heights=None) -> ToolPathSolution:
        """IK of a tool-tip path on the table, tool pointing down, warm-started along it.

        ``points_xy`` (N, 2) m in the table frame, ``times`` (N,) s strictly increasing,
        ``heights`` (N,) m above the table (default: the configured tool height).
        Raises ``UnreachableWaypoint`` for the first waypoint out of reach and
        ``JointVelocityLimitExceeded`` when the timing is too fast for a joint.
        """
        points_xy, times, heights = self._checked_path(points_xy, times, heights)
        q = self.joint_vector(q_start_by_name)
        outside = [name for name in self.joint_names
                   if not self.lower_limits[name] <= q[self._q_index[name]]
                   <= self.upper_limits[name]]
        if outside:
            raise InputError(f'start configuration outside the joint limits: '
                             f'{", ".join(outside)}')
        posture = q[self._ik_q].copy()
        for i, name in enumerate(self.config.ik_joints):
            posture[i] = self.config.home.get(name, posture[i])
        posture = np.clip(posture, self._ik_lower, self._ik_upper)
        positions = np.empty((len(times), len(self._ik_q)))
        iterations = np.empty(len(times), dtype=int)
        errors_m = np.empty(len(times))
        tilts = np.empty(len(times))
        targets = (np.column_stack((points_xy, heights, np.ones(len(times))))
                   @ self._world_table.T)[:, :3].tolist()
        for index, (xy, height) in enumerate(zip(points_xy, heights, strict=True)):
            q, used, error_m, tilt = self._solve_point(q, targets[index], posture)
            if error_m > self.settings.position_tolerance_m or \
                    tilt > self.settings.tilt_tolerance_rad:
                raise UnreachableWaypoint(index, (xy[0], xy[1], height), error_m, tilt, used)
            positions[index] = q[self._ik_q]
            iterations[index], errors_m[index], tilts[index] = used, error_m, tilt
        velocities = self._checked_velocities(positions, times)
        return ToolPathSolution(self.config.ik_joints, times, positions, velocities,
                                float(errors_m.max()), float(tilts.max()), iterations)

    def _solve_point(self, q, target, posture):
        """Damped least squares from ``q`` to the tip at ``target`` (x, y, z floats in the
        root frame), tool straight down; returns (q, iterations, error m, tilt rad).

        An iteration is the step of ``_task_step`` written with as few array operations as
        it takes (each costs more than its arithmetic here): scalars in Python floats, the
        task rows from one product, both 5x5 systems in one solve, the SVD form when that
        solve fails."""
        settings = self.settings
        model, data, tool_id, ik_q, ik_v = (self._model, self._data, self._tool_id,
                                            self._ik_q, self._ik_v)
        lower, upper = self._ik_lower, self._ik_upper
        task_rows, step_damping = self._task_rows, self._step_damping
        (b00, b01, b02), (b10, b11, b12) = self._tilt_basis
        d0, d1, d2 = self._down.tolist()
        t0, t1, t2 = target
        q = q.copy()
        joints = q[ik_q]
        iteration = 0
        while True:
            jacobian = pin.computeFrameJacobian(model, data, q, tool_id, _WORLD_ALIGNED)
            tool = pin.updateFramePlacement(model, data, tool_id)
            a0, a1, a2 = tool.rotation[:, 2].tolist()
            p0, p1, p2 = tool.translation.tolist()
            e0, e1, e2 = t0 - p0, t1 - p1, t2 - p2
            error_m = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
            # the tool axis cross straight down: its length is the tilt's sine
            o0, o1, o2 = a1 * d2 - a2 * d1, a2 * d0 - a0 * d2, a0 * d1 - a1 * d0
            tilt = math.atan2(math.sqrt(o0 * o0 + o1 * o1 + o2 * o2),
                              a0 * d0 + a1 * d1 + a2 * d2)
            if (error_m <= settings.position_tolerance_m
                    and tilt <= settings.tilt_tolerance_rad) or \
                    iteration == settings.max_iterations:
                return q, iteration, error_m, tilt
            task = task_rows @ jacobian[:, ik_v]
            error = (e0, e1, e2, b00 * o0 + b01 * o1 + b02 * o2,
                     b10 * o0 + b11 * o1 + b12 * o2)
            # Damped inverse for the task; exact null-space projector for the posture, so
            # that the posture never pulls the tip off its target.
            pull = settings.posture_gain * (posture - joints)
            normal = task @ task.T
            # the projector's right-hand side negated: the step is the sum of both solves
            rhs = np.array((error, (-(task @ pull)).tolist()))[:, :, None]
            try:
                solved = np.linalg.solve(normal + step_damping, rhs).sum(axis=0)[:, 0]
            except np.linalg.LinAlgError:
                solved = None
            if solved is not None and math.isfinite(float(solved @ solved)):
                step = task.T @ solved + pull
            else:
                step = _task_step(task, np.array(error), pull, settings.damping ** 2)
            largest = max(map(abs, step.tolist()))
            if largest > settings.max_step_rad:
                step *= settings.max_step_rad / largest
            joints = np.minimum(np.maximum(joints + step, lower), upper)
            q[ik_q] = joints
            iteration += 1

    def _checked_path(self, points_xy, times, heights):
        points_xy = np.asarray(points_xy, dtype=float)
        times = np.asarray(times, dtype=float)
        if points_xy.ndim != 2 or points_xy.shape[1] != 2 or len(points_xy) == 0:
            raise InputError(f'tool path: points must be an (N, 2) array, got shape '
                             f'{points_xy.shape}')
        if times.shape != (len(points_xy),):
            raise InputError(f'tool path: {len(points_xy)} points but times of shape '
                             f'{times.shape}')
        if heights is None:
            heights = np.full(len(times), self.config.tool_height)
        heights = np.asarray(heights, dtype=float)
        if heights.shape != times.shape:
            raise InputError(f'tool path: {len(times)} points but heights of shape '
                             f'{heights.shape}')
        for name, values in (('points', points_xy), ('times', times), ('heights', heights)):
            if not np.all(np.isfinite(values)):
                raise InputError(f'tool path: {name} contain NaN or infinite values')
        if np.any(np.diff(times) <= 0.0):
            raise InputError('tool path: times must be strictly increasing')
        return points_xy, times, heights

    def _checked_velocities(self, positions, times):
        if len(times) < 2:
            return np.zeros_like(positions)
        velocities = np.gradient(positions, times, axis=0)
        ratio = np.abs(velocities) / self._ik_velocity_limit
        if np.any(ratio > 1.0):
            index, column = np.unravel_index(np.argmax(ratio), ratio.shape)
            raise JointVelocityLimitExceeded(
                int(index), self.config.ik_joints[column], float(velocities[index, column]),
                float(self._ik_velocity_limit[column]))
        return velocities

    def _by_name(self, vector):
        return MappingProxyType({name: float(vector[self._v_index[name]])
                                 for name in self.joint_names})


def _single_dof_joint_names(model):
    names = []
    for joint_id in range(1, model.njoints):
        joint = model.joints[joint_id]
        if joint.nq != 1 or joint.nv != 1:
            raise InputError(f'joint {model.names[joint_id]} has {joint.nq} position '
                             f'coordinates: only revolute and prismatic joints are supported')
        names.append(model.names[joint_id])
    return tuple(names)


def _unique_frame_names(model):
    names = {}
    for frame_id, frame in enumerate(model.frames):
        names.setdefault(frame.name, frame_id)
    return names


def _frame_id(model, name, what):
    if not model.existFrame(name):
        raise InputError(f'{what} {name!r} is not a frame of the robot description')
    return model.getFrameId(name)


def _add_table_frame(model, config):
    root_id = _frame_id(model, config.root_frame, 'root frame')
    root = model.frames[root_id]
    if root.parentJoint != 0:
        raise InputError(f'root frame {config.root_frame!r} moves with joint '
                         f'{model.names[root.parentJoint]}: it must be fixed to the world')
    root_table = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, config.table_yaw),
                         np.array(config.table_xyz))
    return _add_fixed_frame(model, config.table_frame, root_id, root_table, 'table')


def _add_tool_frame(model, config):
    parent_id = _frame_id(model, config.tool_parent_frame, 'tool parent')
    parent_tool = pin.SE3(pin.rpy.rpyToMatrix(*config.tool_rpy), np.array(config.tool_xyz))
    return _add_fixed_frame(model, config.tool_frame, parent_id, parent_tool, 'tool')


def _add_fixed_frame(model, name, parent_frame_id, parent_placement, what):
    """Add ``name`` fixed to a frame; if the URDF has it already, it must agree."""
    parent = model.frames[parent_frame_id]
    placement = parent.placement * parent_placement
    if model.existFrame(name):
        existing = model.frames[model.getFrameId(name)]
        same_joint = existing.parentJoint == parent.parentJoint
        offset = np.abs(existing.placement.homogeneous - placement.homogeneous).max()
        if not same_joint or offset > 1e-9:
            raise InputError(
                f'the robot description has a {what} frame {name!r} that disagrees with the '
                f'configuration (configured: {_describe(parent_placement)} in '
                f'{parent.name}); fix the URDF or the configuration')
        return model.getFrameId(name)
    frame = pin.Frame(name, parent.parentJoint, parent_frame_id, placement,
                      pin.FrameType.OP_FRAME)
    return model.addFrame(frame)


def _describe(placement):
    xyz = ', '.join(f'{value:g}' for value in placement.translation)
    rpy = ', '.join(f'{value:g}' for value in pin.rpy.matrixToRpy(placement.rotation))
    return f'xyz ({xyz}) m, rpy ({rpy}) rad'


def _task_step(task, error, pull, damping):
    """The damped least-squares step ``T^T (T T^T + d I)^-1 e`` of the task rows ``T``
    plus the posture ``pull`` projected onto their null space, ``pull - T^T (T T^T)^-1 T
    pull``: both 5x5 systems in one solve (a third of an SVD's cost). A task without full
    row rank (an exactly singular arm: the solve fails) takes the SVD's form, rows of
    negligible singular values left out of the projector."""
    normal = task @ task.T
    systems = np.stack((normal + damping * np.eye(len(normal)), normal))
    try:
        solved = np.linalg.solve(systems, np.stack((error, task @ pull))[:, :, None])[:, :, 0]
    except np.linalg.LinAlgError:
        solved = None
    if solved is not None and np.all(np.isfinite(solved)):
        return task.T @ solved[0] + pull - task.T @ solved[1]
    left, singular, right_t = np.linalg.svd(task, full_matrices=False)
    step = right_t.T @ (singular / (singular ** 2 + damping) * (left.T @ error))
    rows = right_t[singular > 1e-9 * singular[0]]
    return step + pull - rows.T @ (rows @ pull)


def _orthonormal_basis_perpendicular_to(direction):
    """(2, 3) rows spanning the plane perpendicular to a unit vector."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(direction[0]) < 0.9 else np.array([0, 1.0, 0])
    first = np.cross(direction, helper)
    first /= np.linalg.norm(first)
    second = np.cross(direction, first)
    return np.vstack((first, second))
