"""Line of sight, D(x) of the paper (Sec. II-B), and assumption (10).

Obstacles are axis-aligned boxes standing on the ground: rows of
``boxes`` (k, 5) = (min_x, min_y, max_x, max_y, height).
"""
import math

import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from uav_search_agent.model.seeker import ConeGeometry


def line_of_sight(origins, targets, boxes):
    """True where the segment origin -> target crosses no box (slab test).

    origins, targets: (n, 3) or (3,), broadcast against each other.
    A segment that only touches a box face counts as blocked.
    """
    o = np.atleast_2d(np.asarray(origins, dtype=float))
    t = np.atleast_2d(np.asarray(targets, dtype=float))
    o, t = np.broadcast_arrays(o, t)
    if len(boxes) == 0:
        return np.ones(len(o), dtype=bool)
    b = np.asarray(boxes, dtype=float)
    lo = np.column_stack([b[:, 0], b[:, 1], np.zeros(len(b))])[None]
    hi = np.column_stack([b[:, 2], b[:, 3], b[:, 4]])[None]
    d = (t - o)[:, None, :]
    o = o[:, None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        t1, t2 = (lo - o) * inv, (hi - o) * inv
    parallel = d == 0
    inside_slab = (o >= lo) & (o <= hi)
    tmin = np.where(parallel, np.where(inside_slab, -np.inf, np.inf), np.minimum(t1, t2))
    tmax = np.where(parallel, np.where(inside_slab, np.inf, -np.inf), np.maximum(t1, t2))
    enter = np.max(tmin, axis=2)
    leave = np.min(tmax, axis=2)
    hit = (enter <= leave) & (leave >= 0.0) & (enter <= 1.0)
    return ~np.any(hit, axis=1)


def shadow(target_xy, box_row, altitude, radius):
    """Viewpoints at ``altitude`` whose segment to the ground point ``target_xy``
    crosses the box: {x + s (q - x) : q in footprint, s >= altitude / height},
    cut at ``radius`` from x. Empty (None) if the box cannot hide x there."""
    x0, y0, x1, y1, h = box_row
    x = np.asarray(target_xy, dtype=float)
    if h <= 0:
        return None
    if x0 <= x[0] <= x1 and y0 <= x[1] <= y1:
        raise ValueError("target inside an obstacle")
    q = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]) - x
    dmin = shapely.distance(Point(x), shapely.box(x0, y0, x1, y1))
    s0 = altitude / min(h, altitude)        # the segment only meets box points below altitude
    if s0 * dmin > radius:
        return None
    s1 = max(s0, radius / max(dmin, 1e-9)) * 1.01 + 1.0
    pts = np.vstack([x + s0 * q, x + s1 * q])
    return shapely.convex_hull(shapely.MultiPoint(pts))


def ground_shadows(position, boxes, region=None):
    """The ground hidden from a viewpoint by the boxes (Fig. 4, darker gray).

    A ground point is hidden iff its segment to ``position`` (x, y, z) crosses a
    box; for a convex box that set is the convex hull of the box's footprint
    and of its top corners projected from ``position`` onto the ground. Boxes
    as tall as the viewpoint or taller hide an unbounded set: the projection is
    then taken far enough to cover ``region``. Returns one (Multi)Polygon.
    """
    p = np.asarray(position, dtype=float)
    far = 1e6 if region is None else 10.0 * max(region[2] - region[0], region[3] - region[1])
    hulls = []
    for x0, y0, x1, y1, h in np.asarray(boxes, dtype=float).reshape(-1, 5):
        foot = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
        d = foot - p[:2]
        if h < p[2]:
            top = p[:2] + d * (p[2] / (p[2] - h))
        else:                        # the rays over the top corners never come down
            top = p[:2] + d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9) * far
        hulls.append(shapely.convex_hull(shapely.MultiPoint(np.vstack([foot, top]))))
    out = shapely.union_all(hulls) if hulls else Polygon()
    return out.intersection(shapely.box(*region)) if region is not None else out


def viewing_disk(center, radius, sides=64):
    """A polygon containing the disk (circumscribed regular polygon)."""
    r = radius / math.cos(math.pi / sides)
    a = np.arange(sides) * 2 * math.pi / sides
    return Polygon(np.column_stack([center[0] + r * np.cos(a), center[1] + r * np.sin(a)]))


def detectable_cones(target_xy, boxes, geometry: ConeGeometry, altitude, reach):
    """Per cone l: does C_l(x) satisfy assumption (10) where the seeker can see x?

    The viewpoints that matter are at ``altitude`` within horizontal distance
    ``reach`` of x; the part of C_l(x) there is x + S_l (the cone's section)
    cut by that disk (a circumscribed polygon: more viewpoints than needed, so
    the check is conservative). Cone l passes iff no box hides any of them:
    the union of the boxes' shadows leaves that part untouched (area test).
    """
    x = np.asarray(target_xy, dtype=float)
    disk = viewing_disk(x, reach)
    shadows = [s for s in (shadow(x, b, altitude, reach * 1.1) for b in boxes) if s is not None]
    hidden = shapely.union_all(shadows) if shadows else None
    out = []
    for idx in range(len(geometry.cones)):
        part = Polygon(-geometry.mirrored_section(idx, altitude) + x).intersection(disk)
        out.append(hidden is None or part.intersection(hidden).area <= 1e-9)
    return out
