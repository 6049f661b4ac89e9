# Preset `l-shape`: a concave region, the paper's 300 m box without its north-east quarter.
# Load it after mission.yaml:  --params-file mission.yaml --params-file presets/l-shape.yaml
#
#   region           X_T = the L below, in the 300 m x 300 m box estimator.region: 67,500 m^2
#   obstacles        5   (7 per 90,000 m^2, the paper's density: 5.25; centres inside X_T)
#   targets          8   (10 per 90,000 m^2: 7.5; strictly inside X_T)
#   UAVs             4   starting inside X_T
# X_T is estimator.search_area (WKT, local ENU frame, m; docs/model.md "The region X_T"). The tiling, the
# lanes' frame and the message bounds' region stay the box. Kept (mission.yaml): everything else.
/**:
  ros__parameters:
    fleet: [1, 2, 3, 4]
    estimator:
      region: [0.0, 0.0, 300.0, 300.0]
      search_area: "POLYGON ((0 0, 300 0, 300 150, 150 150, 150 300, 0 300, 0 0))"
    scenario:
      obstacle_count: 5
      target_count: 8
      uav_count: 4
      uav_start_region: [0.0, 0.0, 300.0, 300.0]
