# A true target, for monitors only. detectable_cones[l] is true when cone l
# satisfies assumption (10) at this target.
uint32 target_id
geometry_msgs/Point position
bool[] detectable_cones
