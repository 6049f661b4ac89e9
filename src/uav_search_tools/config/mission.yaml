# uav-search: every parameter of every node, every default written down once.
# Units: m, s, rad. Meanings and ranges: docs/parameters.md, or `ros2 param describe <node> <name>`.
# One file for the whole mission: the launcher, mission.launch.py and `ros2 run --params-file` load it.
#
# Everything is in the one wildcard block `/**`, grouped by node below. A node takes the names it
# declares and ignores the others (world, agent, recorder and watch share `fleet`,
# `extra_subscribers` and `publish_truth`, with the same meaning; each is written once, and the
# loader refuses a name written twice). The scenario's region and altitude and bounds.altitude are
# not parameters: they are estimator.region and dynamics.altitude. Why not a block per node
# (`world:`, `/**/agent:`) as Nav2 does: a node-named block overrides the `-p name:=value`
# arguments of `ros2 run`, which go into `/**`; one wildcard block lets `-p` win, as a user expects.
/**:
  ros__parameters:
    # The UAV model, shared by the world and every agent: they must agree (the agents check the world's).
    seeker: {depression: 1.1780972450961724, aperture_azimuth: 0.7853981633974483, aperture_elevation: 0.7853981633974483}
    dynamics: {period: 0.5, speed: 16.6, substeps: 5, yaw_rate_bound: 0.3, input_bound: 0.15, altitude: 100.0}
    estimator:
      region: [0.0, 0.0, 300.0, 300.0]
      search_area: ""
      noise_bound: [5.0, 5.0]
      tile_size: 50.0
      max_vertices: 250
      simplify_tolerance: 0.25
      byzantine_tolerance: 0
    # Both: the mission's keystore (`./uavs keys create --out keys --uavs 4`; the launcher makes one per mission;
    # the recorder takes it too) and the bounds on every field of an inbound message (docs/messages.md).
    keystore: ''
    bounds:
      max_message_bytes: 1048576
      max_targets: 64
      max_target_id: 1000
      max_set_vertices: 20000
      max_inputs: 64
      max_tasks: 1024
      max_uavs: 1024
      max_step: 10000000
      altitude_tolerance: 10.0
      max_flight_path_angle: 0.1
      max_abs_heading: 6.283185307179586
      max_abs_position: 1000000.0
      tolerance: 1.0e-09
      max_per_step: 8
      late_steps: 20
    # Both (each waits for this many subscribers besides the world or the agents; 1 with a recorder).
    extra_subscribers: 0
    # The world node.
    seed: 1
    scenario_file: ''
    duration: 600.0
    mode: lockstep
    control_timeout: 5.0
    start_timeout: 60.0
    output_dir: ''
    publish_truth: true
    sets_steps: [-1]
    stop_when_certified: false
    metrics_wait: 30.0
    scenario:
      obstacle_count: 7
      obstacle_side: [40.0, 60.0]
      obstacle_height: [80.0, 90.0]
      obstacle_spacing: 20.0
      target_count: 10
      target_max_obstacle_distance: 15.0
      uav_count: 4
      uav_start_region: [0.0, 0.0, 300.0, 300.0]
      max_draws: 100000
    world: {comm_range: 200.0, comm_blocked_by_obstacles: false}
    link: {loss: 0.0, max_delay: 0, duplication: 0.0, reorder: true, seed: 0}
    # Every agent node (/uav<i>/agent); uav_id, fleet and planner (mpc, lawnmower or cover) are set per process.
    mpc:
      horizon: 2
      input_levels: [-1.0, -0.5, 0.0, 0.5, 1.0]
      alpha1: 0.002
      alpha2: 1.0
      lam: 100.0
      cell: 2.5
      heading_bins: 720
    tracking: {margin: 2.0, turn_radius: 60.0, lead_in: 30.0, lookahead: 40.0, rate_gain: 2.0}   # lawnmower and cover
    cover:
      cell: 5.0
      recheck_steps: 10
      refly_share: true
      claim_plans: false
      end_margin: 10.0
      lookahead_candidates: 12
      plan_steps: 64
      straight_tolerance: 0.02
      claim_lease: 5.0
      claim_timeout: 45.0
      residue_value: 100
    sharing: {full_every: 20}
    planner: mpc
    uav_id: 1
    fleet: [1, 2, 3, 4]
    wait_timeout: 2.0
    world_silence_timeout: 10.0
    stats_file: ''
    # The rosbag2 recorder (`start --record`); it also takes fleet, publish_truth and keystore.
    output: mission_bag
    storage: mcap
    steps: 0
    # The live monitor (`./uavs watch`); it also takes fleet.
    rate: 2.0
    check_invariant: true
    clear: true
