"""Tiled polygon sets: L sets over one fixed tiling of the region.

pieces[l, t] = S_l cap tile_t, exact shapely polygons. A set is the union of
its pieces, so nothing is approximated; tiling only keeps every operation
local: subtracting a footprint touches the few tiles it overlaps, and fusing
with a neighbour intersects only the pieces that differ (pieces are kept in
shapely's normal form, so equal pieces compare equal exactly). All work is
done by vectorised shapely calls over object arrays.
"""
import math

import numpy as np
import shapely

from uav_search_agent.model.polygons import (EMPTY, POLYGONAL_TYPES, outer_simplify, polygonal, vertex_count,
                                             within_previous)


class Tiling:
    """A grid of square tiles of side ``size`` over ``region`` = (x0, y0, x1, y1).

    ``intersections`` remembers the fused pieces of the TiledSets on this tiling
    (TiledSets._intersections), at most INTERSECTIONS_LIMIT, then starts afresh."""

    INTERSECTIONS_LIMIT = 4096

    def __init__(self, region, size):
        x0, y0, x1, y1 = (float(v) for v in region)
        if not (size > 0 and math.isfinite(size)):
            raise ValueError(f"tile size must be > 0, got {size!r}")
        self.region, self.size = (x0, y0, x1, y1), float(size)
        self.nx, self.ny = max(1, math.ceil((x1 - x0) / size)), max(1, math.ceil((y1 - y0) / size))
        ix, iy = np.meshgrid(np.arange(self.nx), np.arange(self.ny))
        bx0 = x0 + ix.ravel() * size
        by0 = y0 + iy.ravel() * size
        self.bounds = np.column_stack([bx0, by0, np.minimum(bx0 + size, x1), np.minimum(by0 + size, y1)])
        self.boxes = shapely.normalize(shapely.box(*self.bounds.T))
        self.intersections = {}         # (tile, vertex cap, tolerance, WKB mine, WKB theirs) -> tidied piece

    def __eq__(self, other):
        return isinstance(other, Tiling) and self.region == other.region and self.size == other.size

    def __len__(self):
        return len(self.bounds)

    def homes(self, bounds):
        """Per row of ``bounds`` (n, 4): the first tile whose closed rectangle contains it, or -1."""
        b, q = self.bounds[None, :, :], np.asarray(bounds, dtype=float)[:, None, :]
        inside = (b[..., 0] <= q[..., 0]) & (b[..., 2] >= q[..., 2]) & (b[..., 1] <= q[..., 1]) & (b[..., 3] >= q[..., 3])
        return np.where(inside.any(axis=1), inside.argmax(axis=1), -1)

    def overlapping(self, bounds):
        """Indices of the tiles whose closed rectangles meet ``bounds``."""
        bx0, by0, bx1, by1 = bounds
        b = self.bounds
        return np.flatnonzero((b[:, 0] <= bx1) & (b[:, 2] >= bx0) & (b[:, 1] <= by1) & (b[:, 3] >= by0))


