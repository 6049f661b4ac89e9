"""The rounding guards only ever grow a set (DESIGN.md): on random inputs, a set
after outer simplification (polygons.outer_simplify, TiledSets._tidy,
SetMembershipEstimator._tidy) contains the exact set; an intersection that
rounding leaves empty keeps a superset (the estimator's fallback).

How each test was seen to fail (by breaking the code locally, then restoring):
- outer_simplify with its buffer removed (``grown = geom``): the covers check then
  refuses almost every simplification, and test_outer_simplify_... fails on the
  vertex reduction; with the buffer and the covers check both removed it fails on
  ``covers``. With only the covers check removed it passes: the buffer alone makes
  the result cover the set (the check is a second line of defence).
- TiledSets._tidy calling shapely.simplify (no growth) instead of outer_simplify:
  test_tiled_... fails on ``covers``; without the clip to the tile it fails on
  "every piece lies in its tile".
- the estimator's ``fallback if new.is_empty else new`` (update) and the ``both if
  not both.is_empty else mine`` (fuse) replaced by ``new`` / ``both``: the three
  edge-touching tests fail (the set comes out empty and loses the target).
- SetMembershipEstimator._tidy without the clip to X_T: the border test fails (a
  receiver rejects the whole estimate: "outside the region").
"""
import math

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, Polygon, box

from uav_search_agent.estimation.estimator import Estimate, EstimatorParams, SetMembershipEstimator
from uav_search_agent.model.polygons import EMPTY, inside, outer_simplify, vertex_count
from uav_search_agent.model.tiles import TiledSets, Tiling
from helpers import tiled

REGION = (0.0, 0.0, 300.0, 300.0)
TOL = 0.25


def star(rng, centre, radius, n):
    """A random star-shaped polygon of n vertices (a jagged boundary: many vertices)."""
    a = np.sort(rng.uniform(0, 2 * math.pi, n))
    r = radius * rng.uniform(0.6, 1.0, n)
    return Polygon(np.column_stack([centre[0] + r * np.cos(a), centre[1] + r * np.sin(a)]))


def random_set(rng):
    """A star, a star with a hole, or two disjoint stars (a MultiPolygon)."""
    kind = rng.integers(3)
    c = rng.uniform(60, 240, 2)
    s = star(rng, c, rng.uniform(10, 40), int(rng.integers(300, 700)))
    if kind == 1:
        s = s.difference(star(rng, c, 4.0, 60))
    elif kind == 2:
        s = shapely.union_all([s, star(rng, c + 90.0, 8.0, 300)])
    return shapely.make_valid(s) if not s.is_valid else s


def boundary_points(geom, step=0.05):
    """Points every ``step`` m along every ring of ``geom``: each lies in the closed set."""
    rings = shapely.get_rings(shapely.get_parts(geom))
    return np.vstack([shapely.get_coordinates(shapely.segmentize(r, step)) for r in rings])


@pytest.mark.parametrize("seed", range(12))
def test_outer_simplify_contains_the_exact_set_on_random_sets(seed):
    rng = np.random.default_rng(seed)
    g = random_set(rng)
    out = outer_simplify(g, 100, TOL)
    assert out.covers(g)
    pts = boundary_points(g)                    # an independent check of the same: points on g's boundary
    assert np.all(shapely.intersects_xy(out, pts[:, 0], pts[:, 1]))
    assert vertex_count(out) < vertex_count(g)  # it did simplify: the guard grows, it does not just refuse
    # and grows by little: the mitre buffer's corners reach mitre_limit x 2t = 4t out,
    # then simplification moves the boundary by up to t, so out lies within 5t of g
    # (0.05 m for buffer()'s inscribed arcs)
    assert g.buffer(5 * TOL + 0.05).covers(out)
    assert out.area - g.area <= 5 * TOL * g.length


