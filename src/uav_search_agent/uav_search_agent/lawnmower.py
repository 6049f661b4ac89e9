"""Baseline planner: a boustrophedon (lawnmower) sweep split among the UAVs.

UAV n of N sweeps strip n of the region with lanes ``lane_spacing`` apart,
then sweeps it again with lanes turned by 90 degrees, and so on, so that the
region is seen while flying north, south, east and west. Same seeker and
dynamics as the SM-MPC; a heading controller turns waypoints into inputs.
"""
from dataclasses import dataclass
import math

import numpy as np

from .dynamics import rollout


@dataclass(frozen=True)
class LawnmowerParams:
    lane_spacing: float = 60.0        # m
    capture_radius: float = 25.0      # m, waypoint reached
    heading_gain: float = 1.0         # 1/s, desired yaw rate per rad of heading error
    rate_gain: float = 2.0            # 1/s, input per rad/s of yaw-rate error

    def validate(self):
        for name in ("lane_spacing", "capture_radius", "heading_gain", "rate_gain"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"lawnmower.{name} must be a finite number > 0, got {v!r}")
        return self


def sweep_waypoints(region, index, count, spacing, vertical):
    """Waypoints of the sweep of strip ``index`` of ``count``."""
    x0, y0, x1, y1 = region
    if not vertical:
        x0, y0, x1, y1 = y0, x0, y1, x1
    w = (x1 - x0) / count
    sx0, sx1 = x0 + index * w, x0 + (index + 1) * w
    lanes = np.arange(sx0 + spacing / 2, sx1, spacing) if sx1 - sx0 > spacing else [0.5 * (sx0 + sx1)]
    pts = []
    for k, lx in enumerate(lanes):
        ends = [(lx, y0), (lx, y1)] if k % 2 == 0 else [(lx, y1), (lx, y0)]
        pts.extend(ends)
    return pts if vertical else [(py, px) for px, py in pts]


class LawnmowerPlanner:
    def __init__(self, region, index, count, dynamics, params=LawnmowerParams()):
        self.region, self.index, self.count = region, index, count
        self.dynamics, self.params = dynamics, params
        self.vertical = True
        self.waypoints = sweep_waypoints(region, index, count, params.lane_spacing, True)
        self.next = 0

    def plan(self, state, unexplored=None, neighbour_plans=(), horizon=2):
        """Inputs for the next ``horizon`` steps (the first is applied)."""
        wx, wy = self.waypoints[self.next]
        if math.hypot(wx - state.x, wy - state.y) < self.params.capture_radius:
            self.next += 1
            if self.next == len(self.waypoints):
                self.vertical = not self.vertical
                self.waypoints = sweep_waypoints(self.region, self.index, self.count,
                                                 self.params.lane_spacing, self.vertical)
                self.next = 0
            wx, wy = self.waypoints[self.next]
        inputs, s = [], state
        for _ in range(horizon):
            err = math.atan2(math.sin(math.atan2(wy - s.y, wx - s.x) - s.heading),
                             math.cos(math.atan2(wy - s.y, wx - s.x) - s.heading))
            r_des = max(-self.dynamics.yaw_rate_bound, min(self.dynamics.yaw_rate_bound, self.params.heading_gain * err))
            u = max(-self.dynamics.input_bound, min(self.dynamics.input_bound, self.params.rate_gain * (r_des - s.yaw_rate)))
            inputs.append(u)
            s = rollout(s, (u,), self.dynamics)[0]
        return tuple(inputs)
