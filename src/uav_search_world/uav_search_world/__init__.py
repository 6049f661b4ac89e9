"""uav_search_world: the simulated world (ground truth, unknown to the UAVs).

Plain Python: the world (scenario, visibility, world, truth) and the mission
(mission, inputs, step_loop, relay, link_faults, metrics_worker, results,
mission_stats, world_setup, parameters); only world_node and the ros_* modules
touch ROS.
"""
