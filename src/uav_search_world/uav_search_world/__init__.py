"""uav_search_world: the simulated world (ground truth, unknown to the UAVs).

scenario, visibility, world and truth are plain Python; only world_node
touches ROS.
"""
