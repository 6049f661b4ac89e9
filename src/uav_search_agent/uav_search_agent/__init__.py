"""uav_search_agent: one UAV's set-membership estimator and planners, and the node wrapping them.

Rooms, by layer (each imports only the rooms above it):
  model/       cones, seeker, dynamics, polygons, tiles: the geometry of the paper's model
  estimation/  the set-membership estimator (Sec. III-IV) and what a UAV shares of it
  planning/    the planners (the paper's SM-MPC, the lawnmower, cover) and Dubins paths
  protocol/    signing, message bounds, rejections: what a message must be to count
  ros/         the node and every ROS adapter; the only room that imports rclpy or messages
Top level: ``agent`` (one UAV, ROS-free), ``parameters`` and ``params_io``.
"""
