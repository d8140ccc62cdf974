"""The box on the table as MuJoCo simulates it: an independent check of the pushing model.

Nothing here calls the planner's pushing model. MuJoCo integrates a rigid box (free joint,
the world's mass, size and centre of mass) standing on the table, and the tool tip as a
kinematic capsule that the caller places where Pinocchio's forward kinematics of the arm
put it: the arm is not pushed back by the box, as a position-controlled robot is not.
The capsule rides on three slide joints whose position and velocity are prescribed at
every substep (a mocap body would do for the normal force, but MuJoCo gives a mocap body
zero velocity in the contact solver, so its friction could never drag the box sideways;
docs/world.md). Only the contacts are simulated:

- tool-box: a capsule of the pusher's radius from the tip upwards, against the box's faces,
  with the world's pusher-box friction;
- box-table: the box stands on a grid of ``FOOT_GRID`` x ``FOOT_GRID`` small spheres
  spread over its base, each with the world's box-table friction. MuJoCo's box-plane
  collision gives at most four corner contacts, a limit surface of four point supports;
  the grid spreads the pressure over the base as the quasi-static model assumes, and a
  centre of mass off the middle shifts it as it would on a real table.

The settings (``MujocoSettings``; time step, solver, cone, contact softness) and why they
were chosen are in docs/world.md. A step that goes wrong (a NaN, MuJoCo's own "bad
acceleration" reset, a contact deeper than ``penetration_limit_m``) is not kept: the world
holds its last valid state (the box at rest where it was) and says why in
``BoxStep.physics_problem``.
"""

from dataclasses import dataclass
import math

import mujoco
import numpy as np

from pusher_sim.box_world import BoxStep, BoxWorld
from shared_autonomy_planner.problems.pushing.physics import face_gaps, FACE_NORMALS, rotation
from shared_autonomy_planner.trajectories import ContactMode

FOOT_GRID = 4                   # feet per side of the box base
FOOT_RADIUS_M = 0.002
TOOL_LENGTH_M = 0.15            # the capsule from the tip upwards
TOOL_MASS_KG = 1000.0           # the contact solver moves the box, hardly the tool
PARKED_TOOL = (0.0, 0.0, 2.0)   # m: where the tool waits before the first step
SETTLE_S = 0.3                  # s the box is left to settle on the table when placed
STICK_SLIP_SHARE = 0.1          # slip below this share of the tool's speed counts as sticking
VERTICAL_FRICTION_SHARE = 1e-3  # of the pusher-box friction, along the tool-box contact's
#                                 vertical tangent (planar_tool_friction; docs/decisions/0036)


@dataclass(frozen=True)
class MujocoSettings:
    """MuJoCo's options for the pushing cell (docs/world.md says why these)."""

    integrator: str = 'implicitfast'
    solver: str = 'Newton'
    cone: str = 'elliptic'         # friction cones as the Coulomb law draws them
    impratio: float = 10.0         # friction dimensions stiffer than normal: less creep
    iterations: int = 50
    tolerance: float = 1e-8
    contact_solref: tuple = (0.005, 1.0)   # s, damping ratio of the contact spring
    contact_solimp: tuple = (0.95, 0.99, 0.001, 0.5, 2.0)
    penetration_limit_m: float = 0.005     # a deeper contact means the step went wrong
    planar_tool_friction: bool = True      # the tool-box friction acts in the table plane
    gravity: float = 9.81                  # m/s^2


