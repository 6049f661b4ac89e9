"""Dubins paths (shortest paths of bounded curvature between two poses) and a
pure-pursuit follower that turns a path into the inputs u of eq. (28).

A pose is (x, y, heading). A path is three segments, each L (left turn), S
(straight) or R (right turn) of radius ``radius``: the six Dubins words
LSL, RSR, LSR, RSL, RLR, LRL. Every candidate is integrated and kept only if
it ends on the goal pose, so the word formulas are checked, not trusted.
"""
import math

import numpy as np

from uav_search_agent.model.dynamics import rollout

TWO_PI = 2.0 * math.pi


def _mod(a):
    return a % TWO_PI


def _words(alpha, beta, d):
    """(word, t, p, q) in radius units for normalised start angle alpha, goal angle beta, distance d."""
    sa, ca, sb, cb = math.sin(alpha), math.cos(alpha), math.sin(beta), math.cos(beta)
    cab = math.cos(alpha - beta)
    out = []
    p2 = 2 + d * d - 2 * cab + 2 * d * (sa - sb)
    if p2 >= 0:
        tmp = math.atan2(cb - ca, d + sa - sb)
        out.append(("LSL", _mod(-alpha + tmp), math.sqrt(p2), _mod(beta - tmp)))
    p2 = 2 + d * d - 2 * cab + 2 * d * (sb - sa)
    if p2 >= 0:
        tmp = math.atan2(ca - cb, d - sa + sb)
        out.append(("RSR", _mod(alpha - tmp), math.sqrt(p2), _mod(-beta + tmp)))
    p2 = -2 + d * d + 2 * cab + 2 * d * (sa + sb)
    if p2 >= 0:
        p = math.sqrt(p2)
        tmp = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        out.append(("LSR", _mod(-alpha + tmp), p, _mod(-beta + tmp)))
    p2 = -2 + d * d + 2 * cab - 2 * d * (sa + sb)
    if p2 >= 0:
        p = math.sqrt(p2)
        tmp = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        out.append(("RSL", _mod(alpha - tmp), p, _mod(beta - tmp)))
    c = (6 - d * d + 2 * cab + 2 * d * (sa - sb)) / 8
    if abs(c) <= 1:
        p = _mod(TWO_PI - math.acos(c))
        t = _mod(alpha - math.atan2(ca - cb, d - sa + sb) + p / 2)
        out.append(("RLR", t, p, _mod(alpha - beta - t + p)))
    c = (6 - d * d + 2 * cab + 2 * d * (sb - sa)) / 8
    if abs(c) <= 1:
        p = _mod(TWO_PI - math.acos(c))
        t = _mod(-alpha - math.atan2(ca - cb, d + sa - sb) + p / 2)
        out.append(("LRL", t, p, _mod(beta - alpha - t + p)))
    return out


def _advance(pose, kind, length, radius):
    x, y, h = pose
    if kind == "S":
        return x + length * math.cos(h), y + length * math.sin(h), h
    sign = 1.0 if kind == "L" else -1.0
    dh = sign * length / radius
    cx, cy = x - sign * radius * math.sin(h), y + sign * radius * math.cos(h)
    h2 = h + dh
    return cx + sign * radius * math.sin(h2), cy - sign * radius * math.cos(h2), h2


def shortest(start, goal, radius):
    """(length, [(kind, length), ...]) of the shortest Dubins path start -> goal."""
    dx, dy = goal[0] - start[0], goal[1] - start[1]
    d = math.hypot(dx, dy) / radius
    th = math.atan2(dy, dx) if d > 0 else 0.0
    best = None
    for word, t, p, q in _words(_mod(start[2] - th), _mod(goal[2] - th), d):
        segs = [(k, v * radius) for k, v in zip(word, (t, p, q))]
        end = start
        for kind, length in segs:
            end = _advance(end, kind, length, radius)
        err = math.hypot(end[0] - goal[0], end[1] - goal[1])
        herr = abs(math.remainder(end[2] - goal[2], TWO_PI))
        if err > 1e-6 * max(1.0, radius) or herr > 1e-6:
            continue
        total = sum(v for _, v in segs)
        if best is None or total < best[0]:
            best = (total, segs)
    if best is None:            # cannot happen for a valid radius; keep a clear error
        raise ValueError(f"no Dubins path from {start} to {goal}")
    return best


def sample(start, segments, radius, spacing):
    """Points (n, 2) every ``spacing`` metres (or less) along the path, the last at its end."""
    pts, pose = [start[:2]], start
    for kind, length in segments:
        n = max(1, int(math.ceil(length / spacing)))
        pts.extend(_advance(pose, kind, length * k / n, radius)[:2] for k in range(1, n + 1))
        pose = _advance(pose, kind, length, radius)
    return np.array(pts, dtype=float)


def path_points(start, goal, radius, spacing=1.0):
    """(length, points) of the shortest Dubins path sampled about every ``spacing`` m."""
    length, segs = shortest(start, goal, radius)
    return length, sample(start, segs, radius, spacing)


def line_points(start_xy, end_xy, spacing=1.0):
    n = max(1, int(math.ceil(math.dist(start_xy, end_xy) / spacing)))
    return np.linspace(start_xy, end_xy, n + 1)


class PathFollower:
    """Pure pursuit along a polyline: aim at the point ``lookahead`` metres
    further along the path than the nearest one; desired yaw rate
    2 V sin(angle to aim) / lookahead, yaw-rate loop u = gain (r_des - r)."""

    def __init__(self, points, dynamics, lookahead=40.0, rate_gain=2.0, spacing=1.0):
        self.points, self.dynamics = points, dynamics
        self.lookahead, self.rate_gain, self.spacing = lookahead, rate_gain, spacing
        self.index = 0

    @property
    def remaining(self):
        """Metres of path left beyond the nearest point."""
        return (len(self.points) - 1 - self.index) * self.spacing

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
