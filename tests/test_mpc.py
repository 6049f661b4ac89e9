"""SM-MPC: the score's raster follows the exact sets, and the planner's choices."""
import math

import numpy as np
import pytest
import shapely
from shapely.geometry import box

from uav_search_agent.agent import Agent, AgentParams
from uav_search_agent.model.dynamics import UavState
from uav_search_agent.planning.mpc import Leaf
from uav_search_agent.planning.raster import UnexploredRaster
from uav_search_agent.model.polygons import EMPTY
from uav_search_agent.model.seeker import ConeGeometry, SeekerParams
from uav_search_tools.runner import Mission, MissionParams, paper_scenario


def test_incremental_raster_equals_a_fresh_one():
    """After observations and fusions (pieces replaced many times), the raster the
    planner keeps in step equals one built from scratch from the exact sets."""
    m = Mission(paper_scenario(21), MissionParams(duration=30.0, check_invariant=False))
    for _ in range(m.steps):
        m.step()
    for a in m.agents.values():
        kept = a.planner.raster
        kept.sync(a.estimator.unexplored)
        fresh = UnexploredRaster(a.estimator.unexplored, kept.cell, margin=(kept.margin - 1) * kept.cell)
        assert np.array_equal(kept.masks, fresh.masks)
        assert kept.masks.any() and not kept.masks.all()


def test_planner_turns_toward_unexplored_ground():
    """A UAV at the west edge heading north, everything explored but a patch to its
    east: the chosen first input turns it right (negative yaw acceleration)."""
    agent = Agent(1, AgentParams())
    sets = agent.estimator.unexplored
    sets.pieces[:] = shapely.normalize(shapely.intersection(sets.pieces, shapely.box(60, 150, 120, 250)))
    agent.state = UavState(20.0, 150.0, 100.0, heading=math.pi / 2)
    seq = agent.plan()
    assert len(seq) == 2 and seq[0] < 0


# --- eqs. (24) and (27) on hand-made sets -------------------------------------------------
# The score's raster has 2.5 m cells whose centres are at 1.25 + 2.5 k on both axes.

ME = UavState(100.0, 150.0, 100.0, heading=0.0)        # UAV 2, flying east
WEST_LOW = 2                                            # cone 3 (index 2): seen from the west, v = (-sqrt .6, 0, sqrt .4)


def planner_with(sets_by_cone):
    """UAV 2's planner, its Xbar_l = the given sets (all others empty)."""
    agent = Agent(2, AgentParams())
    sets = agent.estimator.unexplored
    sets.pieces[:] = EMPTY
    for l, g in sets_by_cone.items():
        sets.pieces[l] = shapely.normalize(shapely.intersection(sets.tiling.boxes, g))
    return agent.planner, sets


def test_neighbour_plan_removes_what_it_will_see_eq24():
    """The only unexplored patch, [170,180] x [145,155] in cone 3 (16 cells, 100 m^2), lies
    55-80 m ahead of UAV 2 and 55-80 m ahead, 15-25 m to the right, of UAV 1 flying east
    from (100, 170): UAV 1 sees it through cone 3 at k+1 and k+2 (elevation 51-62 deg,
    below the 60-67.8 deg low/high boundary). Without UAV 1's plan every sequence of
    UAV 2 scores the patch's 100 m^2; with it nothing is left: areas 0, no x*_l, and
    plan() returns the zero input."""
    planner, sets = planner_with({WEST_LOW: box(170, 145, 180, 155)})
    alone = planner.predicted_unexplored(ME, sets)
    assert alone.sum() == 16
    assert all(leaf.areas[WEST_LOW] == leaf.areas.sum() == 100.0 for leaf in planner.candidates(ME, alone))
    neighbour = [(UavState(100.0, 170.0, 100.0, heading=0.0), (0.0, 0.0))]
    after = planner.predicted_unexplored(ME, sets, neighbour)
    assert after.sum() == 0
    assert all(leaf.areas.sum() == 0.0 for leaf in planner.candidates(ME, after))
    assert len(planner._farthest_points(after.reshape(8, -1))[0]) == 0
    assert planner.plan(ME, sets, neighbour) == (0.0, 0.0)
    assert sets.areas()[WEST_LOW] == pytest.approx(100.0)       # (24) is a prediction: Xbar itself is kept


def test_neighbour_plan_removes_only_the_cone_it_sees_through_eq24():
    """The patch in cones 3 and 7 (index 6, west high). UAV 1 flying east from (168, 150) is
    at x = 176.3 and 184.6 at k+1, k+2: what it sees of the patch is at most 4 m ahead of
    it, from almost overhead (elevation > 85 deg), through the high cones only. F_{n,l} is
    per cone: cone 7 loses those cells, cone 3 keeps all 16."""
    patch = box(170, 145, 180, 155)
    planner, sets = planner_with({WEST_LOW: patch, 6: patch})
    neighbour = [(UavState(168.0, 150.0, 100.0, heading=0.0), (0.0, 0.0))]
    after = planner.predicted_unexplored(ME, sets, neighbour).reshape(8, -1)
    assert after[WEST_LOW].sum() == 16
    assert 0 < after[6].sum() < 16


