"""PolygonSet messages of shapely sets: the message side of the wire encoding
(protocol/wire.py holds the bytes and the decoder, wire.SetDecoder). SetEncoder
caches per piece: most pieces do not change from one step to the next.
"""
import array

import numpy as np
import shapely

from uav_search_msgs.msg import PolygonSet

from uav_search_agent.model.polygons import summary, summary_of, vertex_counts
from uav_search_agent.protocol import wire
from uav_search_agent.protocol.wire import MessageError  # noqa: F401 (the nodes' one error type)


# --- polygon sets -----------------------------------------------------------------
def polygon_set_msg(geom):
    area, n, bounds = summary(geom)
    return PolygonSet(wkb=array.array("B", wire.encode(geom)), area=area, vertex_count=n, bounds=list(bounds))


def tiled_set_msg(pieces):
    """PolygonSet of one tiled set (a row of TiledSets.pieces): a GeometryCollection of its pieces."""
    pieces = pieces[~shapely.is_empty(pieces)]
    area, n, bounds = summary_of(pieces)
    return PolygonSet(wkb=array.array("B", wire.encode_members(pieces)), area=area, vertex_count=n, bounds=list(bounds))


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
            wkbs = wire.encode_each(geoms)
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
        return PolygonSet(wkb=array.array("B", wire.collection(wkbs)), area=float(np.array(areas).sum()), vertex_count=sum(counts),
                          bounds=[float(b[:, 0].min()), float(b[:, 1].min()), float(b[:, 2].max()), float(b[:, 3].max())])
