"""The certificate (time to certify), the lawnmower's geometry, checked exactly,
and the cover planner certifying a small region."""
import itertools
import math
from types import SimpleNamespace

import numpy as np
import pytest
import shapely
from shapely.geometry import box

from uav_search_agent.planning import lanes, lawnmower
from uav_search_agent.planning.dubins import line_points, path_points, shortest
from uav_search_agent.planning.tracker import PathFollower, TrackingParams
from uav_search_agent.model.dynamics import DynamicsParams, UavState, step
from uav_search_agent.estimation.estimator import Estimate
from uav_search_agent.model.seeker import ConeGeometry, SeekerParams
from uav_search_agent.model.tiles import Tiling
from uav_search_world.truth import area_at, step_metrics, summarize, time_to_certify
from helpers import tiled

REGION = (0.0, 0.0, 300.0, 300.0)


def records(areas_max, means=None, period=0.5):
    means = means or areas_max
    return [{"step": k, "time": k * period, "unexplored_area_max": a, "unexplored_area": m,
             "targets_detected": 0, "targets_known_by_all": 0, "invariant_violations": 0,
             "certified": a <= 90.0} for k, (a, m) in enumerate(zip(areas_max, means))]


def test_time_to_certify_on_a_hand_made_mission():
    recs = records([90000.0, 500.0, 90.0001, 90.0, 12.0, 0.0, 0.0], [90000.0, 300.0, 60.0, 45.0, 5.0, 0.0, 0.0])
    assert time_to_certify(recs, 90.0) == (1.5, 2.5)     # the max over UAVs decides, not the mean
    assert time_to_certify(recs[:5], 90.0) == (1.5, None)
    assert time_to_certify(recs[:3], 90.0) == (None, None)
    scenario = SimpleNamespace(seed=1, targets=[], params=SimpleNamespace(region=REGION, search_area=""))
    s = summarize(recs, scenario, wall=1.0, period=0.5)
    assert s["certify_threshold_m2"] == pytest.approx(90.0)
    assert (s["time_to_certify"], s["time_to_certify_exact"]) == (1.5, 2.5)
    assert s["unexplored_area_at"] == {"150": 0.0, "300": 0.0, "600": 0.0}     # ended certified: the last value
    assert area_at(recs[:3], 150.0, 0.5) is None                                # ended early, not certified
    long = records([500.0] * 1200, [7.0] * 300 + [3.0] * 899 + [2.0])           # 0 .. 599.5 s, not certified
    assert area_at(long, 150.0, 0.5) == 3.0 and area_at(long, 600.0, 0.5) == 2.0  # 600 s: after the last step
    assert area_at(long[:1199], 600.0, 0.5) is None


def test_step_metrics_carry_the_max_over_uavs_and_the_certificate():
    tiling = Tiling(REGION, 50.0)

    def estimate(side):
        sets = [box(0, 0, side, side) if side else shapely.Polygon()] * 8
        return Estimate(targets={}, unexplored=tiled(tiling, sets))
    limit = 0.001 * 300.0 * 300.0
    rec = step_metrics(3, 0.5, [estimate(9.0), estimate(100.0)], [1, 2], [], threshold=limit)
    assert rec["unexplored_area_max"] == pytest.approx(10000.0) and rec["unexplored_area"] == pytest.approx(5040.5)
    assert rec["certified"] is False
    rec = step_metrics(3, 0.5, [estimate(9.0), estimate(0.0)], [1, 2], [], threshold=limit)
    assert rec["unexplored_area_max"] == pytest.approx(81.0) and rec["certified"] is True


def test_dubins_paths_end_on_the_goal_and_the_follower_holds_a_lane():
    dyn = DynamicsParams()
    for goal in [(0.0, 120.0, math.pi), (-40.0, 30.0, 0.0), (200.0, -90.0, 2.0), (5.0, 0.0, 0.0)]:
        length, pts = path_points((0.0, 0.0, 0.0), goal, 60.0)
        assert math.dist(pts[-1], goal[:2]) < 1e-6 and length >= math.dist((0, 0), goal[:2]) - 1e-9
        assert length == pytest.approx(shortest((0.0, 0.0, 0.0), goal, 60.0)[0])
    p = TrackingParams()
    # racetrack U-turns (lanes 120 and 180 m apart) and transits, then a lane: after the lead-in
    # the UAV is within the lanes' margin of the lane
    for goal in [(63.3, 120.0, math.pi), (63.3, 180.0, math.pi), (300.0, 200.0, math.pi / 2),
                 (-200.0, 100.0, -math.pi / 2), (100.0, -300.0, math.pi)]:
        _, pts = path_points((0.0, 0.0, 0.0), goal, p.turn_radius)
        h = goal[2]
        lane = line_points(goal[:2], (goal[0] + 400 * math.cos(h), goal[1] + 400 * math.sin(h)))
        f = PathFollower(np.vstack([pts, lane[1:]]), dyn, p)
        s, worst = UavState(0.0, 0.0, heading=0.0), 0.0
        for _ in range(400):
            s = step(s, f.inputs(s, 2)[0], dyn)
            if len(pts) + p.lead_in < f.index < len(f.points) - 50:
                worst = max(worst, abs((s.x - goal[0]) * math.sin(h) - (s.y - goal[1]) * math.cos(h)))
        assert worst < p.margin, goal