@pytest.mark.parametrize("seed", range(6))
def test_tiled_sets_after_simplification_contain_the_exact_sets(seed):
    """Subtracting jagged footprints and intersecting with a jagged neighbour set, with
    a vertex cap of 24 per piece (so that pieces are simplified), against the plain
    shapely operations on untiled sets."""
    rng = np.random.default_rng(100 + seed)
    tiling = Tiling(REGION, 50.0)
    exact = [box(*REGION), random_set(rng)]
    sets = tiled(tiling, exact, max_vertices=24, tolerance=TOL)
    for _ in range(4):
        cut = [star(rng, rng.uniform(0, 300, 2), rng.uniform(10, 60), 200) for _ in exact]
        sets.subtract(cut)
        exact = [e.difference(c) for e, c in zip(exact, cut)]
    other = [random_set(rng), box(*REGION).difference(star(rng, (150, 150), 80, 300))]
    sets.intersect(tiled(tiling, other, max_vertices=24, tolerance=TOL))
    exact = [e.intersection(o) for e, o in zip(exact, other)]
    grown = 0.0
    for l, e in enumerate(exact):
        union = shapely.union_all(sets.pieces[l])
        assert e.difference(union).area < 1e-6                    # covers, up to GEOS noise
        # points on e's boundary (segmentize leaves them within 1e-13 of it) are in the pieces
        pts = shapely.points(boundary_points(e, 0.5))
        assert np.max(shapely.distance(union, pts)) < 1e-9
        grown += union.area - e.area
        for t, piece in enumerate(sets.pieces[l]):
            assert piece.is_empty or tiling.boxes[t].covers(piece), "every piece lies in its tile"
    assert grown > 1.0                                             # some piece was simplified (grown)


def test_estimator_target_sets_after_simplification_contain_the_exact_intersection():
    rng = np.random.default_rng(7)
    est = SetMembershipEstimator(8, EstimatorParams(max_vertices=40))
    for j in range(5):
        a, b = star(rng, (150, 150), 20, 400), star(rng, (152, 149), 20, 400)
        est.targets[j] = a
        est.fuse(Estimate({j: b}, TiledSets.full(est.tiling, 8)))
        exact = a.intersection(b)
        assert exact.difference(est.targets[j]).area < 1e-6        # covers, up to GEOS noise
        assert inside(est.targets[j], a)                           # and stays inside the UAV's own
        assert vertex_count(est.targets[j]) < vertex_count(exact)


def test_a_simplified_target_set_at_the_border_stays_in_the_region_and_is_accepted():
    """A 400-vertex set on the corner of X_T, simplified: grown by up to 2 t it would stick
    out of X_T, and every receiver rejects a set outside the region (the whole estimate
    with it). Clipped to X_T it stays sound: every true target lies in X_T."""
    from uav_search_agent.estimation.stream import EstimateStream
    from uav_search_agent.ros.estimate_messages import estimate_msg
    xs = np.linspace(0, 8, 401)
    saw = Polygon([(0, 0), (8, 0)] + [(x, 5.0 + 0.05 * (k % 2)) for k, x in enumerate(xs)][::-1])
    est = SetMembershipEstimator(8)
    est.targets[3] = box(0, 0, 9, 9)
    est.fuse(Estimate({3: saw}, TiledSets.full(est.tiling, 8)))
    got = est.targets[3]
    assert got.covers(saw) and vertex_count(got) < vertex_count(saw)
    assert box(*REGION).covers(got)
    back, whole = EstimateStream(est.params, 8).receive(1, estimate_msg(1, 0, est.snapshot()))
    assert whole
    assert back.targets[3].equals_exact(got, 0.0)


# --- the empty-intersection fallback, by hand ----------------------------------------------
# Two closed sets that touch along an edge meet in a segment; the polygonal part of that
# is empty. A true target on the edge is in both, so an empty result must not be kept.

def test_fuse_keeps_a_superset_when_the_intersection_is_only_an_edge():
    est = SetMembershipEstimator(8)
    est.targets[1] = box(10, 10, 11, 11)
    est.fuse(Estimate({1: box(11, 10, 12, 11)}, TiledSets.full(est.tiling, 8)))
    assert est.targets[1].covers(Point(11, 10.5))          # on both sets' shared edge
    assert est.targets[1].equals(box(10, 10, 11, 11))      # the previous, larger set


def test_update_of_a_known_target_keeps_a_superset_when_the_measurement_only_touches_it():
    est = SetMembershipEstimator(8)
    est.targets[7] = box(10, 10, 11, 11)
    # [y] = (16, 10.5) +- 5 = [11, 21] x [5.5, 15.5]: it meets X_7 on the segment x = 11
    est.update(box(*REGION), [EMPTY] * 8, {7: (16.0, 10.5)})
    assert est.targets[7].covers(Point(11, 10.5))
    assert est.targets[7].equals(box(10, 10, 11, 11))


def test_update_of_a_new_target_keeps_the_measurement_when_xbar_only_touches_it():
    est = SetMembershipEstimator(8)
    est.unexplored.pieces[:] = tiled(est.tiling, [box(25, 15, 30, 25)] * 8).pieces
    # [y] = [15, 25]^2 meets Xbar_i = [25, 30] x [15, 25] on the segment x = 25
    est.update(box(*REGION), [EMPTY] * 8, {5: (20.0, 20.0)})
    assert est.targets[5].covers(Point(25, 20))
    assert est.targets[5].equals(box(15, 15, 25, 25))
