# QoS overrides for `ros2 bag play` of a mission recording (--qos-profile-overrides-path):
#   ros2 bag play results/mission-seed1/recording --qos-profile-overrides-path \
#     $(ros2 pkg prefix uav_search_tools)/share/uav_search_tools/config/replay_qos.yaml
# The player offers a topic recorded transient local so again, but at its default
# history depth (10): without this file a late subscriber gets the last 10 steps of
# /world/metrics, with it every step (up to 100000). /world/mission keeps its latest.
/world/metrics:
  history: keep_last
  depth: 100000
  reliability: reliable
  durability: transient_local
/world/mission:
  history: keep_last
  depth: 1
  reliability: reliable
  durability: transient_local
