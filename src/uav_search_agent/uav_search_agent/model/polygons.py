"""Polygon sets: the one representation of every set estimate (DESIGN.md).

A set is a shapely Polygon or MultiPolygon (possibly empty) in the ground
plane. This module holds what every user of sets shares: the empty set, the
vertex count, the sound outer simplification and the readable summary (the
wire encoding is protocol/wire.py).
"""

import numpy as np
import shapely
from shapely.geometry import GeometryCollection, MultiPolygon, Polygon

EMPTY = Polygon()
POLYGONAL_TYPES = (3, 6)  # shapely (and WKB) type ids: Polygon, MultiPolygon
AREA_TOLERANCE = 1e-6     # m^2: a set difference no larger than this is float rounding ("inside")


def polygonal(geom):
    """The polygonal part of ``geom`` (drops points and lines of measure zero)."""
    if geom.is_empty:
        return EMPTY
    if isinstance(geom, (Polygon, MultiPolygon)):
        return geom
    parts = [g for g in getattr(geom, "geoms", []) if isinstance(g, (Polygon, MultiPolygon))]
    flat = []
    for g in parts:
        flat.extend(g.geoms if isinstance(g, MultiPolygon) else [g])
    flat = [g for g in flat if not g.is_empty]
    if not flat:
        return EMPTY
    return flat[0] if len(flat) == 1 else MultiPolygon(flat)


def members(geom):
    """The top-level members of a set: a GeometryCollection's geometries, or the set itself."""
    if geom.is_empty:
        return np.empty(0, dtype=object)
    if isinstance(geom, GeometryCollection):
        return shapely.get_parts(geom)
    return np.array([geom], dtype=object)


def vertex_count(geom):
    """Vertices of all rings, closing points excluded."""
    return summary_of(members(geom))[1]


def outer_simplify(geom, max_vertices, tolerance):
    """A set containing ``geom`` with fewer vertices, or ``geom`` itself.

    Grows ``geom`` by 2 * tolerance, then simplifies by tolerance (each
    boundary point moves by at most tolerance), so the result still covers
    ``geom``; this is checked, and ``geom`` is returned when the check fails.
    Only ever grows the set, never shrinks it (DESIGN.md).
    """
    if geom.is_empty or vertex_count(geom) <= max_vertices:
        return geom
    grown = geom.buffer(2 * tolerance, join_style="mitre", mitre_limit=2.0)
    out = polygonal(shapely.simplify(grown, tolerance, preserve_topology=True))
    if out.is_empty or not out.covers(geom) or vertex_count(out) >= vertex_count(geom):
        return geom
    return out


def inside(a, b):
    """a is inside b up to float rounding: phi(a minus b) <= AREA_TOLERANCE (element-wise)."""
    return shapely.area(shapely.difference(a, b)) <= AREA_TOLERANCE


def within_previous(simplified, previous, max_vertices):
    """The simplified piece if it lies inside the previous one; else its part inside
    ``previous`` if that fits ``max_vertices``; else ``previous`` itself.

    Both operands contain the exact piece P the simplification was made of (P is
    previous cap O after fusion, previous minus F after observation), so each choice
    still contains P (clipping is the same float operation as the exact fusion) and
    none lies outside ``previous``: the set never grows, whatever the links
    delivered (Xbar_{i,l}(k+1) subset Xbar_{i,l}(k)).
    """
    if inside(simplified, previous):
        return simplified
    clipped = polygonal(simplified.intersection(previous))
    return clipped if vertex_count(clipped) <= max_vertices else previous


def plain(values):
    """Numbers as a person reads them in a log line: [1.5, 2, 300]."""
    return "[" + ", ".join(f"{float(v):g}" for v in values) + "]"


def summary(geom):
    """(area, vertex_count, bounds) as a person reads them."""
    return summary_of(members(geom))


def summary_of(parts):
    """(area, vertex_count, bounds) of the union of disjoint members (an object array)."""
    parts = parts[~shapely.is_empty(parts)] if len(parts) else parts
    if not len(parts):
        return 0.0, 0, (0.0, 0.0, 0.0, 0.0)
    n = int(vertex_counts(parts).sum())
    return float(shapely.area(parts).sum()), n, tuple(float(b) for b in shapely.total_bounds(parts))


def vertex_counts(parts):
    """Vertices of each member of ``parts`` (an object array), closing points excluded."""
    polys, index = shapely.get_parts(parts, return_index=True)
    per_poly = shapely.get_num_coordinates(polys) - 1 - shapely.get_num_interior_rings(polys)
    return np.bincount(index, weights=per_poly, minlength=len(parts)).astype(np.int64)
