"""ros2 launch uav_search_tools mission.launch.py [preset:=paper] [uavs:=4] [seed:=1] [duration:=600.0] [planner:=mpc]
                                                 [mode:=lockstep] [output_dir:=<dir>] [record:=<bag dir>]
                                                 [rviz:=true] [params_file:=<yaml>] [keystore:=<dir>]
                                                 [stop_when_certified:=true]

The same graph as the ``start`` executable, for machines with a full ROS 2
Jazzy install (launch and launch_ros): the world node and one agent per UAV
(processes named world, uav1 .. uavN), all loading the one parameter file
config/mission.yaml, then the scenario preset's (``preset:=paper|8uav-600m|16uav-1km``:
config/presets/<name>.yaml; ``uavs`` defaults to its UAV count), and the mission's keystore (``keystore:=<dir>``; by default
a new one in <output_dir>/keys, or in a temporary folder); ``record`` adds the recorder (the world and agents then
wait for it), ``rviz`` opens RViz with rviz/mission.rviz. The launch ends when
the world's mission does (with ``record``, once the recording is complete). Set ROS_DOMAIN_ID
yourself to keep parallel runs apart.
"""
import os
import tempfile

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, RegisterEventHandler, Shutdown
from launch.event_handlers import OnProcessExit
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from uav_search_agent.protocol.signing import create_keystore
from uav_search_tools.presets import DEFAULT, PRESETS, load_preset

SHARE = get_package_share_directory("uav_search_tools")


def _arg(context, name):
    return LaunchConfiguration(name).perform(context)


def _rviz_config(context):
    """rviz/mission.rviz if ``rviz:=true``, else None; without rviz2 a one-line error before any node starts."""
    if _arg(context, "rviz").lower() not in ("1", "true"):
        return None
    try:
        get_package_share_directory("rviz2")
    except PackageNotFoundError:
        raise RuntimeError("rviz:=true needs the rviz2 package (ros-jazzy-rviz2), which is not installed") from None
    return os.path.join(SHARE, "rviz", "mission.rviz")


def _nodes(context):
    rviz = _rviz_config(context)
    preset = load_preset(_arg(context, "preset"), _arg(context, "params_file"))
    uavs = int(_arg(context, "uavs") or preset.uav_count)
    fleet = list(range(1, uavs + 1))
    bag = _arg(context, "record")
    duration = float(_arg(context, "duration"))
    params = [_arg(context, "params_file"), preset.file]
    keys = _arg(context, "keystore")
    if not keys:            # a new mission id and new keys, as the start launcher makes
        keys = os.path.join(_arg(context, "output_dir") or tempfile.mkdtemp(prefix="uav-search-"), "keys")
        create_keystore(keys, fleet, force=True)
    extra = {"extra_subscribers": 1 if bag else 0, "keystore": keys}
    world = Node(package="uav_search_world", executable="world", name="world", exec_name="world", output="screen",
                 parameters=[*params, {"seed": int(_arg(context, "seed")), "duration": duration,
                                      "mode": _arg(context, "mode"), "scenario.uav_count": uavs, **extra,
                                      "output_dir": _arg(context, "output_dir"),
                                      "stop_when_certified": _arg(context, "stop_when_certified").lower() in ("1", "true")}])
    agents = [Node(package="uav_search_agent", executable="agent", name="agent", namespace=f"uav{i}",
                   exec_name=f"uav{i}", output="screen",
                   parameters=[*params, {"uav_id": i, "fleet": fleet, **extra, "planner": _arg(context, "planner")}])
              for i in fleet]
    out = [world, *agents]
    if bag:       # the mission ends when the recorder holds the world's end and every step flown
        recorder = Node(package="uav_search_tools", executable="record", name="recorder", exec_name="recorder",
                        output="screen", parameters=[*params, {
                            "output": bag, "fleet": fleet, "steps": preset.steps(duration), "keystore": keys}])
        out += [recorder, RegisterEventHandler(OnProcessExit(target_action=recorder,
                                                             on_exit=[Shutdown(reason="recording complete")]))]
    else:
        out.append(RegisterEventHandler(OnProcessExit(target_action=world,
                                                      on_exit=[Shutdown(reason="mission finished")])))
    if rviz:
        out.append(Node(package="rviz2", executable="rviz2", arguments=["-d", rviz]))
    return out


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("preset", default_value=DEFAULT, description=f"scenario preset: {', '.join(PRESETS)}"),
        DeclareLaunchArgument("uavs", default_value="", description="number of UAVs (default: the preset's)"),
        DeclareLaunchArgument("seed", default_value="1", description="scenario seed"),
        DeclareLaunchArgument("duration", default_value="600.0", description="simulated seconds"),
        DeclareLaunchArgument("planner", default_value="mpc", description="mpc, lawnmower or cover"),
        DeclareLaunchArgument("mode", default_value="lockstep", description="lockstep or realtime"),
        DeclareLaunchArgument("output_dir", default_value="", description="where the world writes its results"),
        DeclareLaunchArgument("record", default_value="", description="rosbag2 directory to record to"),
        DeclareLaunchArgument("rviz", default_value="false", description="open RViz"),
        DeclareLaunchArgument("stop_when_certified", default_value="false",
                              description="end the mission at its first certified step"),
        DeclareLaunchArgument("keystore", default_value="", description="the mission's keystore (default: a new one)"),
        DeclareLaunchArgument("params_file", default_value=os.path.join(SHARE, "config", "mission.yaml"),
                              description="the parameter file of every node"),
        OpaqueFunction(function=_nodes),
    ])
