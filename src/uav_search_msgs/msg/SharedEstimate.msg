# The estimate UAV `sender_id` shares with its neighbours at step `step`
# (paper eq. 19-20). ATOMIC: the target list and the L unexplored sets travel
# together, because fusing unexplored sets without the list that goes with
# them could drop a target from both (docs/messages.md).
std_msgs/Header header
uint32 sender_id
uint64 step
TargetEstimate[] targets          # L_i with each X_{i,j}; receivers reject more than bounds.max_targets
PolygonSet[] unexplored_sets      # Xbar_{i,l}, l = 1..L, in cone order; exactly L (a delta: only the pieces sent, below)
# Delta estimates (docs/model.md): full, or only the pieces changed since base_step.
bool full                         # true: unexplored_sets are the whole Xbar_{i,l}; false: a delta
uint64 base_step                  # a delta: every piece not in `pieces` is unchanged since this step (< step); full: = step
uint32[] pieces                   # a delta: l * tile_count + t of each piece sent (cone l, tile t), strictly increasing;
                                  # a listed piece with no member of unexplored_sets[l] in tile t is empty. Full: none
uint8[] state_digest              # 16 bytes: blake2b of the whole Xbar_i after this step (estimate_delta.PieceDigests)
uint8[] signature     # Ed25519, by the sender, over this message serialized with signature empty (docs/security.md); LAST field
