# nextage_sim defaults: `--ros-args --params-file config/nextage_sim.yaml`, run from the
# repository root (relative paths resolve against the current directory).
nextage_sim:
  ros__parameters:
    scenario: config/scenarios/fig4_channel.yaml   # box start, goal, walls
    robot_config: config/robot.yaml                # tool, IK joints and home pose per arm
    arm: right                                     # the arm of robot_config that pushes
    urdf_path: ''                                  # '' = installed share/pusher_sim/urdf/nextage.urdf
    table_xyz: [0.0, 0.0, 0.0]                     # m, table frame origin in WAIST
    table_yaw: 0.0                                 # rad, about WAIST z
    rate: 100.0                                    # Hz: tracking, physics, /joint_states, poses
    status_rate: 10.0                              # Hz: /task/status and ~/markers
    max_substep: 0.002                             # s, longest physics substep
    physics: model                                 # box physics: model (the planner's) or mujoco
    world: ''                                      # world file (docs/world.md); '' = the scenario
