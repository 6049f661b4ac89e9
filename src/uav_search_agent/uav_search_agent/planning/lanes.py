"""The lanes of the survey: straight passes at the cardinal headings that, flown
together, see every point of the region from each of the 8 cones (the
lawnmower flies them; the cover planner starts with them).

Geometry (docs/model.md, "Lawnmower"), derived from the seeker and the cones,
not tuned: a UAV flying straight at heading psi sees ground point (d ahead,
e to the side) through cone l iff it lies in F_l, and it samples every
V T metres. The cones whose F_l meet the axis ahead are the lane's "forward"
cones (for heading east: cone 3, low, and cone 7, high). Along a lane a point
at lateral offset e is seen through forward cone l iff the length of
F_l cap {lateral = e} is at least V T. Hence, with the tracking margin m:
  - half swath w = min_l (largest e with that length >= V T) - m;
  - lanes every s <= 2 w, ceil(width / 2w) of them per axis;
  - entry: the lane starts max_{l,|e|<=s/2} d_min,l(e) + m before the border
    (the border's first sample must not be past F_l yet);
  - exit: it ends max(0, min_l d_max,l - V T - m) before the far border
    (some sample sees the far border at distance <= d_max,l).
Every point is then seen from each of the 8 cones: lanes flown east, north,
west and south, 2 cones each. A region X_T that is not its box (model/area.py:
concave, with holes): a lane's borders are the extent of X_T within its strip
(offset +- s/2), and a lane whose strip misses X_T is dropped; the argument
above holds with those borders, so X_T is covered exactly (a lane flies on
over a hole). The lanes (4 headings x lanes) are split into
contiguous blocks, one per UAV (``share``; the cover planner's ``balanced_share``
gives every UAV a fair fraction for any fleet size), each flown in the order of the
shortest total Dubins length (``best_order``).
"""
from dataclasses import dataclass
import itertools
import math
from typing import NamedTuple

from shapely.geometry import LineString, box

from uav_search_agent.model.dynamics import UavState
from uav_search_agent.planning.dubins import shortest

NAMES = ("E", "N", "W", "S")                                # the cardinal headings, in this order on ties
HEADINGS = (0.0, math.pi / 2, math.pi, -math.pi / 2)      # their angles, rad


class Lane(NamedTuple):
    heading: str            # one of NAMES
    offset: float           # lateral coordinate: y for E/W lanes, x for N/S lanes


class Interval(NamedTuple):
    near: float             # d_min, m ahead
    far: float              # d_max


class Job(NamedTuple):
    approach: tuple         # pose (x, y, heading) where it starts
    exit: tuple             # pose where it ends


class LaneEnds(NamedTuple):
    approach: tuple         # pose (x, y, heading) ``lead_in`` metres before the start
    start: tuple            # (x, y)
    end: tuple              # (x, y)


@dataclass(frozen=True)
class LaneGeometry:
    half_swath: float      # w, m
    entry: float           # m before the near border where a lane starts
    exit: float            # m before the far border where it may end
    forward_cones: tuple   # cone indices seen along the lane's axis, for heading east
    half_spacing: float = 0.0  # s / 2, m: half the strip a lane is flown for (its lateral reach)


def forward_interval(part, e):
    """The Interval [d_min, d_max] of F_l cap {lateral = e} for a UAV at the origin heading east, or None."""
    cut = part.intersection(LineString([(-1e4, e), (1e4, e)]))
    if cut.is_empty or cut.length <= 0:
        return None
    x0, _, x1, _ = cut.bounds
    return Interval(x0, x1)


def _half_width(part, min_len, top):
    """Largest e in [0, top] with |F_l cap {lateral = +-e}| >= min_len (the length is concave in e)."""
    def ok(e):
        return all((iv := forward_interval(part, s)) is not None and iv.far - iv.near >= min_len for s in (e, -e))
    if not ok(0.0):
        return 0.0
    lo, hi = 0.0, top
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def cone_parts_heading_east(geometry, seeker, altitude):
    """F_{i,l} of a UAV at the origin, heading east, at ``altitude``."""
    _, parts = geometry.cone_footprints(UavState(0.0, 0.0, altitude, heading=0.0), seeker)
    return parts


