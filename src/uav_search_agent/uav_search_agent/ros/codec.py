"""The set codec: PolygonSet messages <-> shapely sets (ISO WKB), validated.

Decoders raise MessageError with a reason a node can log, and never return a
partial object. SetEncoder and SetDecoder cache per piece: most pieces do not
change from one step to the next.
"""
import array
import math

import numpy as np
import shapely

from uav_search_msgs.msg import PolygonSet

from uav_search_agent.model.polygons import (EMPTY, PolygonSetError, check_members, encode_members, member_payloads, summary, summary_of,
                       to_wkb, vertex_counts)


class MessageError(ValueError):
    """An incoming message that must be rejected; str() is the logged reason."""


# --- polygon sets -----------------------------------------------------------------
def polygon_set_msg(geom):
    area, n, bounds = summary(geom)
    return PolygonSet(wkb=array.array("B", to_wkb(geom)), area=area, vertex_count=n, bounds=list(bounds))


def tiled_set_msg(pieces):
    """PolygonSet of one tiled set (a row of TiledSets.pieces): a GeometryCollection of its pieces."""
    pieces = pieces[~shapely.is_empty(pieces)]
    area, n, bounds = summary_of(pieces)
    return PolygonSet(wkb=array.array("B", encode_members(pieces)), area=area, vertex_count=n, bounds=list(bounds))


class SetEncoder:
    """Encodes tiled sets as tiled_set_msg does, byte for byte, remembering each
    piece's WKB and summary by identity: pieces are immutable and most do not
    change from one step to the next. Only the pieces of the last call are kept,
    and the target sets (``target_set``) of the last estimate."""

    def __init__(self):
        self._pieces = {}
        self._targets, self._targets_used = {}, {}

    def target_set(self, geom):
        """polygon_set_msg(geom), remembered by identity for the next call's
        estimate (a target's set seldom changes; messages are only serialized)."""
        e = self._targets.get(id(geom))
        if e is None or e[0] is not geom:
            e = (geom, polygon_set_msg(geom))
        self._targets_used[id(geom)] = e
        return e[1]

    def messages(self, pieces):
        """One PolygonSet per row of the (L, T) object array ``pieces``."""
        rows = [row[~shapely.is_empty(row)] for row in pieces]
        known = {}
        for g in (g for row in rows for g in row):
            e = self._pieces.get(id(g))
            if e is not None and e[0] is g:
                known[id(g)] = e
        new = list({id(g): g for row in rows for g in row if id(g) not in known}.values())  # by identity
        if new:
            geoms = np.array(new, dtype=object)
            wkbs = shapely.to_wkb(geoms, output_dimension=2, byte_order=1, flavor="iso")
            areas, counts, bounds = shapely.area(geoms), vertex_counts(geoms), shapely.bounds(geoms)
            for k, g in enumerate(new):
                known[id(g)] = (g, wkbs[k], areas[k], int(counts[k]), bounds[k])
        self._pieces = known
        self._targets, self._targets_used = self._targets_used, {}      # a call's targets come before its pieces
        return [self._message([known[id(g)] for g in row]) for row in rows]

    @staticmethod
    def _message(entries):
        if not entries:
            return PolygonSet(wkb=array.array("B"), area=0.0, vertex_count=0, bounds=[0.0] * 4)
        _, wkbs, areas, counts, bounds = zip(*entries)
        b = np.array(bounds)
        data = b"\x01" + (7).to_bytes(4, "little") + len(entries).to_bytes(4, "little") + b"".join(wkbs)
        return PolygonSet(wkb=array.array("B", data), area=float(np.array(areas).sum()), vertex_count=sum(counts),
                          bounds=[float(b[:, 0].min()), float(b[:, 1].min()), float(b[:, 2].max()), float(b[:, 3].max())])


class SetDecoder:
    """Decodes PolygonSets, validating each distinct payload once.

    A set whose exact bytes were decoded before is reused whole (most sets do
    not change from one step to the next); otherwise the payload is sliced
    into its members' WKB (polygons.member_payloads) and each member seen
    before is reused (same bytes, same validated polygon).
    With a ``tiling``, each member also remembers its home tile. The
    human-readable summary fields are checked against the payload always.
    """

    def __init__(self, region, tiling=None, capacity=50000, set_capacity=2048):
        self.region, self.tiling = region, tiling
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
            payloads = member_payloads(data)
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
        try:
            with np.errstate(invalid="ignore"):         # NaN coordinates are rejected below
                geoms = shapely.from_wkb(np.array(payloads, dtype=object))
        except Exception as exc:  # shapely raises GEOSException or ValueError
            raise PolygonSetError(f"undecodable WKB: {exc}") from None
        empty = shapely.is_empty(geoms)
        check_members(geoms[~empty], self.region)
        bounds = shapely.bounds(geoms)
        homes = self.tiling.homes(bounds) if self.tiling else np.full(len(geoms), -1)
        areas, counts = shapely.area(geoms), vertex_counts(geoms)
        for k, b in enumerate(payloads):
            self._members[b] = None if empty[k] else (
                geoms[k], float(areas[k]), int(counts[k]), tuple(bounds[k]), int(homes[k]))


def polygon_set_from_msg(msg, region=None):
    """Decode and check one PolygonSet (no caching); raises MessageError."""
    return SetDecoder(region).geometry(msg)
