# scene_viewer: the operator's view of the virtual scene (matplotlib).
# Installed as share/shared_autonomy_planner/config/scene_viewer.yaml; from the repository
# root: scene_viewer --ros-args --params-file config/scene_viewer.yaml
scene_viewer:
  ros__parameters:
    scenario: package://shared_autonomy_planner/config/scenarios/fig4_channel.yaml
    snapshot_path: ''             # a PNG path runs headless and writes snapshots there
    refresh_rate_hz: 5.0
    executed_height_m: 0.03       # m: tool tips higher than this are not pushing (push at 0.02)
