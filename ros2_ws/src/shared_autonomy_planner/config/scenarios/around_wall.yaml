# Pushing around a wall: a straight wall stands between the box and its goal, so the box
# goes sideways (-y) past the wall's end, then forward (+x). For imperfect demonstrations
# (data/sessions/wall_*). Table frame, metres, radians.
task: pushing
name: around_wall
box: {size: [0.09, 0.09], height: 0.065, mass: 1.0, start: [0.37, 0.07, 0.0]}
pusher: {radius: 0.008, start: [0.37, 0.14], max_speed: 0.1}
friction: {pusher_box: 0.3, box_table: 0.35}
goal: {pose: [0.52, -0.08, 0.0], tolerance: {position: 0.01, yaw: 0.1}}
workspace: {lower: [0.31, -0.21], upper: [0.59, 0.17]}
walls:
  - {points: [[0.46, 0.16], [0.46, 0.0]], radius: 0.01, spacing: 0.015}
horizon: {intervals: 60, duration: 10.0}
