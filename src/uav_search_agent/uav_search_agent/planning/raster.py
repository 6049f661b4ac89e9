"""The planners' raster of the unexplored sets and their footprint templates.

The estimator is exact; a planner's score only steers (DESIGN.md), so it is
computed on a raster of the unexplored sets Xbar_l: cell centres ``cell``
metres apart. The raster follows the exact tiled sets, re-rasterising only
changed pieces. The cells a footprint sees through each cone come from
per-heading templates (heading quantised to ``bins``, UAV snapped to the
nearest cell centre). Used by the SM-MPC (mpc.py) and the cover planner.
"""
import math

import numpy as np
import shapely

from uav_search_agent.model.cones import classify
from uav_search_agent.model.seeker import footprint_corners, reach


class UnexploredRaster:
    """Boolean (L, NY * NX) raster of the Xbar_l: True = unexplored.

    The grid covers the region plus a margin wider than the footprint's
    reach (never unexplored), so a footprint template needs no clipping.
    """

    def __init__(self, tiled, cell, margin):
        x0, y0, x1, y1 = tiled.tiling.region
        self.cell, self.margin = cell, int(math.ceil(margin / cell)) + 1
        m = self.margin
        self.x0, self.y0 = x0 - m * cell, y0 - m * cell
        self.nx = int(math.ceil((x1 - x0) / cell)) + 2 * m
        self.ny = int(math.ceil((y1 - y0) / cell)) + 2 * m
        self.cx = self.x0 + (np.arange(self.nx) + 0.5) * cell
        self.cy = self.y0 + (np.arange(self.ny) + 0.5) * cell
        gx, gy = np.meshgrid(self.cx, self.cy)
        gx, gy = gx.ravel(), gy.ravel()
        self.tile_cells = self._cells_of_tiles(tiled.tiling.bounds)
        self.gx, self.gy = gx, gy
        self.masks = np.zeros((len(tiled), self.nx * self.ny), dtype=bool)
        self._ids = np.zeros(tiled.pieces.shape, dtype=np.int64)
        for t, cells in enumerate(self.tile_cells):
            self.masks[:, cells] = True
        self.sync(tiled)

    def _cells_of_tiles(self, bounds):
        """Per tile, the flat indices of the cell centres in [x0, x1) x [y0, y1) (a later tile wins)."""
        tile_of = np.full((self.ny, self.nx), -1)
        ix = np.searchsorted(self.cx, bounds[:, [0, 2]], side="left")      # cx >= x0 from ix0, cx < x1 before ix1
        iy = np.searchsorted(self.cy, bounds[:, [1, 3]], side="left")
        for t in range(len(bounds)):
            tile_of[iy[t, 0]:iy[t, 1], ix[t, 0]:ix[t, 1]] = t
        tile_of = tile_of.ravel()
        order = np.argsort(tile_of, kind="stable")
        starts = np.searchsorted(tile_of[order], np.arange(len(bounds) + 1))
        return [order[starts[t]:starts[t + 1]] for t in range(len(bounds))]

    def sync(self, tiled):
        """Re-rasterise the pieces that changed (by identity) since the last sync.

        The synced pieces are kept referenced, so that no new piece can reuse the
        id of one of them. Sets only shrink, so only cells still marked
        unexplored are tested."""
        ids = tiled.piece_ids()
        rows, cols = np.nonzero(ids != self._ids)
        if len(rows):
            cells = [self.tile_cells[t] for t in cols]
            counts = np.array([len(c) for c in cells])
            flat, owner = np.concatenate(cells), np.repeat(np.arange(len(rows)), counts)
            live = self.masks[rows[owner], flat]
            flat, owner = flat[live], owner[live]
            changed = tiled.pieces[rows, cols]
            shapely.prepare(changed)              # same answers, an indexed point-in-polygon test
            inside = shapely.contains_xy(changed[owner], self.gx[flat], self.gy[flat])
            self.masks[rows[owner], flat] = inside
        self._ids, self._synced = ids, tiled.pieces.copy()


class FootprintTemplates:
    """Per heading bin: the raster offsets seen by the footprint and their cone index.

    Built on first use of a bin and kept by this object (its planner's)."""

    def __init__(self, seeker, cones, cell, bins):
        self.seeker, self.cones, self.cell, self.bins = seeker, cones, cell, bins
        self._cache = {}

    def get(self, heading, altitude):
        """(di, dj, cone) of the cells the footprint sees, for the heading's bin."""
        key = self._bin_key(heading, altitude)
        if key not in self._cache:
            self._cache[key] = self._build(key[0] * 2 * math.pi / self.bins, altitude)
        return self._cache[key]

    def _build(self, heading, altitude):
        corners = footprint_corners(0.0, 0.0, altitude, heading, self.seeker)
        lo = np.floor(corners.min(axis=0) / self.cell).astype(int) - 1
        hi = np.ceil(corners.max(axis=0) / self.cell).astype(int) + 1
        di, dj = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1))
        di, dj = di.ravel(), dj.ravel()
        px, py = di * self.cell, dj * self.cell
        inside = np.ones(di.shape, dtype=bool)
        for a, b in zip(corners, np.roll(corners, -1, axis=0)):
            inside &= (b[0] - a[0]) * (py - a[1]) - (b[1] - a[1]) * (px - a[0]) >= 0
        di, dj, px, py = di[inside], dj[inside], px[inside], py[inside]
        cone = classify(self.cones, np.column_stack([-px, -py, np.full(px.shape, float(altitude))]))
        ok = cone >= 0
        return di[ok], dj[ok], cone[ok]

    def keys(self, heading, altitude, nx, ncell):
        """(keys, extent): the template as flat raster keys relative to the UAV's cell,
        cone * ncell + dj * nx + di, and its largest offset in cells."""
        key = ("keys", nx, ncell) + self._bin_key(heading, altitude)
        if key not in self._cache:
            di, dj, cone = self.get(heading, altitude)
            extent = int(max(np.abs(di).max(), np.abs(dj).max())) if len(di) else 0
            self._cache[key] = (cone * ncell + dj * nx + di, extent)
        return self._cache[key]

    def _bin_key(self, heading, altitude):
        return (int(round(heading / (2 * math.pi) * self.bins)) % self.bins, round(float(altitude), 6))


class TemplateLibrary:
    """The FootprintTemplates of one seeker, cone set, cell and bin count, made once
    and handed to every planner given this library: the planners of one process
    (the in-process fleet) share their templates through the library their owner
    (the runner) made; an agent given none makes its own."""

    def __init__(self):
        self._templates = {}

    def templates(self, seeker, cones, cell, bins):
        key = (seeker, tuple(c.generators.tobytes() for c in cones), float(cell), int(bins))
        if key not in self._templates:
            self._templates[key] = FootprintTemplates(seeker, cones, cell, bins)
        return self._templates[key]


class DeferredRaster:
    """A planner's raster, made when the altitude is known: at the first state it
    plans from, with a margin of the footprint's reach there plus 10 m (other
    altitudes clip: slower, same result), from the sets as they were when the
    planner was made (the same pieces, so the first sync sees what changed since)."""

    def __init__(self, kind, unexplored, cell, seeker):
        self.kind, self.cell, self.seeker, self.raster = kind, cell, seeker, None
        self._initial = unexplored.copy()

    def at(self, altitude):
        """The raster, made on the first call at ``altitude``."""
        if self.raster is None:
            self.raster = self.kind(self._initial, self.cell, margin=reach(self.seeker, altitude) + 10.0)
            self._initial = None
        return self.raster
