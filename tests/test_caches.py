"""The speed caches give exactly what they stand for: a remembered fused piece
and the MPC's skipped raster equal the computation."""
import math

import numpy as np
import shapely

from uav_search_agent.model.dynamics import UavState
from uav_search_agent.estimation.estimator import SetMembershipEstimator
from uav_search_agent.model.seeker import ConeGeometry, SeekerParams
from test_mpc import planner_with


def test_fused_pieces_equal_the_computed_intersections():
    """Two UAVs that saw different ground: fusing (twice, the second time from the
    pieces its tiling remembers) gives exactly the pairwise intersections, computed
    here with plain shapely (no piece is over the vertex cap, so none is simplified)."""
    geometry, seeker = ConeGeometry(), SeekerParams()
    a, b = SetMembershipEstimator(8), SetMembershipEstimator(8)
    a.update(*geometry.cone_footprints(UavState(80.0, 120.0, heading=0.3), seeker), {})
    b.update(*geometry.cone_footprints(UavState(110.0, 100.0, heading=1.2), seeker), {})
    mine, theirs = a.unexplored.pieces.copy(), b.unexplored.pieces
    rows, cols = np.nonzero(~shapely.equals_exact(mine, theirs, 0.0))
    assert len(rows) > 10
    expected = [plain_intersection(p, q) for p, q in zip(mine[rows, cols], theirs[rows, cols])]
    assert max(shapely.get_num_coordinates(expected)) <= a.params.max_vertices
    remembered, sizes = a.tiling.intersections, []
    for _ in range(2):
        fused = a.unexplored.copy()
        fused.pieces[:] = mine
        fused.intersect(b.unexplored)
        assert list(shapely.to_wkb(fused.pieces[rows, cols])) == list(shapely.to_wkb(expected))
        sizes.append(len(remembered))
    assert 0 < sizes[0] <= len(rows) and sizes[1] == sizes[0]      # the second fusion computed nothing new
    assert b.tiling.intersections == {}                 # the cache is the tiling's own, not the process's


def plain_intersection(p, q):
    """p cap q in shapely's normal form, points and lines of measure zero dropped."""
    parts = [g for g in shapely.get_parts(shapely.get_parts(p.intersection(q)))
             if g.geom_type == "Polygon" and not g.is_empty]
    if not parts:
        return shapely.Polygon()
    return shapely.normalize(parts[0] if len(parts) == 1 else shapely.MultiPolygon(parts))


def test_candidates_skip_the_raster_only_when_nothing_is_in_reach():
    """One unexplored cell at growing distances: where some candidate footprint sees it
    the window test says so, and where the test skips the raster every area is 0,
    exactly what the full computation gives."""
    state, seen_at = UavState(150.0, 150.0, 100.0, heading=0.4), []
    for d in range(60, 200, 4):
        x, y = 150.0 + d * math.cos(0.4), 150.0 + d * math.sin(0.4)
        planner, sets = planner_with({l: shapely.box(x - 1, y - 1, x + 1, y + 1) for l in range(8)})
        flat = planner.predicted_unexplored(state, sets)
        live = planner._live_near(state, flat)
        got = planner.candidates(state, flat)
        planner._live_near = lambda *_: True                # the full computation
        full = planner.candidates(state, flat)
        assert live or not any(a.any() for _, _, a in full)
        assert [(s, e, a.tolist()) for s, e, a in got] == [(s, e, a.tolist()) for s, e, a in full]
        seen_at.append(live)
    assert True in seen_at and False in seen_at
