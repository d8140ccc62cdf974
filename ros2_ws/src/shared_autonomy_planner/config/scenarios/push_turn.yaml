# Push and turn: the box must end turned by -0.5 rad, nearly in the open, with
# the pusher starting behind it. Exercises off-centre sticking pushes (rotation).
task: pushing
name: push_turn
box: {size: [0.09, 0.09], height: 0.065, mass: 1.0, start: [0.40, 0.05, 0.0]}
pusher: {radius: 0.008, start: [0.335, 0.05], max_speed: 0.1}
friction: {pusher_box: 0.3, box_table: 0.35}
goal: {pose: [0.50, -0.02, -0.5], tolerance: {position: 0.01, yaw: 0.1}}
workspace: {lower: [0.31, -0.21], upper: [0.59, 0.17]}
walls:
  - {points: [[0.56, 0.15], [0.56, 0.06]], radius: 0.01, spacing: 0.015}
horizon: {intervals: 40, duration: 6.0}
