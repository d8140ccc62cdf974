# joy_bridge: a Linux joystick (/dev/input/js*) published on /joy (joy-node conventions).
joy_bridge:
  ros__parameters:
    dev: /dev/input/js0          # js API device, or a FIFO fed with js_event records
    deadzone: 0.05               # fraction of full scale mapped to 0, in [0, 1)
    autorepeat_rate: 20.0        # Hz, republish an unchanged state; 0 disables
    coalesce_interval_ms: 1      # ms window that batches events into one message (joy's name)
    # coalesce_interval: 0.001   # the same in s (joy_linux's name); set one of the two
    sticky_buttons: false        # a press toggles a button
    default_trig_val: true       # apply the axis positions reported on open (joy_linux's
                                 # name; false: each axis 0.0 until it first moves)
    # invert_axes: [2]           # axis indices negated after the convention (default none)
    frame_id: joy
    reconnect_interval_s: 1.0    # s between attempts to open an absent device