def cell_mjcf(scenario, com_offset=(0.0, 0.0), settings=MujocoSettings()) -> str:
    """MJCF text of the table, the box of ``scenario`` and the tool."""
    length, width = (float(value) for value in scenario.box.size)
    height = float(scenario.box.height)
    mass = float(scenario.box.mass)
    inertia = (mass / 12.0 * (width ** 2 + height ** 2),
               mass / 12.0 * (length ** 2 + height ** 2),
               mass / 12.0 * (length ** 2 + width ** 2))
    friction_box_table = float(scenario.friction.box_table)
    friction_pusher_box = float(scenario.friction.pusher_box)
    radius = float(scenario.pusher.radius)
    feet, pairs = [], []
    for i in range(FOOT_GRID):
        for j in range(FOOT_GRID):
            x = ((i + 0.5) / FOOT_GRID - 0.5) * (length - 2 * FOOT_RADIUS_M)
            y = ((j + 0.5) / FOOT_GRID - 0.5) * (width - 2 * FOOT_RADIUS_M)
            name = f'foot_{i}_{j}'
            feet.append(f'<geom name="{name}" type="sphere" size="{FOOT_RADIUS_M}" '
                        f'pos="{x:.9g} {y:.9g} {-height / 2 + FOOT_RADIUS_M:.9g}" '
                        'contype="0" conaffinity="0" mass="0"/>')
            pairs.append(f'<pair geom1="table" geom2="{name}" condim="3" '
                         f'friction="{friction_box_table:.9g} {friction_box_table:.9g} '
                         '0 0 0"/>')
    solref = ' '.join(f'{value:g}' for value in settings.contact_solref)
    solimp = ' '.join(f'{value:g}' for value in settings.contact_solimp)
    feet_xml, pairs_xml = '\n      '.join(feet), '\n    '.join(pairs)
    return f"""<mujoco model="pushing_cell">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option integrator="{settings.integrator}" solver="{settings.solver}"
          cone="{settings.cone}" impratio="{settings.impratio:g}"
          iterations="{settings.iterations}" tolerance="{settings.tolerance:g}"
          gravity="0 0 {-settings.gravity:g}"/>
  <default><pair solref="{solref}" solimp="{solimp}"/></default>
  <worldbody>
    <geom name="table" type="plane" size="2 2 0.01" contype="0" conaffinity="0"/>
    <body name="box" pos="0 0 {height / 2:.9g}">
      <freejoint name="box"/>
      <inertial pos="{com_offset[0]:.9g} {com_offset[1]:.9g} 0" mass="{mass:.9g}"
                diaginertia="{inertia[0]:.9g} {inertia[1]:.9g} {inertia[2]:.9g}"/>
      <geom name="box" type="box" size="{length / 2:.9g} {width / 2:.9g} {height / 2:.9g}"
            contype="0" conaffinity="0"/>
      {feet_xml}
    </body>
    <body name="tool" gravcomp="1">
      <joint name="tool_x" type="slide" axis="1 0 0"/>
      <joint name="tool_y" type="slide" axis="0 1 0"/>
      <joint name="tool_z" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="{TOOL_MASS_KG:g}" diaginertia="1 1 1"/>
      <geom name="tool" type="capsule" size="{radius:.9g}"
            fromto="0 0 0 0 0 {TOOL_LENGTH_M}" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
  <contact>
    <pair name="tool_box" geom1="tool" geom2="box" condim="3"
          friction="{friction_pusher_box:.9g} {friction_pusher_box:.9g} 0 0 0"/>
    {pairs_xml}
  </contact>
</mujoco>
"""


