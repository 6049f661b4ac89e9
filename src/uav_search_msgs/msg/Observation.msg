# What the world sends one UAV at step k, on that UAV's topic only: its state,
# its seeker footprint F_i (paper eq. 2, on the ground), its detections D_{i,k},
# and its neighbours N_{i,k} (eq. 6): the link layer's table of the UAVs in
# range, whose estimates and plans the relay will deliver for this step.
std_msgs/Header header
uint32 uav_id
uint64 step
UavState state
PolygonSet footprint
Detection[] detections
uint32[] neighbours
uint8[] signature     # Ed25519, by the sender, over this message serialized with signature empty (docs/security.md); LAST field
