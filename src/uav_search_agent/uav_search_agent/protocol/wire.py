"""The wire encoding of polygon sets, ROS-free: bytes in, bytes out.

A set travels as ISO WKB, 2-D, little endian; the empty set is no bytes. A
tiled set is a GeometryCollection of its pieces, framed here once
(``collection``). A receiver slices a payload into its members' WKB without
reading coordinates (``member_payloads``, bounded by MessageBounds:
max_message_bytes and max_set_vertices), then decodes and validates the
members (``decode_members``). ``SetDecoder`` does both for PolygonSet-shaped
records (wkb, area, vertex_count, bounds), remembering what it validated.
"""
import math

import numpy as np
import shapely

from uav_search_agent.model.polygons import EMPTY, POLYGONAL_TYPES, members, plain, summary_of, vertex_counts
from uav_search_agent.protocol.message_bounds import MessageBounds, OutOfBounds, check_message_bytes, check_vertex_count

COLLECTION = 7                      # WKB type ids: Polygon 3, MultiPolygon 6, GeometryCollection 7


class PolygonSetError(ValueError):
    """A polygon payload that is not a valid set of ground locations."""


class MessageError(ValueError):
    """An incoming message that must be rejected; str() is the logged reason."""


# --- encoding ---------------------------------------------------------------------
def encode_each(geoms):
    """The ISO WKB of each geometry of ``geoms`` (an object array, or one geometry)."""
    return shapely.to_wkb(geoms, output_dimension=2, byte_order=1, flavor="iso")


def encode(geom):
    """ISO WKB bytes of a set; the empty set is b''."""
    return b"" if geom.is_empty else encode_each(geom)


def collection(member_wkbs):
    """The WKB of a GeometryCollection of members given as their WKB; b'' for none."""
    if not len(member_wkbs):
        return b""
    return b"\x01" + COLLECTION.to_bytes(4, "little") + len(member_wkbs).to_bytes(4, "little") + b"".join(member_wkbs)


def encode_members(parts):
    """ISO WKB of a GeometryCollection of the members ``parts``; b'' when there are none."""
    return collection(list(encode_each(np.asarray(parts, dtype=object)))) if len(parts) else b""


def wkb_bytes(geoms):
    """Bytes of the ISO WKB of ``geoms`` (what the sets of a message weigh)."""
    geoms = np.array(list(geoms), dtype=object)
    return int(sum(map(len, encode_each(geoms)))) if len(geoms) else 0


# --- decoding ---------------------------------------------------------------------
def decode(data, region=None, bounds=MessageBounds()):
    """One polygon set of its payload, validated (member_payloads, check_members);
    raises PolygonSetError with the reason."""
    data = bytes(data)
    if not data:
        return EMPTY
    member_payloads(data, bounds)
    try:
        geom = shapely.from_wkb(data)
    except Exception as exc:  # shapely raises GEOSException or ValueError
        raise PolygonSetError(f"undecodable WKB: {exc}") from None
    check_members(members(geom), region)
    return geom


def member_payloads(data, bounds=MessageBounds()):
    """The WKB of each top-level member of a set, sliced from its payload without
    decoding coordinates: a Polygon or MultiPolygon is its own one member, a
    GeometryCollection lists its members. Raises PolygonSetError on a payload
    over bounds.max_message_bytes or bounds.max_set_vertices (closing points
    excluded), truncated, of another type or with trailing bytes."""
    data = bytes(data)
    if not data:
        return []
    _bounded(check_message_bytes, len(data), bounds, "payload")
    kind, count, off = _header(data, 0)
    vertices = [0]
    if kind in POLYGONAL_TYPES:
        out, end = [data], _skip(data, 0, POLYGONAL_TYPES, vertices)
    elif kind == COLLECTION:
        out, start = [], off
        for _ in range(count):
            end = _skip(data, start, POLYGONAL_TYPES, vertices)
            out.append(data[start:end])
            start = end
        end = start
    else:
        raise PolygonSetError(f"expected Polygon, MultiPolygon or a GeometryCollection of them, WKB type {kind}")
    if end != len(data):
        raise PolygonSetError(f"undecodable WKB: {len(data) - end} trailing bytes")
    _bounded(check_vertex_count, vertices[0], bounds)
    return out


def bounded(check, *args, error=MessageError, prefix="rejected: ", **kwargs):
    """``check(*args, **kwargs)`` of message_bounds, its OutOfBounds raised as ``error``
    (a MessageError by default: the reason a node logs)."""
    try:
        return check(*args, **kwargs)
    except OutOfBounds as exc:
        raise error(f"{prefix}{exc}") from None


def _bounded(check, *args):
    return bounded(check, *args, error=PolygonSetError, prefix="")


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


def _skip(data, off, kinds, vertices):
    """Offset just past the Polygon or MultiPolygon at ``off`` (2D ISO WKB);
    adds its vertices (closing points excluded) to vertices[0]."""
    kind, count, off = _header(data, off)
    if kind not in kinds:
        raise PolygonSetError(f"expected polygonal members, WKB type {kind}")
    if kind == 6:
        for _ in range(count):
            off = _skip(data, off, (3,), vertices)
        return off
    little = data[off - 9] == 1
    for _ in range(count):                    # rings: a point count, then 16 bytes a point
        points = _u32(data, off, little)
        off += 4 + 16 * points
        vertices[0] += max(points - 1, 0)
        if off > len(data):
            raise PolygonSetError("undecodable WKB: truncated")
    return off


