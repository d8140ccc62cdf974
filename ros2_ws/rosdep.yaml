# rosdep keys for the Python packages this workspace takes from PyPI (no distribution
# package on Ubuntu 24.04 / Jazzy). rosdep resolves them with pip. Use:
#   echo "yaml file://$PWD/ros2_ws/rosdep.yaml" | \
#     sudo tee /etc/ros/rosdep/sources.list.d/50-shared-autonomy.list
#   rosdep update && rosdep install --from-paths ros2_ws/src --ignore-src -y
# Versions are the ones requirements.txt pins; rosdep installs the newest, so pin them
# with pip afterwards (docs/ros-install.md).
python3-casadi-pip:
  ubuntu:
    pip:
      packages: [casadi]
python3-ompl-pip:
  ubuntu:
    pip:
      packages: [ompl]
python3-rosbags-pip:
  ubuntu:
    pip:
      packages: [rosbags]
python3-mujoco-pip:
  ubuntu:
    pip:
      packages: [mujoco]
python3-dask-pip:
  ubuntu:
    pip:
      packages: [dask, distributed]
python3-pytest-ruff-pip:
  ubuntu:
    pip:
      packages: [pytest-ruff]
