# Parameters of one uav_search_agent node (one per UAV), every default written down.
# Units: m, s, rad. Names and meanings: docs/parameters.md. The launcher sets uav_id, fleet
# and planner per process; seeker, dynamics and estimator must match the world's.
/**:
  ros__parameters:
    uav_id: 1
    fleet: [1, 2, 3, 4]
    wait_timeout: 5.0
    extra_subscribers: 0
    seeker: {depression: 1.1780972450961724, aperture_azimuth: 0.7853981633974483,
      aperture_elevation: 0.7853981633974483}
    dynamics: {period: 0.5, speed: 16.6, substeps: 5, yaw_rate_bound: 0.3, input_bound: 0.15}
    estimator:
      region: [0.0, 0.0, 300.0, 300.0]
      noise_bound: [5.0, 5.0]
      tile_size: 50.0
      max_vertices: 250
      simplify_tolerance: 0.25
    mpc:
      horizon: 2
      input_levels: [-1.0, -0.5, 0.0, 0.5, 1.0]
      alpha1: 0.002
      alpha2: 1.0
      lam: 100.0
      cell: 2.5
      heading_bins: 720
    lawnmower: {lane_spacing: 60.0, capture_radius: 25.0, heading_gain: 1.0, rate_gain: 2.0}
    planner: mpc