def swath(geometry, seeker, dynamics, altitude, margin):
    """(half swath w, forward cones, F_{i,l} heading east, V T), from exact polygons."""
    parts = cone_parts_heading_east(geometry, seeker, altitude)
    step = dynamics.speed * dynamics.period
    forward = tuple(l for l, p in enumerate(parts)
                    if (iv := forward_interval(p, 0.0)) is not None and iv.far > max(iv.near, 0.0))
    top = max(p.bounds[3] for p in parts if not p.is_empty)
    w = min(_half_width(parts[l], step, top) for l in forward) - margin
    if w <= 0:
        raise ValueError("lanes: the footprint's forward cones leave no swath (tracking.margin too large?)")
    return w, forward, parts, step


def lanes(region, geometry, seeker, dynamics, altitude, margin, area=None):
    """(lane list, LaneGeometry): the east-west lanes first (each flown west then
    east), then the north-south ones; with ``area`` (X_T, a shapely polygon in
    ``region``), only those whose strip meets it."""
    w, forward, parts, step = swath(geometry, seeker, dynamics, altitude, margin)
    x0, y0, x1, y1 = region
    out, spacing = [], {}
    for axis, (a0, a1), dirs in (("y", (y0, y1), ("W", "E")), ("x", (x0, x1), ("S", "N"))):
        n = max(1, math.ceil((a1 - a0) / (2 * w)))
        spacing[axis] = (a1 - a0) / n
        for k in range(n):
            out.extend(Lane(d, a0 + (k + 0.5) * spacing[axis]) for d in dirs)
    half = max(spacing.values()) / 2
    d_min = max(forward_interval(parts[l], e).near for l in forward for e in (-half, 0.0, half))
    d_max = min(forward_interval(parts[l], e).far for l in forward for e in (-half, 0.0, half))
    geom = LaneGeometry(w, d_min + margin, max(0.0, d_max - step - margin), forward, half)
    if area is not None:
        out = [lane for lane in out if strip_extent(area, lane, half) is not None]
    return out, geom


def strip_extent(area, lane, half):
    """(low, high) along ``lane``'s axis of ``area`` within its strip (offset +- half), or None."""
    d, c = lane
    x0, y0, x1, y1 = area.bounds
    if d in ("E", "W"):
        strip = box(x0 - 1.0, c - half, x1 + 1.0, c + half)
    else:
        strip = box(c - half, y0 - 1.0, c + half, y1 + 1.0)
    cut = area.intersection(strip)
    if cut.is_empty or cut.area <= 0.0:
        return None
    a0, b0, a1, b1 = cut.bounds
    return (a0, a1) if d in ("E", "W") else (b0, b1)


def lane_ends(region, lane, geom, lead_in, area=None):
    """Where ``lane`` starts and ends, and its approach pose ``lead_in`` metres before the
    start: at the borders of ``region``, or of ``area`` (X_T) within its strip if given."""
    x0, y0, x1, y1 = region
    d, c = lane
    if area is not None:
        lo, hi = strip_extent(area, lane, geom.half_spacing)
        x0, x1, y0, y1 = (lo, hi, y0, y1) if d in ("E", "W") else (x0, x1, lo, hi)
    h = HEADINGS[NAMES.index(d)]
    if d in ("E", "W"):
        near, far = (x0, x1) if d == "E" else (x1, x0)
        sgn = 1.0 if d == "E" else -1.0
        start, end = (near - sgn * geom.entry, c), (far - sgn * geom.exit, c)
        approach = (start[0] - sgn * lead_in, c, h)
    else:
        near, far = (y0, y1) if d == "N" else (y1, y0)
        sgn = 1.0 if d == "N" else -1.0
        start, end = (c, near - sgn * geom.entry), (c, far - sgn * geom.exit)
        approach = (c, start[1] - sgn * lead_in, h)
    return LaneEnds(approach, start, end)


