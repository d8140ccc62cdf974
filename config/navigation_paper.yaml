# Paper-like choices (sa-plan/sa-experiment --paper-settings), applied over config/navigation.yaml.
# See docs/readme/navigation.md (sensitivity study) for what each choice does to the success rates.
problem:
  cost_form: norm
  obstacle_form: distance
  clearance_margin: 0.0
solver:
  default_solver: ipopt
  success_criterion: converged
corridor:
  enabled: false
