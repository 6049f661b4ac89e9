"""Set-membership MPC, paper Sec. V, eqs. (22)-(27).

The estimator is exact; the score only steers (DESIGN.md), so it is computed
on a raster of the unexplored sets: cell centres ``cell`` metres apart. The
raster follows the exact tiled sets, re-rasterising only changed pieces. The
cells a footprint sees through each cone come from per-heading templates
(heading quantised to ``heading_bins``, UAV snapped to the nearest cell centre).
"""
from dataclasses import dataclass
import math

import numpy as np
import shapely

from uav_search_agent.model.cones import classify
from uav_search_agent.model.dynamics import rollout, step
from uav_search_agent.model.seeker import footprint_corners, fov_orientation, reach
from uav_search_agent.parameters import in_range


@dataclass(frozen=True)
class MpcParams:
    horizon: int = 2                                    # h
    input_levels: tuple = ((-1.0, -0.5, 0.0, 0.5, 1.0),
                           (-1.0, -0.5, 0.0, 0.5, 1.0))  # U_0..U_{h-1}, fractions of the input bound
    alpha1: float = 0.002                               # eq. (27)
    alpha2: float = 1.0
    lam: float = 100.0                                  # lambda, m
    cell: float = 2.5                                   # raster cell of the score, m
    heading_bins: int = 720                             # footprint templates per turn

    def __post_init__(self):
        # One list of levels stands for the same levels at every step of the horizon.
        if len(self.input_levels) == 1 and isinstance(self.horizon, int) and self.horizon > 1:
            object.__setattr__(self, "input_levels", tuple(self.input_levels) * self.horizon)

    def validate(self):
        in_range(self, "mpc.")
        if len(self.input_levels) != self.horizon:
            raise ValueError(f"mpc.input_levels needs one list per horizon step ({self.horizon}), got {len(self.input_levels)}")
        if not all(self.input_levels):
            raise ValueError(f"mpc.input_levels entries must be non-empty lists, got {self.input_levels!r}")
        return self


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
        b = tiled.tiling.bounds
        tile_of = np.full(gx.shape, -1)
        for t in range(len(b)):
            tile_of[(gx >= b[t, 0]) & (gx < b[t, 2]) & (gy >= b[t, 1]) & (gy < b[t, 3])] = t
        self.tile_cells = [np.flatnonzero(tile_of == t) for t in range(len(b))]
        self.gx, self.gy = gx, gy
        self.masks = np.zeros((len(tiled), self.nx * self.ny), dtype=bool)
        self._ids = np.zeros(tiled.pieces.shape, dtype=np.int64)
        for t, cells in enumerate(self.tile_cells):
            self.masks[:, cells] = True
        self.sync(tiled)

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

    Templates depend only on the seeker, the cones, the cell and the altitude,
    so agents with the same parameters share them (one cache per process)."""

    _shared = {}

    def __init__(self, seeker, cones, cell, bins):
        self.seeker, self.cones, self.cell, self.bins = seeker, cones, cell, bins
        cone_key = tuple(c.generators.tobytes() for c in cones)
        self._cache = self._shared.setdefault((seeker, cone_key, cell, bins), {})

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


class SmMpcPlanner:
    """Chooses u_{i,k:k+h-1} maximising max_l J_l, eq. (27)."""

    def __init__(self, cones, seeker, dynamics, unexplored, params=MpcParams()):
        self.params = params.validate()
        self.cones, self.seeker, self.dynamics = cones, seeker, dynamics
        # margin: the footprint's reach at the paper's altitude; other altitudes clip (slower, same result)
        self.raster = UnexploredRaster(unexplored, params.cell, margin=reach(seeker, 100.0) + 10.0)
        self.templates = FootprintTemplates(seeker, cones, params.cell, params.heading_bins)
        self.orient = np.array([c.orientation for c in cones])
        self.levels = [tuple(float(v) * dynamics.input_bound for v in lv) for lv in params.input_levels]
        self._argmax = {}
        self._tree, self._root = {}, None         # the candidate tree of prepare()

    def seen_cells(self, state):
        """Keys cone * ncells + cell of the raster cells in F_{i,l}(state), all l."""
        r = self.raster
        i = int(math.floor((state.x - r.x0) / r.cell))
        j = int(math.floor((state.y - r.y0) / r.cell))
        keys, ext = self.templates.keys(state.heading, state.z, r.nx, r.nx * r.ny)
        if ext <= i < r.nx - ext and ext <= j < r.ny - ext:      # the usual case: no clipping
            return keys + (j * r.nx + i)
        di, dj, cone = self.templates.get(state.heading, state.z)
        ii, jj = i + di, j + dj
        ok = (ii >= 0) & (ii < r.nx) & (jj >= 0) & (jj < r.ny)
        return cone[ok] * (r.nx * r.ny) + jj[ok] * r.nx + ii[ok]

    def plan(self, state, unexplored, neighbour_plans=()):
        """Best input sequence. neighbour_plans: [(start_state, inputs)] of N^C_{i,k}."""
        flat = self.predicted_unexplored(unexplored, neighbour_plans)
        cones, points = self._farthest_points(flat.reshape(len(self.cones), -1))
        if not len(cones):
            return tuple(0.0 for _ in range(self.params.horizon))
        leaves = self.candidates(state, flat)
        best = self._best_leaf(leaves, cones, points)
        return tuple(float(u) for u in leaves[best][0])

    def predicted_unexplored(self, unexplored, neighbour_plans=()):
        """Xbar^P_{i,l,k+h+} as the flat raster: the Xbar_l minus the neighbours'
        predicted footprints F_{n,l}(x^{u,P}_{n,k+1..k+h}), eq. (24)."""
        self.raster.sync(unexplored)
        flat = self.raster.masks.copy().reshape(-1)
        for start, inputs in neighbour_plans:
            for s in rollout(start, inputs, self.dynamics):
                flat[self.seen_cells(s)] = False
        return flat

    def _farthest_points(self, flat_masks):
        """x*_l: the unexplored cell farthest along v^c_l, for every non-empty cone l.

        The raster only loses cells, so the argmax of the synced raster stays
        valid while its cell is unexplored; it is recomputed only when cleared."""
        cones, points = [], []
        r, base = self.raster, self.raster.masks
        for l in range(len(self.cones)):
            k = self._argmax.get(l)
            if k is None or not base[l, k]:
                idx = np.flatnonzero(base[l])
                k = idx[int(np.argmax(r.gx[idx] * self.orient[l, 0] + r.gy[idx] * self.orient[l, 1]))] if len(idx) else -1
                self._argmax[l] = k
            if k >= 0 and not flat_masks[l, k]:      # cleared by a neighbour's predicted footprint
                idx = np.flatnonzero(flat_masks[l])
                k = idx[int(np.argmax(r.gx[idx] * self.orient[l, 0] + r.gy[idx] * self.orient[l, 1]))] if len(idx) else -1
            if k >= 0:
                cones.append(l)
                points.append((r.gx[k], r.gy[k], 0.0))
        return np.array(cones, dtype=int), np.array(points, dtype=float).reshape(-1, 3)

    def candidates(self, state, flat):
        """(sequence, end state, areas) for every sequence of U_0 x ... x U_{h-1};
        areas[l] = phi(Xbar^P_l cap union_kappa F_{i,l}(x^P_{k+kappa})), the first
        term of eq. (27), with Xbar^P the flat raster ``flat``."""
        leaves, self._root = [], state
        if not self._live_near(state, flat):       # nothing to see: every area is 0
            self._unseen = None
            self._search(state, (), np.zeros(len(self.cones)), leaves)
            return leaves
        self._unseen = flat.copy()           # Xbar^P minus the cells seen along the prefix
        self._search(state, (), np.zeros(len(self.cones)), leaves)
        return leaves

    def _live_near(self, state, flat):
        """Is any cell of ``flat`` within reach of a footprint along the horizon?
        (The window: the footprint's reach at the highest altitude the horizon
        can reach, plus the distance it can fly, plus four cells for the snapping.)"""
        r, p, d = self.raster, self.params, self.dynamics
        travel = p.horizon * d.period * d.speed
        cells = int(math.ceil((reach(self.seeker, state.z + travel) + travel) / r.cell)) + 4
        i = int(math.floor((state.x - r.x0) / r.cell))
        j = int(math.floor((state.y - r.y0) / r.cell))
        grid = flat.reshape(len(self.cones), r.ny, r.nx)
        return bool(grid[:, max(j - cells, 0):max(j + cells + 1, 0), max(i - cells, 0):max(i + cells + 1, 0)].any())

    def prepare(self, state):
        """Expand the tree of candidate states from ``state`` and the raster cells
        each one's footprint sees, ahead of ``plan``: neither depends on the
        unexplored sets or on the neighbours' plans, so an agent does this while it
        waits for them (the plan chain of Sec. V then only scores). ``plan`` from
        the same state uses it; from any other it expands as it goes."""
        self._root = state
        self._expand_all(state, ())

    def _expand_all(self, state, prefix):
        children, _ = self._children(state, prefix, with_cells=True)
        if len(prefix) + 1 < self.params.horizon:
            for c, u in enumerate(self.levels[len(prefix)]):
                self._expand_all(children[c], prefix + (u,))

    def _children(self, state, prefix, with_cells):
        """(children states, their seen cells or None) of the node ``prefix`` of the
        tree rooted at ``_root``, remembered until the root changes."""
        if self._tree.get("root") is not self._root:
            self._tree = {"root": self._root}
        node = self._tree.get(prefix)
        if node is None:
            node = self._tree[prefix] = [[step(state, u, self.dynamics) for u in self.levels[len(prefix)]], None]
        if with_cells and node[1] is None:
            node[1] = [self.seen_cells(c) for c in node[0]]
        return node

    def _search(self, state, prefix, area, leaves):
        """Depth-first over U_0 x ... x U_{h-1}, collecting (sequence, end state,
        areas): ``area`` is phi of the cells of Xbar^P_l seen along the prefix (the
        union in eq. 27), per cone. The children of a node are scored together."""
        depth = len(prefix)
        levels, last = self.levels[depth], depth + 1 == self.params.horizon
        children, keys = self._children(state, prefix, with_cells=self._unseen is not None)
        if self._unseen is None:                   # nothing within reach: every area stays 0
            new, grown = [None] * len(levels), area + np.zeros((len(levels), len(self.cones)))
        else:
            new, grown = self._new_cells(keys, area, split=not last)
        for c, u in enumerate(levels):
            if last:
                leaves.append((prefix + (u,), children[c], grown[c]))
            elif new[c] is None:
                self._search(children[c], prefix + (u,), grown[c], leaves)
            else:
                self._unseen[new[c]] = False
                self._search(children[c], prefix + (u,), grown[c], leaves)
                self._unseen[new[c]] = True

    def _new_cells(self, keys, area, split=True):
        """Per state (its seen cells ``keys``): the cells its footprint sees that are
        still in ``_unseen`` (if ``split``), and ``area`` grown by their measure per cone."""
        ncell, count, n = self.raster.nx * self.raster.ny, len(self.cones), len(keys)
        cells = np.concatenate(keys)
        owner = np.repeat(np.arange(n), [len(k) for k in keys])
        fresh = self._unseen[cells]
        cells, owner = cells[fresh], owner[fresh]
        counts = np.bincount(owner * count + cells // ncell, minlength=n * count)
        grown = area + counts.reshape(n, count) * self.raster.cell ** 2
        if not split:
            return None, grown
        ends = np.cumsum(np.bincount(owner, minlength=n))
        return [cells[a:b] for a, b in zip(np.r_[0, ends[:-1]], ends)], grown

    def _best_leaf(self, leaves, cones, points):
        """Index of the sequence with the largest max_l J_l, eq. (27); the first on ties."""
        return int(np.argmax(self.scores(leaves, cones, points).max(axis=1)))

    def scores(self, leaves, cones, points):
        """J_l, eq. (27), per leaf (sequence, end state, areas) and per cone in ``cones``
        (x*_l in ``points``)."""
        p = self.params
        heading = np.array([s.heading for _, s, _ in leaves])
        bx, by, bz = fov_orientation(0.0, self.seeker)
        c, sn = np.cos(heading), np.sin(heading)
        vf = np.column_stack([c * bx - sn * by, sn * bx + c * by, np.full(len(leaves), bz)])
        aim = np.array([s.position for _, s, _ in leaves]) + p.lam * vf
        area = np.array([a for _, _, a in leaves])[:, cones]
        dist = np.linalg.norm(points[None, :, :] - aim[:, None, :], axis=2)
        return area - p.alpha1 * dist - p.alpha2 * (vf @ self.orient[cones].T)
