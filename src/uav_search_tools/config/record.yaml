# Parameters of the uav_search_tools `record` node (rosbag2 recorder), every default written down.
# Names and meanings: docs/parameters.md. The launcher (`start --record`) sets output, storage, fleet
# and steps for its mission.
recorder:
  ros__parameters:
    output: mission_bag
    storage: mcap
    fleet: [1, 2, 3, 4]
    steps: 0
    publish_truth: true
