# Navigation planner and study defaults (problems/navigation/settings.py; a test keeps them equal).
# Units: metres, seconds; weights of the regulariser xi_x in 1/(m^2 s), xi_u in s/m^2.
problem:
  cost_form: squared
  obstacle_form: squared
  clearance_margin: 0.0001
  state_weight: 100.0
  control_weight: 0.01
  obstacle_slot_step: 4
solver:
  default_solver: fatrop
  ipopt_tol: 1.0e-08
  ipopt_max_iter: 3000
  ipopt_mu_strategy: monotone
  fatrop_tol: 1.0e-06
  fatrop_max_iter: 1000
  mu_init: 0.1
  bound_push: 0.01
  warm_mu_init: 0.0001
  warm_bound_push: 1.0e-05
  retry_cold: true
  clear_seed: true
  clear_seed_margin: 0.005
  clear_seed_passes: 10
  success_criterion: verified
corridor:
  enabled: true
  width: 0.1
check:
  dynamics_tol: 1.0e-06
  endpoint_tol: 1.0e-06
  bounds_tol: 1.0e-06
  clearance_tol: 1.0e-06
world:
  min_obstacles: 0
  max_obstacles: 35
  min_radius: 0.02
  max_radius: 0.07
  free_radius: 0.05
  knots: 50
  duration: 1.0
  rrt_iterations: 1500
  rrt_time_budget_s: 30.0
  rrt_collision_resolution: 0.002
operator:
  waypoints: 3
  noise_std: 0.02
time_limits:            # wall-clock limit of one solve per condition, s (0: none)
  c1: 60.0
  c2: 60.0
  c3: 60.0
