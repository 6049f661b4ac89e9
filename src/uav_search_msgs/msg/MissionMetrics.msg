# Fig. 5 metrics at step `step`, means over UAVs, areas in m^2.
std_msgs/Header header
uint64 step
float64 time                          # s, step * T
float64 unexplored_area               # phi(Xbar_k), Xbar_i the union (12)
float64[] unexplored_area_per_cone    # phi(Xbar_{l,k}), l = 1..L
float64 unexplored_area_low_cones     # mean over cones 1..4 of phi(Xbar_{l,k})
float64 unexplored_area_high_cones    # mean over cones 5..8
float64 target_set_area               # phi(X_k), union of the target sets
float64 uncertainty                   # Phi_k, eq. (13)-(14)
uint32 targets_detected               # distinct targets in the list of at least one UAV
uint32 invariant_violations           # DESIGN.md invariant, checked on ground truth
float64 unexplored_area_max           # max over UAVs of phi(Xbar_i): the certificate's figure
bool certified                        # every UAV's phi(Xbar_i) <= 0.1% of the region (truth.CERTIFY_FRACTION)
