"""uav_search_agent: one UAV's set-membership estimator and SM-MPC.

The modules here (cones, seeker, dynamics, polygons, tiles, estimator, mpc,
lawnmower, agent, signing, message_bounds, parameters, ...) are plain Python:
they import neither rclpy nor message types. Only ``agent_node`` and the
``ros_*`` adapters touch ROS.
"""
