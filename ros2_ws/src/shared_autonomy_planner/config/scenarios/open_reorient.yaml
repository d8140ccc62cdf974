# Re-orientation in open space: the box goes 0.1 m forward and turns by +0.35 rad, with
# no wall near it; a person turns it by pushing off-centre. For imperfect demonstrations
# (data/sessions/reorient_*). Table frame, metres, radians.
task: pushing
name: open_reorient
box: {size: [0.09, 0.09], height: 0.065, mass: 1.0, start: [0.39, 0.0, 0.0]}
pusher: {radius: 0.008, start: [0.33, 0.0], max_speed: 0.1}
friction: {pusher_box: 0.3, box_table: 0.35}
goal: {pose: [0.49, 0.02, 0.35], tolerance: {position: 0.012, yaw: 0.12}}
workspace: {lower: [0.31, -0.21], upper: [0.59, 0.17]}
walls: []
horizon: {intervals: 50, duration: 8.0}
