# Parameters of one uav_search_agent node (one per UAV), every default written down.
# Units: m, s, rad. Names and meanings: docs/parameters.md. The launcher sets uav_id, fleet
# and planner (mpc, lawnmower or cover) per process; seeker, dynamics and estimator must match the world's.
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
    lawnmower: {margin: 2.0, turn_radius: 60.0, lead_in: 30.0, lookahead: 40.0, rate_gain: 2.0}
    cover:
      cell: 5.0
      turn_radius: 60.0
      lead_in: 30.0
      lookahead: 40.0
      rate_gain: 2.0
      recheck_steps: 10
      refly_share: true
      claim_plans: false
      end_margin: 10.0
      lookahead_candidates: 12
      plan_steps: 64
      margin: 2.0
      straight_tolerance: 0.02
    planner: mpc
