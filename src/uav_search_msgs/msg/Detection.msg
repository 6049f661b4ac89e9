# One detected target (paper eq. 4-5): its identifier and the measurement box
# [y] = y - [w] that contains its ground position, frame "map", m.
uint32 target_id
# y = (x1, x2) + w
float64[2] measurement
# [min_x, min_y, max_x, max_y] of y - [w]
float64[4] box