def test_neighbour_footprints_are_the_predicted_ones_eq24():
    """(24) removes F_{n,l}(x^P_{n,k+1..k+h}), not the footprint at k. The cell
    [192.5,195]x[147.5,150] is at (93.75, 48.75) from UAV 1 at (100, 100) heading east:
    inside its footprint's far left corner at k (left edge at y = 38.27 + 0.1585 x = 53.1
    there, far edge 100 m ahead), seen through cone 3 (x_n - x = (-93.75, -48.75, 100):
    azimuth 207 deg, elevation 44 deg). Flying straight, UAV 1 still sees it at k+1 (8.3 m
    further east): removed. Turning right at the yaw-rate bound (0.3 rad/s, heading
    -0.15 then -0.3 rad), the far left corner swings about 15 m south at k+1: the cell is
    outside both predicted footprints and stays in Xbar^P."""
    cell = box(192.5, 147.5, 195, 150)
    planner, sets = planner_with({WEST_LOW: cell})
    straight = UavState(100.0, 100.0, 100.0, heading=0.0)
    turning = UavState(100.0, 100.0, 100.0, heading=0.0, yaw_rate=-0.3)
    geometry, seeker = ConeGeometry(), SeekerParams()
    for s in (straight, turning):                                    # both see it at k
        assert geometry.cone_footprints(s, seeker)[1][WEST_LOW].covers(cell)
    u = -planner.dynamics.input_bound
    assert planner.predicted_unexplored(ME, sets, [(straight, (u, u))]).sum() == 0
    assert planner.predicted_unexplored(ME, sets, [(turning, (u, u))]).sum() == 1
    # and it removes what is seen at k+h only: the cell [210,212.5]x[100,102.5], 111.25 m
    # straight ahead of UAV 1 (cone 3, elevation 42 deg), is beyond the far edge (100 m
    # ahead) at k and k+1 (x = 208.3) and inside it at k+2 (x = 216.6)
    planner, sets = planner_with({WEST_LOW: box(210, 100, 212.5, 102.5)})
    assert not geometry.cone_footprints(straight, seeker)[1][WEST_LOW].intersects(box(210, 100, 212.5, 102.5))
    assert planner.predicted_unexplored(ME, sets, [(straight, (0.0,))]).sum() == 1
    assert planner.predicted_unexplored(ME, sets, [(straight, (0.0, 0.0))]).sum() == 0


def test_aim_point_and_turn_follow_the_neighbours_prediction_eq24_27():
    """Cone 3 holds P1 = [170,180]x[145,155] plus the cell [167.5,170]x[150,152.5] (17 cells,
    106.25 m^2, all ahead of UAV 2), and P2 = the cell [250,252.5]x[20,22.5] far to the
    south-east, out of reach. x*_3 = argmax x . v_3 = the westmost cell centre.
    Without UAV 1's plan: x*_3 = (168.75, 151.25), every sequence sees 106.25 m^2.
    With it (P1 predicted seen): x*_3 = (251.25, 21.25), no area term is left, and the
    score is -alpha1 |x* - aim| - alpha2 v^F . v_3: a right turn brings the aim point
    x + 100 v^F toward P2 (about 0.002 per m, a few m), and costs at most
    alpha2 * 0.296 (1 - cos 0.08) = 0.001 in orientation, so the hardest right turn wins."""
    p1 = shapely.union_all([box(170, 145, 180, 155), box(167.5, 150, 170, 152.5)])
    planner, sets = planner_with({WEST_LOW: shapely.union_all([p1, box(250, 20, 252.5, 22.5)])})
    alone = planner.predicted_unexplored(ME, sets)
    cones, points = planner._farthest_points(alone.reshape(8, -1))
    assert list(cones) == [WEST_LOW] and points.tolist() == [[168.75, 151.25, 0.0]]
    assert all(leaf.areas[WEST_LOW] == 106.25 for leaf in planner.candidates(ME, alone))
    neighbour = [(UavState(100.0, 170.0, 100.0, heading=0.0), (0.0, 0.0))]
    after = planner.predicted_unexplored(ME, sets, neighbour)
    cones, points = planner._farthest_points(after.reshape(8, -1))
    assert list(cones) == [WEST_LOW] and points.tolist() == [[251.25, 21.25, 0.0]]
    low = -planner.dynamics.input_bound
    assert planner.plan(ME, sets, neighbour) == (low, low)
    assert planner.plan(ME, sets)[0] > low


