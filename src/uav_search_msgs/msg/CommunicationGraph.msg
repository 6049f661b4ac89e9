# The communication graph G_k (paper eq. 6): undirected edges between UAV ids.
# Edge n joins edge_a[n] and edge_b[n], with edge_a[n] < edge_b[n].
std_msgs/Header header
uint64 step
uint32[] uav_ids
uint32[] edge_a
uint32[] edge_b
float64[] distance        # m, per edge
