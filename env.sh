# Source this from the repository root after `make test` or `make demo` has built the
# workspace: it activates the venv and the colcon overlay (which also puts sa-plan and
# sa-experiment on PATH through the hook that colcon.meta declares).
_sa_root="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source "$_sa_root/.venv/bin/activate"
source "$_sa_root/ros2_ws/install/setup.bash"
unset _sa_root
# Discovery stays on this machine unless the caller chose otherwise (docs/network.md):
# export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET (and a ROS_DOMAIN_ID of the cell's) to reach
# a robot on the network.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
