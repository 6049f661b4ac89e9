"""The speed caches give exactly what they stand for: a remembered dynamics step,
a remembered fused piece and the MPC's skipped raster all equal the computation."""
import math
import struct

import numpy as np
import shapely

from uav_search_agent.model import dynamics
from uav_search_agent.model import tiles
from uav_search_agent.model.dynamics import DynamicsParams, UavState
from uav_search_agent.estimation.estimator import SetMembershipEstimator
from uav_search_agent.model.seeker import ConeGeometry, SeekerParams
from test_mpc import planner_with


def test_remembered_step_is_the_computed_one_bit_for_bit():
    """Signed zeros are different keys; every returned state equals a fresh computation."""
    p, rng = DynamicsParams(), np.random.default_rng(5)
    states = [UavState(*rng.uniform(0, 300, 2), 100.0, 0.0, h, r, 0.0)
              for h in (0.0, -0.0, 1.0) for r in (0.0, -0.0, 0.2)]
    for s in states * 2:
        for u in (-0.15, 0.0, -0.0, 0.1):
            assert bits(dynamics.step(s, u, p)) == bits(dynamics._step(s, u, p))


def bits(state):
    return struct.pack("<7d", *vars(state).values())


def test_fused_pieces_equal_the_computed_intersections():
    """Two UAVs that saw different ground: fusing (twice, the second time from the
    remembered pieces) gives exactly the tidied pairwise intersections."""
    geometry, seeker = ConeGeometry(), SeekerParams()
    a, b = SetMembershipEstimator(8), SetMembershipEstimator(8)
    a.update(*geometry.cone_footprints(UavState(80.0, 120.0, heading=0.3), seeker), {})
    b.update(*geometry.cone_footprints(UavState(110.0, 100.0, heading=1.2), seeker), {})
    mine, theirs = a.unexplored.pieces.copy(), b.unexplored.pieces
    rows, cols = np.nonzero(~shapely.equals_exact(mine, theirs, 0.0))
    assert len(rows) > 10
    expected = a.unexplored._tidy(shapely.intersection(mine[rows, cols], theirs[rows, cols]), cols)
    for _ in range(2):
        fused = a.unexplored.copy()
        fused.pieces[:] = mine
        fused.intersect(b.unexplored)
        assert list(shapely.to_wkb(fused.pieces[rows, cols])) == list(shapely.to_wkb(expected))
        assert len(tiles._INTERSECTIONS) > 0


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
