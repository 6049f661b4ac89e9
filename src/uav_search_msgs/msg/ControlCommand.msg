# The input u_{i,k} a UAV applies from step `step` to `step + 1` (paper eq. 28
# as docs/model.md reads it: the yaw-rate derivative held over the period), rad/s^2.
std_msgs/Header header
uint32 uav_id
uint64 step
float64 input
uint8[] signature     # Ed25519, by the sender, over this message serialized with signature empty (docs/security.md); LAST field
