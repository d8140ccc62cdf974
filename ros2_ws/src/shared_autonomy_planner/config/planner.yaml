# planner: plans each demonstration under a condition, then maps it to the Nextage arm.
# Installed as share/shared_autonomy_planner/config/planner.yaml; from the repository
# root: planner --ros-args --params-file config/planner.yaml
planner:
  ros__parameters:
    scenario: package://shared_autonomy_planner/config/scenarios/fig4_channel.yaml   # as nextage_sim
    condition: C4                 # C1..C5 (DESIGN.md section 1)
    solver: ''                    # CasADi plugin; '': the condition's own (ipopt; bonmin for C5)
    regularise: false             # add the regulariser towards the demonstration
    settings_file: ''             # pushing settings YAML (config/pushing.yaml shape); '': defaults
    control_weight: 1.0           # w_u of the running cost w_u ||u||^2 dt
    state_weight: 10.0            # xi_x of the regulariser (C3, or regularise: true)
    reference_control_weight: 0.1 # xi_u of the regulariser
    robot_config: package://shared_autonomy_planner/config/robot.yaml   # tool, IK joints, home per arm
    arm: right
    table_xyz: [0.0, 0.0, 0.0]    # m, table frame origin in WAIST (as in nextage_sim.yaml)
    table_yaw: 0.0                # rad
    approach_height_m: 0.05       # m above the pushing height to arrive and leave
    approach_time_s: 1.0          # s to descend onto the table and to rise after the push
    travel_speed_fraction: 0.3    # of the joint velocity limits for the move to the path
    velocity_limit_fraction: 0.9  # joint speeds stay below this share of their limits
    robot_description_timeout_s: 30.0
    status_period_s: 1.0
    execution: open_loop          # open_loop: publish the whole plan; mpc: track it from /box/pose
    mpc_rate: 25.0                # Hz of the closed loop (execution mpc)
    mpc_intervals: 10             # intervals of the receding horizon (the plan's dt each)
    mpc_solver: rti               # rti (SQP steps, decision 0025), fatrop or ipopt
    mpc_max_failed: 5             # late or failed cycles in a row that stop the arm
