# key_joy: the terminal keyboard as a joystick, in the pushing interface's /joy layout.
key_joy:
  ros__parameters:
    publish_rate: 50.0           # Hz
    axis_value: 1.0              # axis magnitude while its key is held, (0, 1]
    key_timeout: 0.7             # s a key counts as held after its first press (repeat delay)
    repeat_timeout: 0.15         # s a repeating key counts as held after each repeat
    end_hold: 0.5                # s buttons[1] (end of demonstration) stays pressed
    frame_id: joy
