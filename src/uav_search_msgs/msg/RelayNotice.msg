# What the world's relay tells UAV i in lockstep, on /uav<i>/relay_notice (docs/messages.md): of
# step k, the estimates and plans of these senders will not reach it this step (the simulated
# links lost or delayed every copy), so its step stops waiting for them. Cumulative over the
# step: each notice lists every such sender so far. Never sent in realtime: a real radio does
# not know what it lost.
std_msgs/Header header
uint32 uav_id                 # the receiver, i
uint64 step                   # k
uint32[] estimate_senders     # ascending, at most bounds.max_uavs
uint32[] plan_senders         # ascending, at most bounds.max_uavs
uint8[] signature     # Ed25519, by the world (id 0), over this message serialized with signature empty (docs/security.md); LAST field