def test_lane_geometry_is_derived_from_the_cones():
    """At 100 m the low/high boundary of the paper's cones is h cos(pi/4) / tan(pi/3)
    ahead: the high cone ahead sees |e| <= that minus V T; the low cone starts there."""
    g = ConeGeometry()
    dyn = DynamicsParams()
    found, geom = lanes.lanes(REGION, g, SeekerParams(), dyn, 100.0, 2.0)
    d0 = 100.0 * math.cos(math.pi / 4) / math.tan(math.pi / 3)
    vt = dyn.speed * dyn.period
    assert geom.half_swath == pytest.approx(d0 - vt - 2.0, abs=1e-6)
    assert geom.entry == pytest.approx(d0 + 2.0, abs=1e-6) and geom.exit == pytest.approx(d0 - vt - 2.0, abs=1e-6)
    assert geom.forward_cones == (2, 6)              # heading east: cone 3 (from the west) and cone 7 above it
    assert sorted({lane.offset for lane in found}) == [30.0, 90.0, 150.0, 210.0, 270.0]
    assert len(found) == 20 and {lane.heading for lane in found} == {"E", "W", "N", "S"}


@pytest.mark.parametrize("count", [1, 2, 3, 4, 5])
def test_the_lanes_are_split_among_the_uavs(count):
    found, _ = lanes.lanes(REGION, ConeGeometry(), SeekerParams(), DynamicsParams(), 100.0, 2.0)
    shares = [lanes.share(found, i, count) for i in range(count)]
    flat = [lane for s in shares for lane in s]
    assert sorted(flat) == sorted(found) and len(flat) == len(set(flat))
    if count == 4:
        assert all(len(s) == 5 for s in shares)
        for s in shares:             # racetrack: the share can be flown with U-turns >= 2 x 60 m wide
            assert any(all(a.heading != b.heading and abs(a.offset - b.offset) >= 120.0
                           for a, b in zip(order, order[1:]))
                       for order in itertools.permutations(s))


@pytest.mark.parametrize("count", [1, 2, 3, 4, 5, 6, 7, 8, 16])
def test_the_cover_split_is_balanced_for_any_fleet_size(count):
    """lanes.balanced_share: every lane once, shares within one lane of 20 / count
    (the racetrack split gives one UAV of 3 all 10 east-west lanes), and for 4 UAVs
    exactly the racetrack split."""
    found, _ = lanes.lanes(REGION, ConeGeometry(), SeekerParams(), DynamicsParams(), 100.0, 2.0)
    shares = [lanes.balanced_share(found, i, count) for i in range(count)]
    flat = [lane for s in shares for lane in s]
    assert sorted(flat) == sorted(found) and len(flat) == len(set(flat))
    assert all(abs(len(s) - len(found) / count) < 1.0 + 1e-9 for s in shares)
    if count == 4:
        assert shares == [lanes.share(found, i, 4) for i in range(4)]


def test_a_uav_that_joins_waits_at_its_start_until_it_takes_off():
    """--join 4@5: UAV 4 stays at its start for the first 5 s (not flying off on
    lost-link), then its agent runs and it moves."""
    from uav_search_tools.runner import Mission, MissionParams
    from uav_search_world.scenario import ScenarioParams, generate
    sc = generate(5, ScenarioParams(region=(0.0, 0.0, 150.0, 150.0), uav_start_region=(0.0, 0.0, 150.0, 150.0),
                                    obstacle_count=2, target_count=3, uav_count=4))
    mission = Mission(sc, MissionParams(duration=20.0, planner="cover", join=((4, 5.0),)))
    start = mission.world.states[4]
    for _ in range(10):
        mission.step()
        assert mission.world.states[4] == start and 4 not in mission.running(mission.world.step_index - 1)
    for _ in range(4):
        mission.step()
    assert mission.running(10) == [1, 2, 3, 4] and mission.world.states[4].position != start.position


