# A wider channel than fig4's: the same push (towards -y, then +x into the gap between
# two L-shaped walls), with walls 0.06 m further apart and a shorter first push. For
# imperfect demonstrations (data/sessions/wide_*), a scene family the random fig4-family
# scenes do not cover. Table frame, metres, radians.
task: pushing
name: wide_channel
box: {size: [0.09, 0.09], height: 0.065, mass: 1.0, start: [0.38, 0.07, 0.0]}
pusher: {radius: 0.008, start: [0.38, 0.14], max_speed: 0.1}
friction: {pusher_box: 0.3, box_table: 0.35}
goal: {pose: [0.52, -0.06, 0.0], tolerance: {position: 0.01, yaw: 0.1}}
workspace: {lower: [0.31, -0.21], upper: [0.59, 0.17]}
walls:
  - {points: [[0.48, 0.10], [0.48, 0.04], [0.58, 0.04]], radius: 0.01, spacing: 0.015}
  - {points: [[0.48, -0.21], [0.48, -0.17], [0.58, -0.17]], radius: 0.01, spacing: 0.015}
horizon: {intervals: 60, duration: 10.0}
