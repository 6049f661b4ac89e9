# A set of ground locations: a shapely Polygon or MultiPolygon in the ground
# plane of frame "map" (x east, y north, metres).
#
# The summary comes first, so that `ros2 topic echo` shows it before the bytes.
# wkb is the exact set, ISO WKB (little endian, 2-D). An empty wkb is the empty
# set. The other fields summarise it for a person reading `ros2 topic echo`;
# a receiver recomputes them from wkb and rejects the message if they differ.
# Receivers reject payloads larger than 1 MiB or with more than 20000 vertices.
# m^2
float64 area
# exterior and interior ring vertices, closing points excluded
uint32 vertex_count
# [min_x, min_y, max_x, max_y] in m; all 0 for the empty set
float64[4] bounds
uint8[] wkb