def test_farthest_points_along_the_cone_orientations_eq27():
    """x*_l = argmax over Xbar^P_l of x . v^c_l (on cell centres).
    Cones 3 and 7 (west, v_x < 0, v_y = 0): [200,210]x[40,50] plus the cell
    [195,197.5]x[45,47.5] sticking out west -> its centre (196.25, 46.25), the only one with x < 200.
    Cone 2 (north, v_y > 0, v_x = 0): [100,110]^2 plus the cell [105,107.5]x[110,112.5]
    sticking out north -> (106.25, 111.25). Empty cones have no x*."""
    west = shapely.union_all([box(200, 40, 210, 50), box(195, 45, 197.5, 47.5)])
    north = shapely.union_all([box(100, 100, 110, 110), box(105, 110, 107.5, 112.5)])
    planner, sets = planner_with({1: north, 2: west, 6: west})
    cones, points = planner._farthest_points(planner.predicted_unexplored(ME, sets).reshape(8, -1))
    assert list(cones) == [1, 2, 6]
    assert points.tolist() == [[106.25, 111.25, 0.0], [196.25, 46.25, 0.0], [196.25, 46.25, 0.0]]


def test_score_by_hand_eq27():
    """J_l = area_l - alpha1 |x*_l - (x + lambda v^F)| - alpha2 v^F . v^c_l, alpha1 = 0.002,
    alpha2 = 1, lambda = 100.
    v^F at heading 0 is the seeker axis (the four corners are symmetric about it):
    (cos 3pi/8, 0, -sin 3pi/8) = (0.3826834, 0, -0.9238795).
    Leaf A ends at (100, 100, 100), heading 0: aim = (138.26834, 100, 7.61205).
      cone 3, x* = (196.25, 46.25, 0), area 12.5:
        |x* - aim| = |(57.98166, -53.75, -7.61205)| = sqrt(3361.873 + 2889.063 + 57.943) = 79.42845
        v^F . v_3 = 0.3826834 (-0.7745967) + (-0.9238795) 0.6324555 = -0.8807377
        J = 12.5 - 0.1588569 + 0.8807377 = 13.2218808
      cone 2, x* = (106.25, 111.25, 0), area 0:
        |(-32.01834, 11.25, -7.61205)| = sqrt(1025.174 + 126.5625 + 57.943) = 34.78046
        v^F . v_2 = -0.9238795 * 0.6324555 = -0.5843122;  J = -0.0695609 + 0.5843122 = 0.5147513
    Leaf B ends at the same point, heading pi: v^F = (-0.3826834, 0, -0.9238795), aim = (61.73166, 100, 7.61205).
      cone 3: |(134.51834, -53.75, -7.61205)| = 145.05927; v^F . v_3 = 0.2964255 - 0.5843122 = -0.2878867
        J = 12.5 - 0.2901185 + 0.2878867 = 12.4977682
      cone 2: |(44.51834, 11.25, -7.61205)| = 46.54448; J = -0.0930890 + 0.5843122 = 0.4912232
    The best is leaf A (13.22 > 12.50)."""
    planner, _ = planner_with({})
    cones = np.array([1, 2])
    points = np.array([[106.25, 111.25, 0.0], [196.25, 46.25, 0.0]])
    area = np.zeros(8)
    area[2] = 12.5
    leaves = [Leaf((0.0, 0.0), UavState(100.0, 100.0, 100.0, heading=0.0), area),
              Leaf((0.15, 0.15), UavState(100.0, 100.0, 100.0, heading=math.pi), area)]
    j = planner.scores(leaves, cones, points)
    assert j == pytest.approx(np.array([[0.5147513, 13.2218808], [0.4912232, 12.4977682]]), abs=1e-5)
    assert planner._best_leaf(leaves, cones, points) == 0
    assert planner._best_leaf(leaves[::-1], cones, points) == 1


def test_a_prepared_candidate_tree_gives_the_same_plans():
    """Agent.prepare() (the agent node's work while it waits for its neighbours)
    changes no plan: a mission whose agents prepare before every plan is step
    for step the mission whose agents do not."""
    from uav_search_tools.runner import Mission, MissionParams, paper_scenario
    plain, prepared = (Mission(paper_scenario(2), MissionParams(duration=20.0)) for _ in range(2))
    for agent in prepared.agents.values():
        def plan(neighbour_plans=(), agent=agent, unprepared=agent.plan):
            agent.prepare()
            return unprepared(neighbour_plans)
        agent.plan = plan
    for _ in range(plain.steps):
        assert plain.step() == prepared.step()
    trees = [a.planner._tree for a in prepared.agents.values()]
    assert all(len(t) > 1 and all(node.cells is not None for node in t.values()) for t in trees)
