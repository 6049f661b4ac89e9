# The world's ground truth at step `step`, for monitors and tests. Agents never
# subscribe to this topic.
std_msgs/Header header
uint64 step
float64[4] region                     # the search region X_T: min x, min y, max x, max y (m)
Obstacle[] obstacles
TargetTruth[] targets
UavState[] uavs
