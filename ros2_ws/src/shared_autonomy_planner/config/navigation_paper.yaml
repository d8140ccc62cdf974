# Paper-like choices (sa-plan/sa-experiment --paper-settings), applied over config/navigation.yaml.
# See docs/readme/navigation.md (sensitivity study) for what each choice does to the success rates.
solver:
  default_solver: ipopt
  warm_mu_init: 0.1
  warm_bound_push: 0.01
  ipopt_max_iter: 500
  retry_cold: false
  clear_seed: false
corridor:
  enabled: false
world:
  min_radius: 0.05
  max_radius: 0.15
