# Source this file to use uav-search from a shell: the project venv (ROS 2
# Jazzy wheels) and the built workspace. Run tools/bootstrap first (./uavs does).
# With a system ROS 2 Jazzy, use `source /opt/ros/jazzy/setup.bash` and
# `source install/setup.bash` after your own `colcon build` instead.
_uavs_here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source "$_uavs_here/tools/venv_env.sh"
source "$_uavs_here/install/setup.bash"
unset _uavs_here _uavs_root
