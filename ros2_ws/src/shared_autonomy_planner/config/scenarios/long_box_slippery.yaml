# Another box: longer (0.12 x 0.07 m), lighter contact friction (0.15 between pusher and
# box, 0.25 on the table), pushed forward along its length, then sideways into a bay
# between two walls. For imperfect demonstrations (data/sessions/longbox_*).
# Table frame, metres, radians.
task: pushing
name: long_box_slippery
box: {size: [0.12, 0.07], height: 0.05, mass: 0.6, start: [0.40, 0.06, 0.0]}
pusher: {radius: 0.008, start: [0.33, 0.06], max_speed: 0.1}
friction: {pusher_box: 0.15, box_table: 0.25}
goal: {pose: [0.48, -0.06, 0.0], tolerance: {position: 0.01, yaw: 0.1}}
workspace: {lower: [0.31, -0.21], upper: [0.575, 0.17]}
walls:
  - {points: [[0.59, 0.02], [0.59, -0.14]], radius: 0.01, spacing: 0.015}
horizon: {intervals: 60, duration: 10.0}
