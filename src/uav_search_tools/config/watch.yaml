# Parameters of the uav_search_tools `watch` node (live monitor), every default written down.
# Names and meanings: docs/parameters.md.
watch:
  ros__parameters:
    fleet: [1, 2, 3, 4]
    rate: 2.0
    check_invariant: true
    tile_size: 50.0
    clear: true
