# A cluttered world like the paper's Fig. 2a, with clicks a person might make.
task: navigation
start: [0.05, 0.05]
goal: [0.95, 0.95]
bounds: {lower: [0.0, 0.0], upper: [1.0, 1.0]}
obstacles:
  - {center: [0.25, 0.22], radius: 0.07}
  - {center: [0.45, 0.45], radius: 0.10}
  - {center: [0.62, 0.30], radius: 0.06}
  - {center: [0.30, 0.62], radius: 0.06}
  - {center: [0.72, 0.68], radius: 0.08}
  - {center: [0.55, 0.82], radius: 0.05}
  - {center: [0.85, 0.45], radius: 0.05}
  - {center: [0.15, 0.45], radius: 0.04}
  - {center: [0.80, 0.88], radius: 0.035}
  - {center: [0.40, 0.88], radius: 0.05}
horizon: {knots: 50, duration: 1.0}
operator:
  waypoints: [[0.45, 0.22], [0.60, 0.55], [0.88, 0.72]]
