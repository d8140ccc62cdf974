# The paper's Fig. 4 scene, scaled into the Nextage's reach (right arm + chest free,
# see shared/nextage/KINEMATICS.md): the pusher starts beside the box on its +y side,
# pushes it towards -y, then changes to the -x face and pushes it +x into the gap between
# two L-shaped walls drawn as chains of circles. Table frame, metres, radians.
task: pushing
name: fig4_channel
box: {size: [0.09, 0.09], height: 0.065, mass: 1.0, start: [0.38, 0.08, 0.0]}
pusher: {radius: 0.008, start: [0.38, 0.15], max_speed: 0.1}
friction: {pusher_box: 0.3, box_table: 0.35}
goal: {pose: [0.51, -0.07, 0.0], tolerance: {position: 0.01, yaw: 0.1}}
workspace: {lower: [0.31, -0.21], upper: [0.59, 0.17]}
walls:
  - {points: [[0.48, 0.10], [0.48, 0.01], [0.58, 0.01]], radius: 0.01, spacing: 0.015}
  - {points: [[0.48, -0.21], [0.48, -0.15], [0.58, -0.15]], radius: 0.01, spacing: 0.015}
horizon: {intervals: 60, duration: 9.0}
operator: {session: data/sessions/fig4_a}
