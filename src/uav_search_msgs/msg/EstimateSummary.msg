# What UAV `uav_id` knows after fusing at step `step`, for a person reading
# `ros2 topic echo /uav<i>/estimate_summary`: one line per cone and per target.
# The exact sets travel in SharedEstimate; this message is derived from them.
std_msgs/Header header
uint32 uav_id
uint64 step
float64 unexplored_area      # m^2, phi(Xbar_i): the union (12) over the cones
uint32 targets_listed        # size of the target list L_i
# Xbar_{i,l}, l = 1..L: "cone <l>: <area> m^2, <vertices> vertices, bounds [min_x, min_y, max_x, max_y] m"
string[] unexplored_sets
# X_{i,j} of every listed target j: "target <j>: <area> m^2, bounds [min_x, min_y, max_x, max_y] m"
string[] target_sets
