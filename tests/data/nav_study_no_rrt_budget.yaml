# Worlds that do not depend on the machine's load: RRT* stops at its iteration count,
# never at its safety time budget (which a loaded machine can hit, changing the path
# and so the synthetic operator's clicks).
world:
  rrt_time_budget_s: 3600.0
