# heuristic_model: the joystick drives a virtual pusher and box; publishes the demonstration.
# Installed as share/shared_autonomy_planner/config/heuristic_model.yaml; from the
# repository root: heuristic_model --ros-args --params-file config/heuristic_model.yaml
# Joystick layout (as key_joy publishes it): axes[0] pusher +y (left), axes[1] pusher +x
# (forward), axes[2] rotation (reserved); buttons[0] trigger (held = in contact),
# buttons[1] end of the demonstration.
heuristic_model:
  ros__parameters:
    scenario: package://shared_autonomy_planner/config/scenarios/fig4_channel.yaml
    axis_x: 1
    axis_y: 0
    axis_rotation: 2
    trigger_button: 0
    end_button: 1
    speed: 0.0                    # m/s at full deflection; 0: the scenario's pusher.max_speed
    rate_hz: 50.0                 # Hz, fixed update rate of the model
    capture_distance: 0.02        # m: the trigger snaps the pusher onto a face this near
    idle_threshold: 0.05          # axis value below which the stick counts as centred
    idle_timeout_s: 3.0           # s of /joy silence that also ends a demonstration
    input_latency_s: 0.25         # s of quiet /joy after which the preview runs ahead
    output_dir: out/demonstrations   # demonstration files (JSON); '' writes none
    preview_rate_hz: 10.0         # Hz of /heuristic/preview markers
    frame_id: table
