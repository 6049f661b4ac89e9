"""Flying a route: Dubins approaches to straight legs, tracked by pure pursuit,
turned into the inputs u of eq. (28). One set of tracking parameters serves
the lawnmower and the cover planner (``tracking.*``).

A pose is (x, y, heading). A leg is (approach pose, end (x, y)): the UAV
reaches the approach pose by the shortest Dubins path (dubins.py), then flies
straight to the end and ``lookahead`` metres on (the tracker aims that far
ahead, so the UAV is still on the leg at its end).
"""
from dataclasses import dataclass
import math
from typing import NamedTuple

import numpy as np

from uav_search_agent.model.dynamics import rollout
from uav_search_agent.parameters import in_range
from uav_search_agent.planning.dubins import TWO_PI, line_points, path_points


@dataclass(frozen=True)
class TrackingParams:
    margin: float = 2.0               # m, taken off the lanes' swath and added to their ends
    turn_radius: float = 60.0         # m, Dubins radius (>= V / yaw_rate_bound = 55 m)
    lead_in: float = 30.0             # m of straight flight before a lane or pass starts
    lookahead: float = 40.0           # m, pure pursuit
    rate_gain: float = 2.0            # 1/s, input per rad/s of yaw-rate error

    def validate(self):
        return in_range(self, "tracking.")


def ahead(point, heading, distance):
    """The pose ``distance`` metres from ``point`` (x, y) along ``heading`` (behind if negative)."""
    return (point[0] + distance * math.cos(heading), point[1] + distance * math.sin(heading), heading)


class Route(NamedTuple):
    points: np.ndarray      # (n, 2), about 1 m apart
    starts: list            # per leg, the index of its approach pose in ``points``


def route(pose, legs, tracking, spacing=1.0):
    """The polyline from ``pose`` along ``legs`` [(approach pose, end (x, y))]."""
    pieces, p, starts, count = [np.array([pose[:2]])], pose, [], 1
    for approach, end in legs:
        _, turn = path_points(p, approach, tracking.turn_radius, spacing)
        p = ahead(end, approach[2], tracking.lookahead)
        straight = line_points(approach[:2], p[:2], spacing)
        pieces += [turn[1:], straight[1:]]
        starts.append(count + len(turn) - 2)
        count += len(turn) - 1 + len(straight) - 1
    return Route(np.vstack(pieces), starts)


class PathFollower:
    """Pure pursuit along a polyline: aim at the point ``lookahead`` metres
    further along the path than the nearest one; desired yaw rate
    2 V sin(angle to aim) / lookahead, yaw-rate loop u = gain (r_des - r)."""

    def __init__(self, points, dynamics, tracking, spacing=1.0):
        self.points, self.dynamics = points, dynamics
        self.lookahead, self.rate_gain, self.spacing = tracking.lookahead, tracking.rate_gain, spacing
        self.index = 0

    @property
    def remaining(self):
        """Metres of path left beyond the nearest point."""
        return (len(self.points) - 1 - self.index) * self.spacing

    @property
    def finished(self):
        """Is no more than the look-ahead left (the aim point is the path's end)?"""
        return self.remaining <= self.lookahead

    def _nearest(self, x, y, start):
        window = self.points[start:start + int(200 / self.spacing)]
        return start + int(np.argmin(np.sum((window - (x, y)) ** 2, axis=1)))

    def _input(self, state, index):
        dyn = self.dynamics
        aim = self.points[min(len(self.points) - 1, index + int(round(self.lookahead / self.spacing)))]
        ang = math.remainder(math.atan2(aim[1] - state.y, aim[0] - state.x) - state.heading, TWO_PI)
        dist = max(self.lookahead, math.hypot(aim[0] - state.x, aim[1] - state.y))
        r_des = max(-dyn.yaw_rate_bound, min(dyn.yaw_rate_bound, 2 * dyn.speed * math.sin(ang) / dist))
        return max(-dyn.input_bound, min(dyn.input_bound, self.rate_gain * (r_des - state.yaw_rate)))

    def advance(self, state, index):
        """(u, next state, index of the point nearest to ``state``), searching from ``index``."""
        idx = self._nearest(state.x, state.y, index)
        u = self._input(state, idx)
        return u, rollout(state, (u,), self.dynamics)[0], idx

    def inputs(self, state, horizon):
        """u_{k..k+h-1}; advances the follower's progress to the state's nearest point."""
        out, s, idx = [], state, self.index
        for n in range(horizon):
            u, s, idx = self.advance(s, idx)
            if n == 0:
                self.index = idx
            out.append(u)
        return tuple(out)
