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
        self._combined = None                      # the authors' pieces last combined (kept alive: ids stay unique)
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
        if not self._dirty:
            return
        self._dirty = False
        pieces = np.stack([e.unexplored.pieces for e in self._authors()])        # (A, L, T)
        if self._combined is None:
            changed = np.ones(pieces.shape[1:], dtype=bool)
        else:
            changed = np.any(_ids(pieces) != _ids(self._combined), axis=0)
        rows, cols = np.nonzero(changed)
        if len(rows):
            self._combine(rows, cols, pieces[:, rows, cols])
        self._combined = pieces
        self._refresh_targets()

    def _combine(self, rows, cols, author_pieces):
        """Recompute Xbar_l and the planning sets at the (rows, cols) pieces."""
        boxes = self.tiling.boxes[cols]
        levels = [boxes.copy() for _ in range(self.f + 1)]          # R_0..R_f
        for k, mine in enumerate(author_pieces):
            if k == len(author_pieces) - 1:
                planning = _clean(shapely.intersection(levels[self.f], mine))
            active = ~shapely.equals_exact(mine, boxes, 0.0)          # a whole tile clears nothing there
            if not active.any():
                continue
            for m in range(self.f, -1, -1):
                cut = _clean(shapely.intersection(levels[m][active], mine[active]))
                levels[m][active] = cut if m == 0 else _clean(shapely.union(cut, levels[m - 1][active]))
        _store_changed(self._robust, rows, cols, levels[self.f])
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
        if mine is None:
            return self._region if union is None else self._tidy(union)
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
