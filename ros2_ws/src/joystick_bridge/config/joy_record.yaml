# joy_record: /joy (and the topics below) recorded to a rosbag2 (like ros2 bag record -o).
joy_record:
  ros__parameters:
    output: ''                   # rosbag2 directory to create; empty: joy_YYYY_MM_DD-HH_MM_SS
    storage: mcap                # mcap or sqlite3
    # topics: [/heuristic/demonstration]   # recorded besides /joy (default none)
