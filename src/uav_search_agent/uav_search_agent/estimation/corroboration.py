"""Corroborated estimation, ROS-free: the estimator of a UAV that tolerates up to
f = ``estimator.byzantine_tolerance`` UAVs lying with their own keys (issue 18;
the proofs: docs/model.md, "Byzantine tolerance").

A UAV keeps
- its own-only record ``own``: a SetMembershipEstimator that only ``update``s with
  its own observations (Ybar_{i,l} = X_T minus its own cone footprints; its target
  sets from its own measurements). This is what it shares as its record;
- per other author a, ``heard[a]``: the intersection of every record of a heard
  (it only ``fuse``s a's records: an honest a's record is a valid estimate at
  every step, so their intersection is one too);
- its robust sets, what it uses and shares as its estimate (``unexplored``,
  ``targets``):
    Xbar_l = {p : #authors a with p outside Ybar_{a,l} <= f}
  (an author never heard clears nothing), and for a target j listed by the
  others O_j (and by itself or not)
    X_j = X_{i,j} cap U_j   (listed by itself)    or   U_j   (not),
    U_j = union over S subset O_j, |S| = min(f, |O_j|), of cap_{a in O_j minus S} X_{a,j},
  an empty intersection being X_T (all of O_j may lie).
Shared estimates of others are not fused (``fuse`` ignores them): nobody can
tell who made them. Both robust sets are recomputed lazily, only for the
(cone, tile) pieces and targets whose inputs changed.

Xbar_l per tile by the recurrence over the authors a_1..a_n (R_m: the points
cleared by at most m of the authors so far; R_m = tile at first, R_{-1} = empty):
    R_m := (R_m cap Ybar_{a,l}) union R_{m-1},   m = f, ..., 0,
and Xbar_l = R_f. Taking the UAV itself last also gives what its own flying
would still clear, ``planning_sets`` = R_f(others) cap Ybar_{i,l} = Xbar_l cap
Ybar_{i,l}: the planners' unexplored sets, so that ground is flown until f + 1
UAVs have seen it.
"""
from itertools import combinations

import numpy as np
import shapely

from uav_search_agent.estimation.estimator import SetMembershipEstimator
from uav_search_agent.model.polygons import polygonal


