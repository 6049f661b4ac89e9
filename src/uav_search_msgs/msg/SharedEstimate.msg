# The estimate UAV `sender_id` shares with its neighbours at step `step`
# (paper eq. 19-20). ATOMIC: the target list and the L unexplored sets travel
# together, because fusing unexplored sets without the list that goes with
# them could drop a target from both (docs/messages.md).
std_msgs/Header header
uint32 sender_id
uint64 step
TargetEstimate[] targets          # L_i with each X_{i,j}; receivers reject more than bounds.max_targets
PolygonSet[] unexplored_sets      # Xbar_{i,l}, l = 1..L, in cone order; exactly L
uint8[] signature     # Ed25519, by the sender, over this message serialized with signature empty (docs/security.md); LAST field
