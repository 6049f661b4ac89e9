"""Distributed set-membership estimator of one UAV, paper Sec. III-IV.

Holds the target list L_i with set estimates X_{i,j} (shapely polygons) and
the unexplored sets Xbar_{i,l}, l = 1..L (exact, stored tiled: see tiles.py),
each X_T at first (model/area.py: the box estimator.region or a polygon in it).
The only approximation, ``polygons.outer_simplify``, only ever grows a set.

Invariant (DESIGN.md): for every true target t, either t is in L_i and
x_t is in X_{i,t}, or x_t is in Xbar_{i,l} for every cone l that satisfies
assumption (10) at x_t.
"""
from dataclasses import dataclass, field

import shapely
from shapely.geometry import box

from uav_search_agent.model.area import search_area
from uav_search_agent.model.polygons import EMPTY, outer_simplify, polygonal, within_previous
from uav_search_agent.model.tiles import TiledSets, Tiling
from uav_search_agent.model.uav_model import EstimatorParams


@dataclass
class Estimate:
    """What a UAV shares, atomically: its list with each X_{i,j}, and the Xbar_{i,l}."""

    targets: dict = field(default_factory=dict)      # target id -> polygon
    unexplored: TiledSets = None                     # Xbar_{i,l}, l = 1..L


class SetMembershipEstimator:
    def __init__(self, cone_count, params=EstimatorParams()):
        self.params = params.validate()
        self.cone_count = cone_count
        self.tiling = Tiling(params.region, params.tile_size)
        self._region = search_area(params)                          # X_T, holds every target
        self.unexplored = TiledSets.full(self.tiling, cone_count, self._region if params.search_area else None,
                                         max_vertices=params.max_vertices, tolerance=params.simplify_tolerance)
        self.targets = {}

    # --- measurements, Sec. IV-A -------------------------------------------------
    def measurement_box(self, measurement):
        """[y] = y - [w_i], eq. (5)."""
        (y1, y2), (w1, w2) = measurement, self.params.noise_bound
        return box(y1 - w1, y2 - w2, y1 + w1, y2 + w2)

    def update(self, fov, cone_fovs, detections):
        """Account for one observation.

        fov: F_i(x^u) on the ground; cone_fovs: [F_{i,l}]; detections: {j: y}.
        Cases 1-3 of Sec. IV-A, then eq. (17). A new target's set is
        F_i cap [y] cap Xbar_i, Xbar_i the union (12) taken before (17).
        """
        if len(cone_fovs) != self.cone_count:
            raise ValueError(f"expected {self.cone_count} cone footprints, got {len(cone_fovs)}")
        for j, y in sorted(detections.items()):
            meas = self._tidy(self.measurement_box(y).intersection(fov))
            if j in self.targets:                                   # case 1
                new, fallback = self._tidy(self.targets[j].intersection(meas), self.targets[j]), self.targets[j]
            else:                                                   # case 2
                new = self._tidy(self.unexplored.union_within(meas.bounds).intersection(meas))
                fallback = meas
            # An empty result can only come from rounding (the target lies in
            # every set intersected); keep a superset instead of losing it.
            self.targets[j] = fallback if new.is_empty else new
        # case 3: unchanged, eq. (16)
        self.unexplored.subtract(cone_fovs)                         # eq. (17)

    # --- communication, Sec. IV-B ------------------------------------------------
    def fuse(self, estimate):
        """Fuse one neighbour's atomic estimate: eqs. (19)-(20).

        Intersections only, so fusing is idempotent, commutative and
        associative; duplicated or reordered messages change nothing.
        """
        if len(estimate.unexplored) != self.cone_count:
            raise ValueError(f"expected {self.cone_count} unexplored sets, got {len(estimate.unexplored)}")
        for j, xj in sorted(estimate.targets.items()):
            mine = self.targets.get(j)
            if mine is None:
                self.targets[j] = xj
                continue
            if mine.equals_exact(xj, 0.0):         # sets are kept in normal form
                continue
            both = self._tidy(mine.intersection(xj), mine)
            self.targets[j] = both if not both.is_empty else mine    # rounding guard, as in update
        self.unexplored.intersect(estimate.unexplored)

    def snapshot(self):
        """The atomic estimate to broadcast (polygons are immutable; the tile array is copied)."""
        return Estimate(targets=dict(self.targets), unexplored=self.unexplored.copy())

    # --- measures, Sec. III-C ----------------------------------------------------
    def unexplored_area(self):
        """phi(Xbar_i), Xbar_i the union (12)."""
        return self.unexplored.union_area()

    def uncertainty(self):
        """Phi(X_i, Xbar_i), eq. (13), with phi = area."""
        return sum(x.area for x in self.targets.values()) + float(self.unexplored.areas().sum()) / self.cone_count

    def _tidy(self, geom, previous=None):
        """Polygonal part, sound outer simplification above the vertex cap, normal form.
        A simplified set is clipped to X_T (it may have grown past it; every target is
        in X_T), as receivers refuse sets outside the region, and kept inside
        ``previous``, the set ``geom`` was cut from (polygons.within_previous): a
        target's set only shrinks, as the unexplored sets do."""
        geom = polygonal(geom)
        if geom.is_empty:
            return EMPTY
        out = outer_simplify(geom, self.params.max_vertices, self.params.simplify_tolerance)
        if out is not geom:
            out = polygonal(out.intersection(self._region))
            if previous is not None:
                out = within_previous(out, previous, self.params.max_vertices)
        return shapely.normalize(out)
