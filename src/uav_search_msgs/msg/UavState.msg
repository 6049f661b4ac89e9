# State of one UAV at step `step` (paper eq. 28), frame "map".
# (Field comments stand above their fields: `ros2 interface show` of a message that nests this one
# prints trailing comments badly.)
std_msgs/Header header
uint32 uav_id
uint64 step
# metres
geometry_msgs/Point position
# rad (0 in the paper's scenario)
float64 flight_path_angle
# rad, psi, counter-clockwise from +x
float64 heading
# rad/s, r
float64 yaw_rate
# rad/s^2, the state the input drives
float64 yaw_rate_derivative
