# Preset `8uav-600m`: 8 UAVs on 600 m x 600 m, obstacles and targets at the paper's densities.
# Load it after mission.yaml:  --params-file mission.yaml --params-file presets/8uav-600m.yaml
#
#   region           600 m x 600 m = 360,000 m^2 (4x the paper's)
#   obstacles        28  (7 per 90,000 m^2, as the paper)
#   targets          40  (10 per 90,000 m^2, as the paper)
#   UAVs             8   (1 per 45,000 m^2: half the paper's UAV density), starting anywhere in the region
# Scaled: the region X_T (estimator.region, which the scenario searches), the UAV start region (the whole region),
# the obstacle, target and UAV counts, the fleet. Kept (mission.yaml): altitude 100 m, the 8 cones,
# comm range 200 m, noise +-5 m, T = 0.5 s, speed 16.6 m/s, obstacle sizes and spacing, the 15 m
# target-obstacle distance, the 50 m tiles, every planner parameter and every message bound
# (40 targets <= bounds.max_targets 64; the largest estimate measured, 285 KB in a 60 s
# mission, is below bounds.max_message_bytes, 1 MiB).
#
# Raised for lockstep (docs/parameters.md): wait_timeout 20 s and control_timeout 40 s (defaults 2 s and
# 5 s). A lockstep step waits for every UAV; with this many agent processes on 2 cores a step takes
# longer than the default 2 s wait (16uav-1km: 2.4 s median, measured), and an agent that stops
# waiting fuses and plans with less than the in-process runner, which costs lockstep its determinism.
# Realtime mode is unaffected (agents wait at most 0.6 T there); a crashed agent costs one control_timeout.
# world_silence_timeout stays 10 s: the world's heartbeat (every second) marks a long step as no silence.
/**:
  ros__parameters:
    wait_timeout: 20.0
    control_timeout: 40.0
    fleet: [1, 2, 3, 4, 5, 6, 7, 8]
    estimator:
      region: [0.0, 0.0, 600.0, 600.0]
    scenario:
      obstacle_count: 28
      target_count: 40
      uav_count: 8
      uav_start_region: [0.0, 0.0, 600.0, 600.0]
