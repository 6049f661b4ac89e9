# The world's mission, latched (transient local, depth 1) on /world/mission:
# late subscribers get the latest. Agents check the UAV model against their own
# at start-up, and exit once the state is FINISHED. Republished every second while
# RUNNING (a newer ``beat``): the world's heartbeat, which an agent's world_silence_timeout measures.
uint8 RUNNING = 1
uint8 FINISHED = 2
std_msgs/Header header
uint8 state
string status                 # running; once FINISHED: completed, interrupted or aborted
string mission_id             # the keystore's mission id: every signature of this mission covers it
string mode                   # lockstep or realtime
float64 period                # T, s
uint64 step                   # the current (RUNNING) or last (FINISHED) step
uint64 steps                  # the mission's length in steps
uint32[] uav_ids
float64[4] region             # X_T: [min_x, min_y, max_x, max_y], metres
string uav_model              # JSON {dotted name: value} of the seeker, dynamics and estimator parameters
uint64 beat                   # the world's heartbeat: +1 each time it republishes this (every second while RUNNING)
uint8[] signature     # Ed25519, by the sender, over this message serialized with signature empty (docs/security.md); LAST field
