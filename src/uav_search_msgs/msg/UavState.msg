# State of one UAV at step `step` (paper eq. 28), frame "map".
std_msgs/Header header
uint32 uav_id
uint64 step
geometry_msgs/Point position     # metres
float64 flight_path_angle        # rad (0 in the paper's scenario)
float64 heading                  # rad, psi, counter-clockwise from +x
float64 yaw_rate                 # rad/s, r
float64 yaw_rate_derivative      # rad/s^2, the state the input drives
