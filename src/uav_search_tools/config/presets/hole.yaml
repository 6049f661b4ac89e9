# Preset `hole`: the paper's 300 m box with a 100 m x 100 m hole in the middle, ground not to be searched.
# Load it after mission.yaml:  --params-file mission.yaml --params-file presets/hole.yaml
#
#   region           X_T = the box minus the hole, in the 300 m x 300 m box estimator.region: 80,000 m^2
#   obstacles        6   (7 per 90,000 m^2, the paper's density: 6.2; centres inside X_T)
#   targets          9   (10 per 90,000 m^2: 8.9; strictly inside X_T)
#   UAVs             4   starting inside X_T
# X_T is estimator.search_area (WKT, local ENU frame, m; docs/model.md "The region X_T"); a hole is an
# interior ring. Kept (mission.yaml): everything else.
/**:
  ros__parameters:
    fleet: [1, 2, 3, 4]
    estimator:
      region: [0.0, 0.0, 300.0, 300.0]
      search_area: "POLYGON ((0 0, 300 0, 300 300, 0 300, 0 0), (100 100, 100 200, 200 200, 200 100, 100 100))"
    scenario:
      obstacle_count: 6
      target_count: 9
      uav_count: 4
      uav_start_region: [0.0, 0.0, 300.0, 300.0]
