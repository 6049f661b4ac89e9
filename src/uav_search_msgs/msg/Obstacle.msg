# An axis-aligned box obstacle standing on the ground, frame "map", m.
# [min_x, min_y, max_x, max_y]
float64[4] footprint
float64 height
