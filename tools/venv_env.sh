# Puts the project venv's ROS 2 Jazzy (PyPI wheels) on the environment, as
# /opt/ros/jazzy/setup.bash does for a system install. Sourced, not run.
_uavs_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
_uavs_venv="$_uavs_root/.venv"
export VIRTUAL_ENV="$_uavs_venv"
export PATH="$_uavs_venv/bin:$PATH"
export AMENT_PREFIX_PATH="$_uavs_venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export CMAKE_PREFIX_PATH="$_uavs_venv${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
export ROS_DISTRO=jazzy
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
unset _uavs_venv
