"""ros2 launch uav_search_tools mission.launch.py [uavs:=4] [seed:=1] [duration:=600.0] [planner:=mpc]
                                                 [record:=<bag dir>] [rviz:=true]

The same graph as the ``start`` executable, for machines with a full ROS 2
Jazzy install (launch and launch_ros): the world node and one agent per UAV,
each with its package's parameter file; ``record`` adds the recorder (the
world and agents then wait for it), ``rviz`` opens RViz with rviz/mission.rviz.
Set ROS_DOMAIN_ID yourself to keep parallel runs apart.
"""
import os

import yaml
from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, RegisterEventHandler, Shutdown
from launch.event_handlers import OnProcessExit
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _nodes(context):
    uavs = int(LaunchConfiguration("uavs").perform(context))
    fleet = list(range(1, uavs + 1))
    bag = LaunchConfiguration("record").perform(context)
    duration = float(LaunchConfiguration("duration").perform(context))
    extra = {"extra_subscribers": 1 if bag else 0}
    world_yaml = os.path.join(get_package_share_directory("uav_search_world"), "config", "world.yaml")
    agent_yaml = os.path.join(get_package_share_directory("uav_search_agent"), "config", "agent.yaml")
    world = Node(package="uav_search_world", executable="world", name="world", output="screen",
                 parameters=[world_yaml, {"seed": int(LaunchConfiguration("seed").perform(context)),
                                          "duration": duration, "scenario.uav_count": uavs, **extra,
                                          "output_dir": LaunchConfiguration("output_dir").perform(context)}])
    agents = [Node(package="uav_search_agent", executable="agent", name="agent", namespace=f"uav{i}",
                   output="screen", parameters=[agent_yaml, {"uav_id": i, "fleet": fleet, **extra,
                                                             "planner": LaunchConfiguration("planner").perform(context)}])
              for i in fleet]
    out = [world, *agents]
    if bag:       # the mission ends when the recorder holds every step
        with open(world_yaml) as f:
            period = float(yaml.safe_load(f)["world"]["ros__parameters"]["dynamics"]["period"])
        recorder = Node(package="uav_search_tools", executable="record", name="recorder", output="screen",
                        parameters=[{"output": bag, "fleet": fleet, "steps": int(round(duration / period))}])
        out += [recorder, RegisterEventHandler(OnProcessExit(target_action=recorder,
                                                             on_exit=[Shutdown(reason="recording complete")]))]
    else:
        out.append(RegisterEventHandler(OnProcessExit(target_action=world,
                                                      on_exit=[Shutdown(reason="mission finished")])))
    if LaunchConfiguration("rviz").perform(context).lower() in ("1", "true"):
        rviz = os.path.join(get_package_share_directory("uav_search_tools"), "rviz", "mission.rviz")
        out.append(Node(package="rviz2", executable="rviz2", arguments=["-d", rviz]))
    return out


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("uavs", default_value="4"),
        DeclareLaunchArgument("seed", default_value="1"),
        DeclareLaunchArgument("duration", default_value="600.0"),
        DeclareLaunchArgument("planner", default_value="mpc"),
        DeclareLaunchArgument("output_dir", default_value=""),
        DeclareLaunchArgument("record", default_value="", description="rosbag2 directory to record to"),
        DeclareLaunchArgument("rviz", default_value="false"),
        OpaqueFunction(function=_nodes),
    ])
