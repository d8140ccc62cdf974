# joy_replay: the Joy topic of a rosbag2 played on /joy with the recorded timing.
# The bag is given on the command line: -p bag:=data/sessions/<name>
joy_replay:
  ros__parameters:
    topic: ''                    # Joy topic in the bag; empty: the bag's only Joy topic
    rate: 1.0                    # playback speed factor
    loop: false                  # play again from the start when done (never exits)
    start_offset: 0.0            # s of the recording skipped
    restamp: true                # header.stamp = when due (play start + offset); false: as recorded
    wait_for_subscribers: 1      # subscribers on /joy to wait for before the first message
    subscriber_timeout: 10.0     # s to wait for them, then play anyway (with a warning)