def test_lawnmower_lanes_see_every_point_of_a_small_region_from_every_cone():
    """One UAV flies its lanes over an obstacle-free 120 m x 120 m region; the exact
    per-cone footprints F_{i,l} of every step (seeker/cones code) are removed from
    the region, as eq. (17) does: nothing is left of any cone's set."""
    region = (0.0, 0.0, 120.0, 120.0)
    dyn, seeker, g = DynamicsParams(), SeekerParams(), ConeGeometry()
    planner = lawnmower.LawnmowerPlanner(region, 0, 1, dyn, g, seeker)
    left = [box(*region)] * 8
    s = UavState(60.0, -200.0, heading=math.pi / 2)
    for _ in range(1200):
        _, parts = g.cone_footprints(s, seeker)
        left = [a.difference(p) for a, p in zip(left, parts)]
        u = planner.plan(s, None)[0]
        if planner.follower.remaining <= planner.tracking.lookahead + 1:     # its lanes are flown
            break
        s = step(s, u, dyn)
    assert len(planner.lanes) == 8
    assert [round(a.area, 9) for a in left] == [0.0] * 8


def test_cover_certifies_a_small_region():
    from uav_search_tools.runner import MissionParams, run
    from uav_search_world.scenario import ScenarioParams, generate
    sc = generate(5, ScenarioParams(region=(0.0, 0.0, 150.0, 150.0), uav_start_region=(0.0, 0.0, 150.0, 150.0),
                                    obstacle_count=2, target_count=3, uav_count=2))
    records, summary, _ = run(sc, MissionParams(duration=300.0, planner="cover", stop_when_certified=True))
    assert summary["time_to_certify"] is not None and summary["time_to_certify"] == records[-1]["time"] < 300.0
    assert summary["targets_detected"] == 3 and summary["invariant_violations"] == 0
    assert records[-1]["certified"] and not any(r["certified"] for r in records[:-1])


def test_cover_discounts_what_a_neighbours_plan_will_see():
    """With claim_plans, the ground a lower-id neighbour will see along its rolled-out
    plan, and ahead of it when it ends straight at a cardinal heading, is not counted."""
    from dataclasses import replace
    from uav_search_agent.agent import Agent, AgentParams
    a = Agent(2, replace(AgentParams(), planner="cover", cover=replace(AgentParams().cover, claim_plans=True)),
              fleet=[1, 2])
    p = a.planner
    p.plan(UavState(150.0, -100.0, heading=math.pi / 2), a.estimator.unexplored)      # syncs its raster
    alone = p._grid().copy()
    neighbour = (UavState(-60.0, 150.0, heading=0.0), (0.0,) * 8)       # 66 m east along y = 150
    claimed = alone.copy()
    p._claim_plan(claimed, *neighbour)
    seen = alone & ~claimed
    assert seen.sum() > 0 and not (claimed & ~alone).any()
    cols = np.nonzero(seen.any(axis=(0, 1)))[0]
    x = p.raster.x0 + (cols + 0.5) * p.raster.cell
    assert x.max() == 297.5          # then straight on, past the plan's end, to the far border


def test_the_certificate_threshold_is_a_share_of_the_area_searched():
    from uav_search_world.scenario import ScenarioParams
    from uav_search_world.truth import certify_threshold
    l_shape = "POLYGON ((0 0, 300 0, 300 150, 150 150, 150 300, 0 300, 0 0))"
    assert certify_threshold(ScenarioParams(region=REGION)) == pytest.approx(90.0)
    assert certify_threshold(ScenarioParams(region=REGION, search_area=l_shape)) == pytest.approx(67.5)


def test_three_uavs_certify_a_small_region_after_the_fourth_stops():
    """UAV 4's agent stops at 20 s for good (the world flies it on, lost-link): the
    other three take over its lanes (tasks.py) and certify; the certificate and
    the metrics are theirs, and its lanes are held by them at the end."""
    from uav_search_tools.runner import MissionParams, run
    from uav_search_world.scenario import ScenarioParams, generate
    sc = generate(5, ScenarioParams(region=(0.0, 0.0, 150.0, 150.0), uav_start_region=(0.0, 0.0, 150.0, 150.0),
                                    obstacle_count=2, target_count=3, uav_count=4))
    records, summary, mission = run(sc, MissionParams(duration=400.0, planner="cover", stop_when_certified=True,
                                                      lose=((4, 20.0),)))
    assert summary["time_to_certify"] is not None and summary["invariant_violations"] == 0
    assert summary["uav_faults"] == {"lose": [[4, 20.0]], "join": []}
    assert mission.running(records[-1]["step"]) == [1, 2, 3] and sorted(mission.last_shared) == [1, 2, 3]
    lost = set(mission.agents[4].planner.book.mine)
    held = set().union(*(mission.agents[i].planner.book.mine for i in (1, 2, 3)))
    assert lost and lost <= held
    assert mission.agent_steps[4].step == 39          # its last step: 19.5 s


def test_uav_at_parses_the_fault_options_and_refuses_bad_ones():
    from uav_search_tools.runner import uav_at
    assert uav_at("3@60") == (3, 60.0)
    for bad in ("3", "x@1", "3@-1", "3@inf", "@5"):
        with pytest.raises(ValueError):
            uav_at(bad)
