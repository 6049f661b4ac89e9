"""What a UAV knows, in readable figures (ROS-free): its estimate summary and RViz markers."""
import shapely


class ReadableEstimate:
    """phi(Xbar_i) of eq. (12), with a union cache kept from step to step, and each Xbar_l as one geometry."""

    def __init__(self, estimator):
        self.estimator, self.union_cache = estimator, {}

    def unexplored_area(self):
        return self.estimator.unexplored.union_area(self.union_cache)

    def unexplored_sets(self):
        sets = self.estimator.unexplored
        return [shapely.union_all(sets.pieces[l]) for l in range(len(sets))]
