# Preset `16uav-1km`: 16 UAVs on 1 km x 1 km, obstacles and targets at the paper's densities.
# Load it after mission.yaml:  --params-file mission.yaml --params-file presets/16uav-1km.yaml
#
#   region           1000 m x 1000 m = 1,000,000 m^2 (11.1x the paper's)
#   obstacles        78  (7 per 90,000 m^2 -> 77.8, as the paper)
#   targets          111 (10 per 90,000 m^2 -> 111.1, as the paper)
#   UAVs             16  (1 per 62,500 m^2: 0.36x the paper's UAV density), starting anywhere in the region
# Scaled: the region X_T (estimator.region, which the scenario searches), the UAV start region (the whole region),
# the obstacle, target and UAV counts, the fleet, and one bound: bounds.max_targets (111 targets do
# not fit the default 64). Kept (mission.yaml): altitude 100 m, the 8 cones, comm range 200 m,
# noise +-5 m, T = 0.5 s, speed 16.6 m/s, obstacle sizes and spacing, the 15 m target-obstacle
# distance, the 50 m tiles, every planner parameter and the other bounds (the largest estimate
# measured, 671 KB in a 60 s mission, is below bounds.max_message_bytes, 1 MiB; a larger one would be
# rejected and counted in summary.json's rejections, never fused).
#
# Raised for lockstep (docs/parameters.md): wait_timeout 20 s and control_timeout 40 s (defaults 2 s and
# 5 s). A lockstep step waits for every UAV; with this many agent processes on 2 cores a step takes
# longer than the default 2 s wait (16uav-1km: 2.4 s median, measured), and an agent that stops
# waiting fuses and plans with less than the in-process runner, which costs lockstep its determinism.
# Realtime mode is unaffected (agents wait at most 0.6 T there); a crashed agent costs one control_timeout.
# world_silence_timeout stays 10 s: the world's heartbeat (every second) marks a long step as no silence.
# start_timeout 120 s (default 60 s): 16 agent processes start on 2 cores.
/**:
  ros__parameters:
    wait_timeout: 20.0
    control_timeout: 40.0
    start_timeout: 120.0
    fleet: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16]
    estimator:
      region: [0.0, 0.0, 1000.0, 1000.0]
    bounds:
      max_targets: 128
    scenario:
      obstacle_count: 78
      target_count: 111
      uav_count: 16
      uav_start_region: [0.0, 0.0, 1000.0, 1000.0]
