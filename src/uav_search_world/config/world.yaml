# Parameters of the uav_search_world node, every default written down.
# Units: m, s, rad. Names and meanings: docs/parameters.md. seeker, dynamics and
# estimator must match the agents' (they model the same UAVs).
world:
  ros__parameters:
    seed: 1
    scenario_file: ''
    duration: 600.0
    mode: lockstep
    control_timeout: 5.0
    start_timeout: 60.0
    output_dir: ''
    publish_truth: true
    extra_subscribers: 0
    scenario:
      region: [0.0, 0.0, 300.0, 300.0]
      altitude: 100.0
      obstacle_count: 7
      obstacle_side: [40.0, 60.0]
      obstacle_height: [80.0, 90.0]
      obstacle_spacing: 20.0
      target_count: 10
      target_max_obstacle_distance: 15.0
      uav_count: 4
      uav_start_region: [0.0, 0.0, 300.0, 300.0]
      max_draws: 100000
    world:
      noise_bound: [5.0, 5.0]
      comm_range: 200.0
      comm_blocked_by_obstacles: false
    seeker: {depression: 1.1780972450961724, aperture_azimuth: 0.7853981633974483,
      aperture_elevation: 0.7853981633974483}
    dynamics: {period: 0.5, speed: 16.6, substeps: 5, yaw_rate_bound: 0.3, input_bound: 0.15}
    estimator:
      region: [0.0, 0.0, 300.0, 300.0]
      noise_bound: [5.0, 5.0]
      tile_size: 50.0
      max_vertices: 250
      simplify_tolerance: 0.25
