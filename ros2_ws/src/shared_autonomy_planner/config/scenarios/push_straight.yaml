# A short straight push inside the Nextage's reach: the pusher starts just behind the box's
# -x face, one circle stands nearby. Small enough for C5 (bonmin) at a few knots.
task: pushing
name: push_straight
box: {size: [0.09, 0.09], height: 0.065, mass: 1.0, start: [0.40, 0.0, 0.0]}
pusher: {radius: 0.008, start: [0.34, 0.0], max_speed: 0.1}
friction: {pusher_box: 0.3, box_table: 0.35}
goal: {pose: [0.46, 0.0, 0.0], tolerance: {position: 0.01, yaw: 0.1}}
workspace: {lower: [0.31, -0.21], upper: [0.59, 0.17]}
obstacles:
  - {center: [0.45, 0.10], radius: 0.02}
horizon: {intervals: 12, duration: 3.0}
