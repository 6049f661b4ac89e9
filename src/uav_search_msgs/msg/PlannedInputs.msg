# The input sequence u_{i,k:k+h-1} a UAV chose at step k (paper Sec. V), with
# the state it starts from, broadcast so that neighbours predict its footprints
# (eq. 24). inputs has h entries, rad/s^2; receivers reject more than bounds.max_inputs.
std_msgs/Header header
uint32 uav_id
uint64 step
UavState start_state
float64[] inputs
uint32[] claims       # task ids (lanes) the sender holds (planning/tasks.py), at most bounds.max_tasks
uint32[] seen_uavs    # news: UAVs of which the sender knows a plan (heard or relayed), at most bounds.max_uavs
uint32[] seen_steps   # the latest step of such a plan, per seen_uavs entry (none after this plan's step; uint32: an
                      # 8-byte type here would pad the end and move the signature off the last bytes)
uint8[] signature     # Ed25519, by the sender, over this message serialized with signature empty (docs/security.md); LAST field