class MujocoBoxWorld(BoxWorld):
    """``BoxWorld``'s interface (step, place, goal_error, ...) on MuJoCo's contact physics."""

    def __init__(self, scenario, com_offset=(0.0, 0.0), max_substep_s=0.002,
                 settings=MujocoSettings()):
        super().__init__(scenario, max_substep_s=max_substep_s)
        self.settings = settings
        self.com_offset = tuple(float(value) for value in com_offset)
        self.model = mujoco.MjModel.from_xml_string(cell_mjcf(scenario, com_offset, settings))
        self.data = mujoco.MjData(self.model)
        self._rest_z = float(scenario.box.height) / 2.0
        self.problems = 0          # steps that were not kept
        self._tool_pair = self.model.pair('tool_box').id
        self._tool_geom = self.model.geom('tool').id
        self._vertical_first = None   # the tool-box friction's layout last set
        self.place(scenario.box.start)
        self._settle()
        self._last_tool = None

    def place(self, pose) -> None:
        """Put the box at ``pose`` (x, y, yaw) at rest on the table: a reset or a kick."""
        self._set_box(pose, self._rest_z)
        self.box_pose = self._planar_pose()

    def _settle(self):
        """Let the box come to rest on the table, the tool parked away from it."""
        self._set_tool(PARKED_TOOL, (0.0, 0.0, 0.0))
        self.model.opt.timestep = self.max_substep_s
        for _ in range(int(math.ceil(SETTLE_S / self.max_substep_s))):
            mujoco.mj_step(self.model, self.data)
        self._rest_z = float(self.data.qpos[2])
        self.place(self._planar_pose())

    def step(self, tool_xyz, dt) -> BoxStep:
        """Advance ``dt`` s with the tool tip moving in a straight line to ``tool_xyz``."""
        tool_xyz = np.asarray(tool_xyz, dtype=float)
        previous = self._last_tool if self._last_tool is not None else tool_xyz
        self._last_tool = tool_xyz.copy()
        velocity = (tool_xyz[:2] - previous[:2]) / dt if dt > 0.0 else np.zeros(2)
        motion = tool_xyz - previous
        problem = ''
        touched = False
        if dt > 0.0:
            saved_qpos = self.data.qpos.copy()
            warnings = self.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number
            substeps = max(1, math.ceil(dt / self.max_substep_s))
            self.model.opt.timestep = dt / substeps
            for index in range(substeps):
                self._set_tool(previous + motion * (index / substeps), motion / dt)
                self._aim_tool_friction()
                mujoco.mj_step(self.model, self.data)
                touched = touched or self._tool_touches()
            # NaN, MuJoCo's warning count and a deep contact all outlast the substep that
            # caused them: one check per step is enough.
            problem = self._problem(warnings)
            if problem:
                self.problems += 1
                self.data.qpos[:] = saved_qpos
                self.data.qvel[:] = 0.0
                touched = False
            self._set_tool(tool_xyz, motion / dt)
        else:
            self._set_tool(tool_xyz, (0.0, 0.0, 0.0))
        mujoco.mj_forward(self.model, self.data)
        self.box_pose = self._planar_pose()
        twist = np.array([self.data.qvel[0], self.data.qvel[1], self._yaw_rate()])
        face, mode = (self._contact_face_and_mode(tool_xyz, velocity, twist) if touched
                      else (None, ContactMode.NONE))
        overlap = self.tool_overlap(tool_xyz) if tool_xyz[2] <= self.scenario.box.height \
            else 0.0
        return BoxStep(box_pose=self.box_pose.copy(), box_twist=twist,
                       in_contact=touched, face=face, mode=mode, tool_velocity=velocity,
                       tool_overlap_m=overlap, physics_problem=problem)

    def _aim_tool_friction(self):
        """With ``planar_tool_friction``, give the tool-box contact its friction along the
        horizontal tangent only (a ``VERTICAL_FRICTION_SHARE`` of it along the vertical one).

        The contact normal is horizontal; MuJoCo's contact frame (``mju_makeFrame``) takes
        its first tangent from the world y axis when the normal's y component is below 0.5
        and from the world z axis otherwise, so which of the pair's two coefficients is
        the vertical one follows the normal: the last tool contact's, or before one the
        normal of the box face nearest the tool. Under the isotropic elliptic cone the
        box's vertical micro-motion on its soft feet (about 13 mm/s rms while pushed at
        2 ms substeps) is the contact's dominant slip, MuJoCo aims the friction against
        it, and the horizontal friction left is below what a sticking push needs: the
        tool slides where the model, and a rigid quasi-static box on the same feet, stick
        (docs/decisions/0036).
        """
        if not self.settings.planar_tool_friction:
            return
        contacts = self.data.contact
        touching = np.flatnonzero((contacts.geom1 == self._tool_geom)
                                  | (contacts.geom2 == self._tool_geom))
        if len(touching):
            normal = contacts.frame[touching[0]][:2]
        else:
            tool = self.data.qpos[7:9]
            pose = self._planar_pose()
            gaps, _ = face_gaps(pose, tool, self.params)
            face = min(range(4), key=lambda item: abs(gaps[item]))
            normal = rotation(float(pose[2])) @ FACE_NORMALS[face]
        vertical_first = abs(float(normal[1])) >= 0.5
        if vertical_first == self._vertical_first:
            return
        self._vertical_first = vertical_first
        mu = float(self.scenario.friction.pusher_box)
        vertical = VERTICAL_FRICTION_SHARE * mu
        self.model.pair_friction[self._tool_pair, :2] = \
            (vertical, mu) if vertical_first else (mu, vertical)

    def _set_box(self, pose, z):
        x, y, yaw = (float(value) for value in pose)
        self.data.qpos[:7] = (x, y, z, math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0))
        self.data.qvel[:6] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def _set_tool(self, xyz, velocity):
        """The tool's slide joints at ``xyz`` (m) moving at ``velocity`` (m/s)."""
        self.data.qpos[7:10] = xyz
        self.data.qvel[6:9] = velocity

    def _planar_pose(self):
        x, y = self.data.qpos[0], self.data.qpos[1]
        w, qx, qy, qz = self.data.qpos[3:7]
        yaw = math.atan2(2.0 * (w * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        return np.array([x, y, yaw])

    def _yaw_rate(self):
        """World z component of the box's angular velocity (MuJoCo gives it in the body
        frame for a free joint)."""
        rotation = self.data.xmat[self.model.body('box').id].reshape(3, 3)
        return float((rotation @ self.data.qvel[3:6])[2])

    def _tool_touches(self):
        """The tool pushed in the last substep: only its contact with the box acts on its
        joints."""
        return bool(self.data.qfrc_constraint[6:9].any())

    def _problem(self, bad_acceleration_warnings):
        """Why the last substep cannot be kept, or ''."""
        if not (np.all(np.isfinite(self.data.qpos)) and np.all(np.isfinite(self.data.qvel))):
            return 'MuJoCo state became NaN or infinite'
        if self.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > \
                bad_acceleration_warnings:
            return 'MuJoCo reported an unstable (bad) acceleration'
        limit = self.settings.penetration_limit_m
        depths = -self.data.contact.dist
        if len(depths) and float(np.max(depths)) > limit:
            deepest = int(np.argmax(depths))
            names = [mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, int(geom))
                     for geom in self.data.contact.geom[deepest]]
            return (f'MuJoCo contact {names[0]}-{names[1]} penetrates '
                    f'{float(depths[deepest]):.4f} m (limit {limit:g} m)')
        return ''

    def _contact_face_and_mode(self, tool_xyz, velocity, twist):
        """The face the tool pushes and whether it sticks (slip small against its speed)."""
        gaps, coordinates = face_gaps(self.box_pose, tool_xyz[:2], self.params)
        on_face = [abs(coordinates[face]) <= self.params.face_half_width(face) + 1e-3
                   for face in range(4)]
        candidates = [face for face in range(4) if on_face[face]] or list(range(4))
        face = min(candidates, key=lambda item: abs(gaps[item]))
        yaw = self.box_pose[2]
        cos_yaw, sin_yaw = math.cos(yaw), math.sin(yaw)
        offset = tool_xyz[:2] - self.box_pose[:2]
        point_velocity = twist[:2] + twist[2] * np.array([-offset[1], offset[0]])
        relative = velocity - point_velocity
        tangents = ((-sin_yaw, cos_yaw), (-cos_yaw, -sin_yaw), (sin_yaw, -cos_yaw),
                    (cos_yaw, sin_yaw))
        slip = float(np.dot(relative, tangents[face]))
        speed = float(np.linalg.norm(velocity))
        if abs(slip) <= STICK_SLIP_SHARE * speed or speed == 0.0:
            return face, ContactMode.STICK
        return face, ContactMode.SLIDE_POS if slip > 0.0 else ContactMode.SLIDE_NEG
