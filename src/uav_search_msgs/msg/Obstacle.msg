# An axis-aligned box obstacle standing on the ground, frame "map", m.
float64[4] footprint      # [min_x, min_y, max_x, max_y]
float64 height
