# The example of DESIGN.md section 4: one obstacle in the middle of the unit square.
task: navigation
start: [0.05, 0.05]
goal: [0.95, 0.95]
bounds: {lower: [0.0, 0.0], upper: [1.0, 1.0]}
obstacles:
  - {center: [0.5, 0.5], radius: 0.1}
horizon: {knots: 50, duration: 1.0}
operator:
  waypoints: [[0.2, 0.3], [0.6, 0.3], [0.9, 0.8]]
