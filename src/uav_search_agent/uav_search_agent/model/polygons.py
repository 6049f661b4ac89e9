"""Polygon sets: the one representation of every set estimate (DESIGN.md).

A set is a shapely Polygon or MultiPolygon (possibly empty) in the ground
plane. This module holds what every user of sets shares: the empty set, the
vertex count, the sound outer simplification, and the WKB codec with the
validation a receiver applies.
"""

import numpy as np
import shapely
from shapely.geometry import GeometryCollection, MultiPolygon, Polygon

EMPTY = Polygon()
MAX_WKB_BYTES = 1 << 20
MAX_VERTICES = 20000
POLYGONAL_TYPES = (3, 6)  # shapely type ids: Polygon, MultiPolygon


class PolygonSetError(ValueError):
    """A polygon payload that is not a valid set of ground locations."""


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


def to_wkb(geom):
    """ISO WKB bytes of a set; the empty set is b''."""
    if geom.is_empty:
        return b""
    return shapely.to_wkb(geom, output_dimension=2, byte_order=1, flavor="iso")


def from_wkb(data, bounds=None):
    """Decode and validate a polygon set. Raises PolygonSetError with the reason.

    A set is a Polygon, a MultiPolygon, or a GeometryCollection of them (the
    tiled form: the set is the union of the members). Checks: size, WKB
    syntax, geometry types, finite coordinates, vertex count, validity of
    every polygon, and (if given) that it lies inside ``bounds``.
    """
    data = bytes(data)
    if not data:
        return EMPTY
    if len(data) > MAX_WKB_BYTES:
        raise PolygonSetError(f"payload of {len(data)} bytes exceeds {MAX_WKB_BYTES}")
    try:
        geom = shapely.from_wkb(data)
    except Exception as exc:  # shapely raises GEOSException or ValueError
        raise PolygonSetError(f"undecodable WKB: {exc}") from None
    if not isinstance(geom, (Polygon, MultiPolygon, GeometryCollection)):
        raise PolygonSetError(f"expected Polygon, MultiPolygon or a GeometryCollection of them, got {geom.geom_type}")
    check_members(members(geom), bounds)
    return geom


def member_payloads(data):
    """The WKB of each top-level member of a set, sliced from its payload without
    decoding coordinates: a Polygon or MultiPolygon is its own one member, a
    GeometryCollection lists its members. Raises PolygonSetError on a payload
    that is truncated, too long, of another type or has trailing bytes."""
    data = bytes(data)
    if not data:
        return []
    if len(data) > MAX_WKB_BYTES:
        raise PolygonSetError(f"payload of {len(data)} bytes exceeds {MAX_WKB_BYTES}")
    kind, count, off = _header(data, 0)
    if kind in (3, 6):
        out, end = [data], _skip(data, 0, (3, 6))
    elif kind == 7:
        out, start = [], off
        for _ in range(count):
            end = _skip(data, start, (3, 6))
            out.append(data[start:end])
            start = end
        end = start
    else:
        raise PolygonSetError(f"expected Polygon, MultiPolygon or a GeometryCollection of them, WKB type {kind}")
    if end != len(data):
        raise PolygonSetError(f"undecodable WKB: {len(data) - end} trailing bytes")
    return out


def _u32(data, off, little):
    if off + 4 > len(data):
        raise PolygonSetError("undecodable WKB: truncated")
    return int.from_bytes(data[off:off + 4], "little" if little else "big")


def _header(data, off):
    """(type, first count, offset after both) of the geometry at ``off``."""
    if off >= len(data) or data[off] not in (0, 1):
        raise PolygonSetError("undecodable WKB: bad byte-order mark")
    little = data[off] == 1
    return _u32(data, off + 1, little), _u32(data, off + 5, little), off + 9


def _skip(data, off, kinds):
    """Offset just past the Polygon or MultiPolygon at ``off`` (2D ISO WKB)."""
    kind, count, off = _header(data, off)
    if kind not in kinds:
        raise PolygonSetError(f"expected polygonal members, WKB type {kind}")
    if kind == 6:
        for _ in range(count):
            off = _skip(data, off, (3,))
        return off
    little = data[off - 9] == 1
    for _ in range(count):                    # rings: a point count, then 16 bytes a point
        off += 4 + 16 * _u32(data, off, little)
        if off > len(data):
            raise PolygonSetError("undecodable WKB: truncated")
    return off


def check_members(parts, bounds=None):
    """Validate decoded members (an object array); raises PolygonSetError."""
    if not len(parts):
        return
    if not np.all(np.isin(shapely.get_type_id(parts), POLYGONAL_TYPES)):
        raise PolygonSetError("expected Polygon, MultiPolygon or a GeometryCollection of them")
    coords = shapely.get_coordinates(parts)
    if not np.all(np.isfinite(coords)):
        raise PolygonSetError("non-finite coordinate")
    n = int(shapely.get_num_coordinates(parts).sum())
    if n > MAX_VERTICES:
        raise PolygonSetError(f"{n} vertices exceed {MAX_VERTICES}")
    valid = shapely.is_valid(parts)
    if not np.all(valid):
        raise PolygonSetError(f"invalid polygon: {shapely.is_valid_reason(parts[~valid][0])}")
    if bounds is not None:
        x0, y0 = coords.min(axis=0)
        x1, y1 = coords.max(axis=0)
        bx0, by0, bx1, by1 = bounds
        eps = 1e-6
        if x0 < bx0 - eps or y0 < by0 - eps or x1 > bx1 + eps or y1 > by1 + eps:
            raise PolygonSetError(f"set bounds {plain((x0, y0, x1, y1))} outside the region {plain(bounds)}")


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


def encode_members(parts):
    """ISO WKB of a GeometryCollection of the members ``parts``; b'' when there are none."""
    if not len(parts):
        return b""
    return to_wkb(shapely.geometrycollections(list(parts)))
