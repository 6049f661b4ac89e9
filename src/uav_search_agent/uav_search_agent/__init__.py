"""uav_search_agent: one UAV's set-membership estimator and SM-MPC.

The modules here (cones, seeker, dynamics, polygons, estimator, mpc,
lawnmower, agent) are plain Python: they import neither rclpy nor message
types. Only ``agent_node`` and ``msg_conversions`` touch ROS.
"""