def share(lanes, index, count):
    """The lanes UAV ``index`` of ``count`` flies
    first. The first half of the fleet takes the east-west lanes, the rest the
    north-south ones; within a group of G, the lanes of one heading are cut into
    G contiguous blocks and UAV g takes block g of the first heading (W or S) and
    block g + ceil(G / 2) of the other, so that its lanes of opposite headings are
    far enough apart for plain U-turns (racetrack)."""
    if count == 1:
        return list(lanes)
    ew = count // 2
    group, g, size = (("W", "E"), index, ew) if index < ew else (("S", "N"), index - ew, count - ew)
    out = []
    for h, shift in zip(group, (0, -(-size // 2))):
        mine = sorted(c for name, c in lanes if name == h)
        b = (g + shift) % size
        out.extend(Lane(h, c) for c in mine[round(b * len(mine) / size):round((b + 1) * len(mine) / size)])
    return out


def balanced_share(lanes, index, count):
    """The lanes UAV ``index`` of ``count`` flies first (the cover planner's split):
    every UAV gets a 1 / count fraction of the lanes, whatever ``count``. The lanes
    are laid end to end, the east-west group (W, E) then the north-south one (S, N),
    each group as long as its lane count; UAV g takes the fraction [g, g + 1) / count.
    Within a group, a fraction [p, q) of it is the lanes of its first heading at
    [p, q) of their sorted offsets and those of the other at [p, q) + 1/2 (mod 1),
    so that its lanes of opposite headings are half the region apart (racetrack).
    For an even fleet over as many east-west as north-south lanes, this is ``share``;
    for an odd one (e.g. 3 UAVs) ``share`` gives one UAV a whole group."""
    groups = [[sorted(c for name, c in lanes if name == h) for h in pair] for pair in (("W", "E"), ("S", "N"))]
    sizes = [len(a) + len(b) for a, b in groups]
    lo, hi, start, out = index / count, (index + 1) / count, 0.0, []
    for pair, (first, other), size in zip((("W", "E"), ("S", "N")), groups, sizes):
        width = size / max(1, sum(sizes))
        p, q = max(0.0, (lo - start) / width if width else 1.0), min(1.0, (hi - start) / width if width else 0.0)
        start += width
        if p >= q:
            continue
        out.extend(Lane(pair[0], c) for c in _cut(first, p, q))
        p, q = p + 0.5, q + 0.5
        pieces = [(p, q)] if q <= 1.0 else ([(p, 1.0), (0.0, q - 1.0)] if p < 1.0 else [(p - 1.0, q - 1.0)])
        out.extend(Lane(pair[1], c) for a, b in pieces for c in _cut(other, a, b))
    return out


def _cut(offsets, p, q):
    """The sorted ``offsets`` at the fraction [p, q) of their list (the same rounding on every boundary)."""
    n = len(offsets)
    return offsets[round(p * n):round(q * n)]


def best_order(pose, jobs, radius):
    """Order of the Jobs ``jobs`` with the shortest total Dubins
    length from ``pose``: exhaustive up to 6 jobs, nearest-next beyond."""
    if len(jobs) <= 6:
        def cost(order):
            total, p = 0.0, pose
            for j in order:
                total += shortest(p, jobs[j].approach, radius).length
                p = jobs[j].exit
            return total
        return list(min(itertools.permutations(range(len(jobs))), key=cost))
    order, left, p = [], list(range(len(jobs))), pose
    while left:
        j = min(left, key=lambda k: shortest(p, jobs[k].approach, radius).length)
        order.append(j)
        left.remove(j)
        p = jobs[j].exit
    return order
