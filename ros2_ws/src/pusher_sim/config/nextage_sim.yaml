# nextage_sim defaults, installed as share/pusher_sim/config/nextage_sim.yaml:
#   nextage_sim --ros-args --params-file config/nextage_sim.yaml   (repository root), or
#   ros2 run pusher_sim nextage_sim --ros-args --params-file \
#     $(ros2 pkg prefix pusher_sim)/share/pusher_sim/config/nextage_sim.yaml   (anywhere)
# package://<pkg>/<path> names an installed file; other relative paths resolve against the
# current directory.
nextage_sim:
  ros__parameters:
    scenario: package://shared_autonomy_planner/config/scenarios/fig4_channel.yaml   # box start, goal, walls
    robot_config: package://shared_autonomy_planner/config/robot.yaml   # tool, IK joints, home pose per arm
    arm: right                                     # the arm of robot_config that pushes
    urdf_path: package://pusher_sim/urdf/nextage.urdf   # '' is the installed one too
    table_xyz: [0.0, 0.0, 0.0]                     # m, table frame origin in WAIST
    table_yaw: 0.0                                 # rad, about WAIST z
    rate: 100.0                                    # Hz: tracking, physics, /joint_states, poses
    status_rate: 10.0                              # Hz: /task/status and ~/markers
    max_substep: 0.002                             # s, longest physics substep
    physics: model                                 # box physics: model (the planner's) or mujoco
    world: ''                                      # world file (docs/world.md); '' = the scenario
