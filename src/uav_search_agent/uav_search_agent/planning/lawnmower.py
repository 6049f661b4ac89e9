"""Baseline planner: a boustrophedon (lawnmower) survey that certifies the region.

Each UAV flies its share of the lanes (lanes.py: they see every point from
all 8 cones) in the order of the shortest total Dubins length, each lane
entered ``tracking.lead_in`` metres early so that the pure-pursuit tracker
(tracker.py) has settled; when its share is flown, it flies it again.
"""
from uav_search_agent.planning import lanes
from uav_search_agent.planning.planner import Planner
from uav_search_agent.planning.tracker import PathFollower, TrackingParams, ahead, route


class LawnmowerPlanner(Planner):
    def __init__(self, region, index, count, dynamics, geometry, seeker, tracking=TrackingParams()):
        self.region, self.index, self.count = region, index, count
        self.dynamics, self.geometry, self.seeker = dynamics, geometry, seeker
        self.tracking = tracking.validate()
        self.lanes = self.geom = self.follower = None

    def _new_route(self, state):
        """Lanes at the UAV's altitude (on first use), then the route of its block."""
        t = self.tracking
        if self.lanes is None:
            all_lanes, self.geom = lanes.lanes(self.region, self.geometry, self.seeker, self.dynamics, state.z,
                                               t.margin)
            self.lanes = lanes.share(all_lanes, self.index, self.count)
        legs = [lanes.lane_ends(self.region, lane, self.geom, t.lead_in) for lane in self.lanes]
        jobs = [lanes.Job(leg.approach, ahead(leg.end, leg.approach[2], t.lookahead)) for leg in legs]
        pose = (state.x, state.y, state.heading)
        order = lanes.best_order(pose, jobs, t.turn_radius)
        path = route(pose, [(legs[j].approach, legs[j].end) for j in order], t)
        self.follower = PathFollower(path.points, self.dynamics, t)

    def plan(self, state, unexplored=None, neighbour_plans=(), horizon=2):
        """Inputs for the next ``horizon`` steps (the first is applied); when the
        block is flown, it is flown again from where the UAV is."""
        if self.follower is None or self.follower.finished:
            self._new_route(state)
        return self.follower.inputs(state, horizon)
