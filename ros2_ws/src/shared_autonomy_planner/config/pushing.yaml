# Pushing planner settings (problems/pushing/settings.py holds the same defaults; a test
# keeps them equal). Pass another file of this shape to `sa-experiment push --settings`.
problem:
  control_weight: 1.0            # w_u of sum w_u ||u||^2 dt (squared: smooth, timing fixed)
  force_weight: 0.1              # w_f of sum w_f ||f||^2 dt (least contact force)
  slip_weight: 0.01              # w_v of sum w_v (v+ + v-) dt (free modes: least slip split)
  state_weight: 10.0             # xi_x of the regulariser, 1/(m^2 s)
  reference_control_weight: 0.1  # xi_u of the regulariser, s/m^2
  face_margin: 0.005             # m kept between a contact point and the end of its face
  contact_gap: 0.0009            # m, gap of a planned contact (inside the 1 mm contact tolerance)
  clearance_margin: 0.001        # m added to every wall radius in the NLP
  wall_slots: 16                 # wall circles per knot in the NLP: the nearest to box and pusher
  wall_reselect_distance: 0.005  # m: a circle left out comes this close: solve again, warm
  wall_reselections: 2           # at most this many extra solves for that
  goal_fraction: 0.7             # the NLP's goal box is this fraction of the goal tolerance
  rigid_goal_blend: true         # human seed: the goal miss turns the pusher with the box
  seed_speed_retime: true        # human seed: retimed so the pusher keeps within max_speed
  seed_speed_fraction: 0.8       # ... within this fraction of it (room for the goal blend)
  seed_box_rollout: rolled_blended  # C4 human seed: box rolled by the NLP model, goal-blended
  seed_box_rollout_defect: 0.01  # ... only when the human seed breaks a box row by more (m, rad)
  superellipse_exponent: 16      # smooth outline of the box for clearance rows
  max_normal_force: 0.5          # bound on f_n (model units, m/s); big-M of C5
homotopy:
  cold_relaxations: [1.0e-4, 1.0e-5, 1.0e-6, 1.0e-7]   # |f_n gap| <= eps, straight seed
  warm_relaxations: [1.0e-7]                            # human seed: already complementary
solver:
  default_solver: ipopt
  ipopt_tol: 1.0e-6
  objective_scaling: 1000.0      # IPOPT obj_scaling_factor (the cost is ~1e-2)
  ipopt_max_iter: 3000
  cold_mu_init: 0.1              # barrier start from a straight-line seed
  warm_mu_init: 1.0e-4           # from a human seed, fixed modes
  free_warm_mu_init: 1.0e-3      # from a human seed, free modes
  warm_constr_mult_init_max: 0.0 # fixed modes from a seed: least-squares multipliers off
  warm_barrier_tol_factor: 10.0   # fixed modes from a seed: IPOPT barrier_tol_factor (decision 0046)
  warm_bound_push: 1.0e-4
  free_warm_start_point: true    # free modes from a seed: IPOPT warm_start_init_point
  warm_mult_bound_push: 1.0e-2   # its floor of the bound multipliers
  mumps_permuting_scaling: 0     # IPOPT's MUMPS: MC64 permuting scaling off (default 7)
  mumps_scaling: 0               # and its row/column scaling off (default 77; decision 0037)
  bonmin_algorithm: B-BB
  bonmin_node_max_iter: 500
check:
  dynamics_tol: 1.0e-6           # m
  integration_substeps: 16       # push_step substeps per interval of the fine integration
  step_position_tol: 1.0e-3      # m, planned box step against the fine integration
  step_yaw_tol: 1.0e-2           # rad
  contact_gap_tol: 1.0e-3        # m (also push_step's contact tolerance)
  cone_tol: 1.0e-6
  clearance_tol: 5.0e-4          # m
  bounds_tol: 1.0e-6             # m, m/s
study:
  box_start_x: [0.375, 0.40]
  box_start_y: [0.05, 0.09]
  goal_x: [0.49, 0.52]
  goal_y: [-0.10, -0.03]
  gap_width: [0.13, 0.16]        # m of free width between the walls
  c5_knots: 8
time_limits:                     # wall-clock limit of one solve per condition, s (0: none)
  c1: 300.0
  c2: 120.0
  c3: 120.0
  c4: 120.0
  c5: 60.0                       # bonmin checks it between nodes; a study kills overruns
