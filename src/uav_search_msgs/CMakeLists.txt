cmake_minimum_required(VERSION 3.16)
project(uav_search_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/PolygonSet.msg"
  "msg/UavState.msg"
  "msg/ControlCommand.msg"
  "msg/PlannedInputs.msg"
  "msg/Detection.msg"
  "msg/Observation.msg"
  "msg/TargetEstimate.msg"
  "msg/SharedEstimate.msg"
  "msg/CommunicationGraph.msg"
  "msg/Obstacle.msg"
  "msg/TargetTruth.msg"
  "msg/GroundTruth.msg"
  "msg/MissionMetrics.msg"
  "msg/MissionState.msg"
  "msg/EstimateSummary.msg"
  "msg/RelayNotice.msg"
  DEPENDENCIES std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
