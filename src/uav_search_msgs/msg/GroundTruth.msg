# The world's ground truth at step `step`, for monitors and tests. Agents never
# subscribe to this topic.
std_msgs/Header header
uint64 step
Obstacle[] obstacles
TargetTruth[] targets
UavState[] uavs
