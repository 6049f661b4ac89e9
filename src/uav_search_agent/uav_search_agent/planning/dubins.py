"""Dubins paths: shortest paths of bounded curvature between two poses (the
pure-pursuit follower that flies them is in tracker.py).

A pose is (x, y, heading). A path is three segments, each L (left turn), S
(straight) or R (right turn) of radius ``radius``: the six Dubins words
LSL, RSR, LSR, RSL, RLR, LRL. Every candidate is integrated and kept only if
it ends on the goal pose, so the word formulas are checked, not trusted.
"""
import math
from typing import NamedTuple

import numpy as np

TWO_PI = 2.0 * math.pi


class DubinsPath(NamedTuple):
    length: float
    segments: list          # [(kind L, S or R, length)]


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
    """The shortest DubinsPath start -> goal."""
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
        if best is None or total < best.length:
            best = DubinsPath(total, segs)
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