class CorroboratedEstimator(SetMembershipEstimator):
    """The estimator interface (update, fuse, snapshot, targets, unexplored, ...)
    over robust sets; ``fuse_record(author, estimate)`` takes an author's record."""

    def __init__(self, cone_count, params, uav_id, fleet):
        super().__init__(cone_count, params)
        self.f = params.byzantine_tolerance
        self.uav_id = uav_id
        self.own = SetMembershipEstimator(cone_count, params)
        self.heard = {a: SetMembershipEstimator(cone_count, params) for a in sorted(fleet) if a != uav_id}
        self.planning = self._robust.copy()        # Xbar_l cap Ybar_{i,l}
        self.ignored_estimates = 0
        self._others = self._mine = None           # the authors' pieces last combined
        self._x_t = self._robust.pieces.copy()    # X_T cap tile_t, per (l, t)
        self._levels = np.tile(self.tiling.boxes, (self.f + 1, cone_count, 1))   # R_0..R_f over the others
        self._whole = np.ones(self._levels.shape, dtype=bool)               # R_m still the whole tile
        self._target_inputs = {}                   # j -> (ids of the sets combined, result, the sets)
        self._dirty = True                         # an author's sets changed since the last refresh

    # --- the robust sets, refreshed when read ------------------------------------
    @property
    def unexplored(self):
        self._refresh()
        return self._robust

    @unexplored.setter
    def unexplored(self, sets):                    # SetMembershipEstimator.__init__: X_T
        self._robust = sets

    @property
    def targets(self):
        self._refresh()
        return self._targets

    @targets.setter
    def targets(self, sets):
        self._targets = sets

    @property
    def planning_sets(self):
        """Xbar_{i,l} cap Ybar_{i,l}: what this UAV's own flying would still clear."""
        self._refresh()
        return self.planning

    # --- inputs ---------------------------------------------------------------------
    def update(self, fov, cone_fovs, detections):
        """Own observation: into the own-only record only (Sec. IV-A)."""
        self.own.update(fov, cone_fovs, detections)
        self._dirty = True

    def fuse(self, estimate):
        """A neighbour's shared estimate: not fused (unverifiable), only counted."""
        self.ignored_estimates += 1

    def fuse_record(self, author, estimate):
        """Author ``author``'s record (its own-only sets): into heard[author]; another's id is ignored."""
        if author in self.heard:
            self.heard[author].fuse(estimate)
            self._dirty = True

    def record(self):
        """The own-only record to share (Estimate)."""
        return self.own.snapshot()

    # --- combination ----------------------------------------------------------------
    def _authors(self):
        """Every author's estimator, the others in id order, this UAV last."""
        return list(self.heard.values()) + [self.own]

    def _refresh(self):
        """Recompute what changed: the others' levels R_m where another author's piece
        changed, then Xbar and the planning sets where any author's did."""
        if not self._dirty:
            return
        self._dirty = False
        shape = self.own.unexplored.pieces.shape
        others = np.stack([e.unexplored.pieces for e in self.heard.values()] or [np.empty((0,) + shape, dtype=object)])
        mine = self.own.unexplored.pieces.copy()
        if self._others is None:
            others_changed = mine_changed = np.ones(shape, dtype=bool)
        else:
            others_changed = np.any(_ids(others) != _ids(self._others), axis=0)
            mine_changed = _ids(mine) != _ids(self._mine)
        rows, cols = np.nonzero(others_changed)
        if len(rows):
            self._add_others(rows, cols, others[:, rows, cols])
        rows, cols = np.nonzero(others_changed | mine_changed)
        if len(rows):
            self._add_own(rows, cols, mine[rows, cols])
        self._others, self._mine = others, mine          # kept alive: their ids stay unique
        self._refresh_targets()

    def _add_others(self, rows, cols, author_pieces):
        """R_m over the other authors at the (rows, cols) pieces, from R_m = tile. ``whole``
        marks an R_m still the whole tile (then R_m cap Y = Y; R_{m-1} whole: R_m stays whole)."""
        boxes = self.tiling.boxes[cols]
        levels, whole = np.tile(boxes, (self.f + 1, 1)), np.ones((self.f + 1, len(cols)), dtype=bool)
        for y in author_pieces:
            active = ~shapely.equals_exact(y, boxes, 0.0)          # a whole tile clears nothing there
            for m in range(self.f, -1, -1):
                idx = np.flatnonzero(active & ~whole[m - 1]) if m else np.flatnonzero(active)
                levels[m, idx] = self._level(levels[m, idx], whole[m, idx], y[idx], levels[m - 1, idx] if m else None)
                whole[m, idx] = False
        self._levels[:, rows, cols], self._whole[:, rows, cols] = levels, whole

    @staticmethod
    def _level(level, whole, y, below):
        """(R_m cap Y) union R_{m-1} (R_{m-1} None: m = 0), R_m whole where ``whole``."""
        cut = np.empty(len(y), dtype=object)
        cut[whole] = y[whole]
        cut[~whole] = _clean(shapely.intersection(level[~whole], y[~whole]))
        return cut if below is None else _clean(shapely.union(cut, below))

    def _add_own(self, rows, cols, mine):
        """This UAV's pieces last: planning = R_f cap Ybar_i, Xbar = planning union R_{f-1}."""
        levels, whole = self._levels[:, rows, cols], self._whole[:, rows, cols]
        planning = _clean(shapely.intersection(levels[self.f], mine))
        robust = _clean(shapely.union(planning, levels[self.f - 1]))
        nobody = whole[self.f - 1]                  # fewer than f others cleared anything: nothing explored
        robust[nobody] = self._x_t[rows[nobody], cols[nobody]]
        _store_changed(self._robust, rows, cols, robust)
        _store_changed(self.planning, rows, cols, planning)

    def _refresh_targets(self):
        """X_j for every target any author lists (module docstring), recomputed
        only for the targets whose sets changed."""
        listed = sorted(set().union(*(e.targets for e in self._authors())))
        out = {}
        for j in listed:
            others = [e.targets[j] for e in self.heard.values() if j in e.targets]
            mine = self.own.targets.get(j)
            key = tuple(map(id, others + [mine]))
            known = self._target_inputs.get(j)
            if known is None or known[0] != key:
                known = self._target_inputs[j] = (key, self._robust_target(mine, others), others + [mine])
            out[j] = known[1]
        self._targets = out

    def _robust_target(self, mine, others):
        kept = len(others) - min(self.f, len(others))
        union = None
        if kept:
            union = shapely.union_all([shapely.intersection_all(list(c)) for c in combinations(others, kept)])
        if mine is None:            # an empty union can only be rounding (an honest author's set holds the target)
            union = None if union is None else self._tidy(union)
            return self._region if union is None or union.is_empty else union
        if union is None:
            return mine
        both = self._tidy(mine.intersection(union), mine)
        return both if not both.is_empty else mine         # rounding guard, as in fuse


def _ids(pieces):
    return np.fromiter(map(id, pieces.ravel()), dtype=np.int64, count=pieces.size).reshape(pieces.shape)


def _clean(geoms):
    """The polygonal part of each geometry (overlays may add points and lines)."""
    geoms = np.asarray(geoms, dtype=object)
    odd = np.flatnonzero(~np.isin(shapely.get_type_id(geoms), (3, 6)))
    for k in odd:
        geoms[k] = polygonal(geoms[k])
    return geoms


def _store_changed(sets, rows, cols, results):
    """Store results at (rows, cols) of ``sets`` (tidied), keeping the old piece
    object wherever the new one is equal to it (its identity says "unchanged")."""
    old = sets.pieces[rows, cols].copy()
    sets.store(rows, cols, results)
    same = shapely.equals_exact(sets.pieces[rows, cols], old, 0.0)
    sets.pieces[rows[same], cols[same]] = old[same]
