# Preset `paper`: the paper's scenario (Sec. VI), i.e. the defaults of config/mission.yaml, written out.
# Load it after mission.yaml:  --params-file mission.yaml --params-file presets/paper.yaml
#
#   region           300 m x 300 m = 90,000 m^2
#   obstacles        7   (7 per 90,000 m^2: the paper's density, kept by every preset)
#   targets          10  (10 per 90,000 m^2)
#   UAVs             4   (1 per 22,500 m^2), starting anywhere in the region
# Kept by every preset: altitude 100 m, the 8 cones, comm range 200 m, noise +-5 m, T = 0.5 s,
# speed 16.6 m/s, obstacle sizes (40-60 m, 80-90 m high, 20 m apart), targets within 15 m of a box,
# the 50 m tiles and every planner parameter.
/**:
  ros__parameters:
    fleet: [1, 2, 3, 4]
    estimator:
      region: [0.0, 0.0, 300.0, 300.0]
    scenario:
      obstacle_count: 7
      target_count: 10
      uav_count: 4
      uav_start_region: [0.0, 0.0, 300.0, 300.0]