class TiledSets:
    """The sets S_1..S_L as an (L, T) object array of pieces."""

    def __init__(self, tiling, pieces, max_vertices=250, tolerance=0.25):
        self.tiling, self.pieces = tiling, pieces
        self.max_vertices, self.tolerance = max_vertices, tolerance

    @classmethod
    def full(cls, tiling, count, area=None, **kw):
        """Every S_l equal to X_T: the whole box, or ``area`` (a polygon in it) tiled:
        a tile inside it keeps its box, one outside it is empty (exact)."""
        pieces = tiling.boxes
        if area is not None:
            inside = shapely.covers(area, tiling.boxes)
            pieces = np.where(inside, tiling.boxes, EMPTY)
            cut = np.flatnonzero(~inside)
            pieces[cut] = [polygonal(g) for g in shapely.intersection(tiling.boxes[cut], area)]
            pieces[cut] = shapely.normalize(pieces[cut])
        return cls(tiling, np.tile(pieces, (count, 1)), **kw)

    def __len__(self):
        return self.pieces.shape[0]

    def copy(self):
        return TiledSets(self.tiling, self.pieces.copy(), self.max_vertices, self.tolerance)

    def piece_ids(self):
        """Identity of every piece: pieces are immutable, a new id means a new piece."""
        ids = np.fromiter(map(id, self.pieces.ravel()), dtype=np.int64, count=self.pieces.size)
        return ids.reshape(self.pieces.shape)

    # --- set operations ----------------------------------------------------------
    def subtract(self, polygons):
        """S_l := S_l minus polygons[l] for every l (eq. 17 with polygons = F_{i,l})."""
        rows, cols, cutters = [], [], []
        for l, poly in enumerate(polygons):
            if poly is None or poly.is_empty:
                continue
            t = self.tiling.overlapping(poly.bounds)
            rows.extend([l] * len(t))
            cols.extend(t)
            cutters.extend([poly] * len(t))
        if not rows:
            return
        rows, cols = np.array(rows), np.array(cols)
        old = self.pieces[rows, cols]
        touched = shapely.intersects(old, np.array(cutters, dtype=object))
        rows, cols = rows[touched], cols[touched]
        cut = np.array(cutters, dtype=object)[touched]
        self.store(rows, cols, shapely.difference(self.pieces[rows, cols], cut))

    def intersect(self, other):
        """S_l := S_l cap O_l for every l (eq. 20); pieces equal in both, and pieces
        where O_l is the whole tile (every piece lies in its tile), are skipped."""
        if other.tiling != self.tiling or len(other) != len(self):
            raise ValueError("cannot intersect sets on different tilings or cone counts")
        same = self.piece_ids() == other.piece_ids()          # one piece object: equal
        same[~same] = shapely.equals_exact(self.pieces[~same], other.pieces[~same], 0.0)
        cols = np.broadcast_to(np.arange(len(self.tiling)), same.shape)
        same[~same] = shapely.equals_exact(other.pieces[~same], self.tiling.boxes[cols[~same]], 0.0)
        rows, cols = np.nonzero(~same)
        if len(rows):
            self.pieces[rows, cols] = self._intersections(cols, self.pieces[rows, cols], other.pieces[rows, cols])

    def _intersections(self, cols, mine, theirs):
        """The tidied mine[k] cap theirs[k] (pieces of tile cols[k]), each computed once
        per tiling for its exact operands (WKB, in order): the same pair comes up
        once per neighbour holding it, and the result depends on nothing else, so
        a remembered piece is bit for bit the one computed."""
        memo = self.tiling.intersections
        keys = [(int(c), self.max_vertices, self.tolerance, a, b)
                for c, a, b in zip(cols, shapely.to_wkb(mine), shapely.to_wkb(theirs))]
        out = np.empty(len(keys), dtype=object)
        out[:] = [memo.get(key) for key in keys]
        todo = np.array([k for k, g in enumerate(out) if g is None], dtype=int)
        if len(todo):
            out[todo] = self._tidy(shapely.intersection(mine[todo], theirs[todo]), cols[todo], mine[todo])
            if len(memo) + len(todo) > self.tiling.INTERSECTIONS_LIMIT:
                memo.clear()
            memo.update((keys[k], out[k]) for k in todo)
        return out

    def store(self, rows, cols, results):
        """pieces[rows, cols] := results (each a subset of the piece it replaces), tidied."""
        self.pieces[rows, cols] = self._tidy(results, cols, self.pieces[rows, cols])

    def _tidy(self, geoms, cols, previous):
        """Polygonal part, sound outer simplification above the vertex cap, normal form.

        geoms[k] was made from previous[k] (a subset of it); a simplified piece is
        kept inside previous[k] (polygons.within_previous), so pieces only shrink."""
        geoms = np.asarray(geoms, dtype=object)
        types = shapely.get_type_id(geoms)
        polygonal_type = np.logical_or.reduce([types == t for t in POLYGONAL_TYPES])
        odd = np.flatnonzero(~polygonal_type | shapely.is_empty(geoms))
        for k in odd:
            geoms[k] = polygonal(geoms[k])
        big = np.flatnonzero(shapely.get_num_coordinates(geoms) > self.max_vertices)
        for k in big:
            tile = self.tiling.boxes[cols[k]]
            grown = outer_simplify(geoms[k], self.max_vertices, self.tolerance)
            if grown is not geoms[k]:
                geoms[k] = within_previous(polygonal(grown.intersection(tile)), previous[k], self.max_vertices)
        return shapely.normalize(geoms)

    # --- queries -----------------------------------------------------------------
    def areas(self):
        """phi(S_l) per l."""
        return shapely.area(self.pieces).sum(axis=1)

    def union_area(self, cache=None, shared=None):
        """phi(union_l S_l): eq. (12) measured tile by tile.

        ``cache`` (a dict the caller keeps between calls) remembers each tile's
        pieces and union area; tiles whose pieces are exactly unchanged reuse it.
        ``shared`` (a dict several callers may share, e.g. the UAVs of a fleet, who
        mostly hold equal pieces) maps the exact WKB of a tile's pieces to its area.
        """
        cache = {} if cache is None else cache
        prev, ids = cache.get("pieces"), self.piece_ids()
        if prev is None or prev.shape != self.pieces.shape:
            changed = np.arange(self.pieces.shape[1])
            cache["areas"] = np.zeros(self.pieces.shape[1])
        else:                   # the same piece object is the same piece; others are compared
            moved = np.flatnonzero(np.any(ids != cache["ids"], axis=0))
            same = shapely.equals_exact(self.pieces[:, moved], prev[:, moved], 0.0)
            changed = moved[np.any(~same, axis=0)]
        areas = cache["areas"]
        if len(changed):
            areas[changed] = self._tile_union_areas(changed, {} if shared is None else shared)
        cache["pieces"], cache["ids"] = self.pieces.copy(), ids    # the copy keeps the ids unique
        return float(areas.sum())

    def _tile_union_areas(self, tiles, shared):
        out = np.zeros(len(tiles))
        # a tile where some S_l is still the whole tile is whole in the union
        whole = np.any(shapely.equals_exact(self.pieces[:, tiles], self.tiling.boxes[tiles], 0.0), axis=0)
        out[whole] = shapely.area(self.tiling.boxes[tiles[whole]])
        rest = np.flatnonzero(~whole)
        if not len(rest):
            return out
        wkb = shapely.to_wkb(self.pieces[:, tiles[rest]])
        keys = [b"|".join(col) for col in wkb.T]
        todo = [k for k, key in enumerate(keys) if key not in shared]
        if todo:
            cols = tiles[rest[todo]]
            for key, area in zip((keys[k] for k in todo),
                                 shapely.area(shapely.union_all(self.pieces[:, cols], axis=0))):
                shared[key] = float(area)
        out[rest] = [shared[key] for key in keys]
        if len(shared) > 100000:
            shared.clear()
        return out

    def union_within(self, bounds):
        """(union_l S_l) restricted to the tiles meeting ``bounds`` (exact there)."""
        t = self.tiling.overlapping(bounds)
        return shapely.union_all(self.pieces[:, t].ravel())

    def covers(self, l, x, y):
        """Is the point (x, y) in S_l (closed)?"""
        return bool(self.covering_cones(x, y)[l])

    def covering_cones(self, x, y):
        """Per l: is the point (x, y) in S_l (closed)? One vectorised test for all l."""
        t = self.tiling.overlapping((x, y, x, y))
        return np.any(shapely.covers(self.pieces[:, t], shapely.Point(x, y)), axis=1)

    def set_of(self, l):
        """S_l as one geometry: a GeometryCollection of its non-empty pieces."""
        row = self.pieces[l]
        keep = row[~shapely.is_empty(row)]
        return shapely.geometrycollections(list(keep)) if len(keep) else EMPTY

    def vertex_count(self, l):
        return vertex_count(self.set_of(l))

    @classmethod
    def from_members(cls, tiling, sets, homes=None, normalized=False, **kw):
        """Tile sets given as arrays of members, one per l. A member lying in one
        tile (the tiled form) is kept bit for bit; any other polygon is cut
        along the tiles it meets. Pieces landing in one tile are united.
        ``homes``: per set, each member's home tile (Tiling.homes), if known.
        ``normalized``: the members are taken to be in normal form already (a
        sender's pieces), so only the pieces built here are normalised; a
        member that is not costs fusion an intersection, never soundness."""
        pieces = np.full((len(sets), len(tiling)), EMPTY, dtype=object)
        built = np.zeros(pieces.shape, dtype=bool)
        for l, parts in enumerate(sets):
            if not len(parts):
                continue
            home = tiling.homes(shapely.bounds(parts)) if homes is None or homes[l] is None else homes[l]
            count = np.bincount(home[home >= 0], minlength=len(tiling))
            alone = (home >= 0) & (count[np.maximum(home, 0)] == 1)
            pieces[l, home[alone]] = parts[alone]
            buckets = {}
            for g, h in zip(parts[~alone], home[~alone]):
                if h >= 0:                   # shares its tile with other members
                    buckets.setdefault(int(h), []).append(g)
                    continue
                for t in tiling.overlapping(g.bounds):
                    piece = polygonal(g.intersection(tiling.boxes[t]))
                    if not piece.is_empty:
                        buckets.setdefault(int(t), []).append(piece)
            for t, ps in buckets.items():
                if pieces[l, t] is not EMPTY:    # a member alone among the in-tile ones
                    ps.append(pieces[l, t])
                pieces[l, t] = ps[0] if len(ps) == 1 else polygonal(shapely.union_all(ps))
                built[l, t] = True
        out = cls(tiling, pieces, **kw)
        redo = built if normalized else np.ones(pieces.shape, dtype=bool)
        out.pieces[redo] = shapely.normalize(out.pieces[redo])
        return out
