# The Nextage arm that pushes: read by nextage_sim and the planner through
# shared_autonomy_planner.robot.arm_config.load_arm_config(path, arm, table_xyz, table_yaw).
# Not a ROS parameters file: the nodes take its path in their `robot_config` parameter and
# the arm name in `arm`; the table pose is a node parameter (`table_xyz`, `table_yaw`).
# Lengths in metres, angles in radians.

root_frame: WAIST            # the table pose is given in this frame (fixed to the world)

# The pushing tool: a rod fixed below the flange (L/RARM_JOINT5_Link), pointing along the
# flange's -x axis (the hand's direction, see shared/nextage/KINEMATICS.md). The tool
# frame sits at the rod's tip with its +z axis out of the tip, so "pointing down" is
# tool +z = table -z.
tool:
  xyz: [-0.13, 0.0, 0.0]
  rpy: [0.0, -1.5707963267948966, 0.0]

# Tip height above the table surface while pushing: the rod touches the box's side at
# 2 cm (box height 0.065 m); with the 0.13 m rod the flange is 0.15 m above the table and
# the hand's mount 0.085 m, above the box (KINEMATICS.md's reach map for that height).
tool_height: 0.02

arms:
  right:
    tool_parent: RARM_JOINT5_Link
    # The chest turns too: with it the IK reaches x in [0.31, 0.59], y in [-0.21, 0.17]
    # of the table (a test solves a grid of it from home).
    ik_joints: [CHEST_JOINT0, RARM_JOINT0, RARM_JOINT1, RARM_JOINT2, RARM_JOINT3,
                RARM_JOINT4, RARM_JOINT5]
    # Home: the tool 0.12 m above the table over the middle of the pushing area
    # (x 0.45, y -0.02), pointing down; the left arm parked (the "off pose", with joint 1
    # kept just inside its limit). The IK's spare freedom is pulled towards this posture.
    home:
      CHEST_JOINT0: 0.0
      HEAD_JOINT0: 0.0
      HEAD_JOINT1: 0.0
      RARM_JOINT0: 0.4676
      RARM_JOINT1: -0.63
      RARM_JOINT2: -1.5291
      RARM_JOINT3: 0.3031
      RARM_JOINT4: 0.6855
      RARM_JOINT5: 0.0536
      LARM_JOINT0: -0.4363
      LARM_JOINT1: -2.4434
      LARM_JOINT2: -2.618
      LARM_JOINT3: -0.7854
      LARM_JOINT4: 0.0
      LARM_JOINT5: 0.0
  left:
    # The mirror image: pushes at y mirrored about the robot's x axis.
    tool_parent: LARM_JOINT5_Link
    ik_joints: [CHEST_JOINT0, LARM_JOINT0, LARM_JOINT1, LARM_JOINT2, LARM_JOINT3,
                LARM_JOINT4, LARM_JOINT5]
    home:
      CHEST_JOINT0: 0.0
      HEAD_JOINT0: 0.0
      HEAD_JOINT1: 0.0
      LARM_JOINT0: -0.4676
      LARM_JOINT1: -0.63
      LARM_JOINT2: -1.5291
      LARM_JOINT3: -0.3031
      LARM_JOINT4: 0.6855
      LARM_JOINT5: -0.0536
      RARM_JOINT0: 0.4363
      RARM_JOINT1: -2.4434
      RARM_JOINT2: -2.618
      RARM_JOINT3: 0.7854
      RARM_JOINT4: 0.0
      RARM_JOINT5: 0.0