def decode_members(payloads, region=None):
    """The members of their WKB payloads (an object array), validated (check_members)."""
    try:
        with np.errstate(invalid="ignore"):         # NaN coordinates are rejected below
            geoms = shapely.from_wkb(np.array(payloads, dtype=object))
    except Exception as exc:  # shapely raises GEOSException or ValueError
        raise PolygonSetError(f"undecodable WKB: {exc}") from None
    check_members(geoms[~shapely.is_empty(geoms)], region)
    return geoms


def check_members(parts, region=None):
    """Validate decoded members (an object array): polygonal, finite, valid, and
    inside ``region`` if given; raises PolygonSetError."""
    if not len(parts):
        return
    if not np.all(np.isin(shapely.get_type_id(parts), POLYGONAL_TYPES)):
        raise PolygonSetError("expected Polygon, MultiPolygon or a GeometryCollection of them")
    coords = shapely.get_coordinates(parts)
    if not np.all(np.isfinite(coords)):
        raise PolygonSetError("non-finite coordinate")
    valid = shapely.is_valid(parts)
    if not np.all(valid):
        raise PolygonSetError(f"invalid polygon: {shapely.is_valid_reason(parts[~valid][0])}")
    if region is not None:
        x0, y0 = coords.min(axis=0)
        x1, y1 = coords.max(axis=0)
        bx0, by0, bx1, by1 = region
        eps = 1e-6
        if x0 < bx0 - eps or y0 < by0 - eps or x1 > bx1 + eps or y1 > by1 + eps:
            raise PolygonSetError(f"set bounds {plain((x0, y0, x1, y1))} outside the region {plain(region)}")


class SetDecoder:
    """Decodes PolygonSet-shaped records (``wkb``, ``area``, ``vertex_count``,
    ``bounds``: rclpy's messages or rosbags'), validating each distinct payload once.

    A set whose exact bytes were decoded before is reused whole (most sets do
    not change from one step to the next); otherwise the payload is sliced
    into its members' WKB (member_payloads, within ``bounds``) and each member
    seen before is reused (same bytes, same validated polygon).
    With a ``tiling``, each member also remembers its home tile. The
    human-readable summary fields are checked against the payload always.
    """

    def __init__(self, region, tiling=None, bounds=MessageBounds(), capacity=50000, set_capacity=2048):
        self.region, self.tiling, self.bounds = region, tiling, bounds
        self.capacity, self.set_capacity = capacity, set_capacity
        self._members, self._sets = {}, {}

    def members(self, msg):
        """The set as an object array of validated members; raises MessageError."""
        return self._lookup(msg)[0]

    def tiled_members(self, msg):
        """(members, home tile of each or None); raises MessageError."""
        parts, _, homes = self._lookup(msg)
        return parts, homes

    def geometry(self, msg):
        """The set as one geometry (a Polygon, MultiPolygon or the empty set)."""
        parts = self.members(msg)
        if not len(parts):
            return EMPTY
        return parts[0] if len(parts) == 1 else shapely.union_all(parts)

    def _lookup(self, msg):
        data = bytes(msg.wkb)
        hit = self._sets.get(data)
        if hit is None:
            hit = self._decode(data)
            if len(self._sets) >= self.set_capacity:
                self._sets.clear()
            self._sets[data] = hit
        parts, (area, n, bounds), _ = hit
        scale = max(1.0, abs(area))
        if not (math.isclose(area, msg.area, rel_tol=1e-9, abs_tol=1e-6 * scale) and n == msg.vertex_count
                and all(math.isclose(p, q, abs_tol=1e-6) for p, q in zip(bounds, msg.bounds))):
            raise MessageError("polygon set rejected: area, vertex_count or bounds disagree with the payload")
        return hit

    def _decode(self, data):
        if len(self._members) > self.capacity:
            self._members.clear()
        try:
            payloads = member_payloads(data, self.bounds)
            self._learn([b for b in dict.fromkeys(payloads) if b not in self._members])
        except PolygonSetError as exc:
            raise MessageError(f"polygon set rejected: {exc}") from None
        known = [self._members[b] for b in payloads]
        known = [m for m in known if m is not None]
        if not known:
            none = np.empty(0, dtype=object)
            return none, summary_of(none), np.empty(0, dtype=np.int64) if self.tiling else None
        geoms, areas, counts, bounds, homes = zip(*known)
        bounds = np.array(bounds)
        area = float(np.array(areas).sum())
        box = (float(bounds[:, 0].min()), float(bounds[:, 1].min()), float(bounds[:, 2].max()), float(bounds[:, 3].max()))
        parts = np.empty(len(geoms), dtype=object)
        parts[:] = geoms
        return parts, (area, int(sum(counts)), box), np.array(homes, dtype=np.int64) if self.tiling else None

    def _learn(self, payloads):
        """Decode and validate members never seen before; keep each with its
        summary (area, vertex count, bounds) and home tile. Empty ones map to None."""
        if not payloads:
            return
        geoms = decode_members(payloads, self.region)
        empty = shapely.is_empty(geoms)
        bounds = shapely.bounds(geoms)
        homes = self.tiling.homes(bounds) if self.tiling else np.full(len(geoms), -1)
        areas, counts = shapely.area(geoms), vertex_counts(geoms)
        for k, b in enumerate(payloads):
            self._members[b] = None if empty[k] else (
                geoms[k], float(areas[k]), int(counts[k]), tuple(bounds[k]), int(homes[k]))
