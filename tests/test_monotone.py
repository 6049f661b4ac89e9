"""Sets only shrink, whatever the links do (#17 item 7): under loss, delay and
duplication, every UAV's Xbar_{i,l}(k+1) lies inside Xbar_{i,l}(k), piece by
piece, at every step (up to float rounding: polygons.AREA_TOLERANCE, 1e-6 m^2). Before
polygons.within_previous, an outer-simplified fused piece could stick out of the
UAV's own previous piece (seeds 109 and 111 below: slivers of 52-67 m^2).

Seen to fail: with TiledSets._tidy taking the simplified piece as it is
(``within_previous`` returning ``simplified``), seeds 109 and 111 fail.
"""
import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon, box

from uav_search_agent.model.polygons import inside, outer_simplify, vertex_count, within_previous
from uav_search_tools.runner import Mission, MissionParams
from uav_search_world.link_faults import LinkFaultParams
from uav_search_world.scenario import ScenarioParams, generate

from test_invariant import check, start_near_targets

FAULTY_SEEDS = (109, 111, 112)


def faulty_mission(seed, duration=15.0):
    """3 UAVs near targets; 30% loss, delays up to 2 steps, half the copies duplicated."""
    scen = start_near_targets(generate(seed, ScenarioParams(uav_count=3)), np.random.default_rng(seed))
    link = LinkFaultParams(loss=0.3, max_delay=2, duplication=0.5, seed=seed)
    return Mission(scen, MissionParams(duration=duration, planner="mpc" if seed % 2 else "lawnmower", link=link))


def grown_pieces(now, before):
    """(uav, cone, tile, m^2) of every piece of Xbar_{i,l}(k+1) not inside its Xbar_{i,l}(k) piece."""
    out = []
    for i in sorted(now):
        for l, t in zip(*np.nonzero(~inside(now[i], before[i]))):
            out.append((i, int(l) + 1, int(t), float(shapely.difference(now[i][l, t], before[i][l, t]).area)))
    return out


@pytest.mark.parametrize("seed", FAULTY_SEEDS)
def test_unexplored_sets_only_shrink_under_link_faults(seed):
    m = faulty_mission(seed)
    before = None
    for _ in range(m.steps):
        record = m.step()
        assert check(m, "after fusion") == []
        now = {i: a.estimator.unexplored.pieces.copy() for i, a in m.agents.items()}
        if before is not None:
            assert grown_pieces(now, before) == [], f"step {record['step']}"
        before = now
    late = sum(a.late_fused for a in m.agent_steps.values())
    assert m.estimate_links.counts["duplicated"] > 0 and late > 0, "the links must have delayed and duplicated"


def jagged(n=400, r=20.0, cx=25.0, cy=25.0):
    """A star-ish polygon with n vertices: over any small vertex cap."""
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    rr = r + 0.3 * np.sin(17 * a) + 0.2 * (np.arange(n) % 2)
    return Polygon(np.column_stack([cx + rr * np.cos(a), cy + rr * np.sin(a)]))


def test_within_previous_keeps_the_piece_inside_its_previous_piece():
    """previous cap theirs, simplified: sticks out of previous; the kept piece does not,
    still contains the exact intersection and fits the cap."""
    previous = box(0, 0, 50, 30)                        # the UAV's own piece (4 vertices)
    exact = previous.intersection(jagged())             # its edge y = 30 is previous's
    simplified = outer_simplify(exact, 100, 0.25)
    assert vertex_count(exact) > 100 and not inside(simplified, previous)
    kept = within_previous(simplified, previous, 100)
    assert inside(kept, previous) and kept.covers(exact.buffer(-1e-9)) and vertex_count(kept) <= 100
    assert abs(kept.area - exact.area) < simplified.area - exact.area     # it keeps most of the gain


def test_within_previous_falls_back_to_the_previous_piece_over_the_cap():
    previous, simplified = jagged(300), jagged(300, r=21.0)
    assert within_previous(simplified, previous, 250) is previous          # the clip has > 250 vertices
    inner = jagged(300, r=15.0)
    assert within_previous(inner, previous, 250) is inner                  # already inside: taken as it is


def test_a_fused_target_set_stays_inside_the_uavs_own():
    """The estimator's target sets get the same rule: fusing a neighbour's X_{j,t} into a
    box-edged X_{i,t} over the vertex cap never sticks out of X_{i,t}."""
    from uav_search_agent.estimation.estimator import Estimate, SetMembershipEstimator
    from uav_search_agent.model.uav_model import EstimatorParams
    from helpers import tiled
    est = SetMembershipEstimator(8, EstimatorParams(max_vertices=100))
    mine = box(0, 0, 50, 30)
    est.targets[1] = mine
    neighbour = Estimate(targets={1: jagged()}, unexplored=tiled(est.tiling, [box(0, 0, 300, 300)] * 8))
    est.fuse(neighbour)
    exact = mine.intersection(jagged())
    assert not inside(outer_simplify(exact, 100, 0.25), mine)              # what was kept before
    assert inside(est.targets[1], mine) and est.targets[1].covers(exact.buffer(-1e-9))
