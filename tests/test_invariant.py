"""The guarantee (DESIGN.md), on many seeded worlds: every true target is in
its set estimate or in Xbar_l for every cone satisfying (10), at every step,
for every UAV; with and without fusion, with duplicated and reordered
messages (the relay's fault model). Also: Xbar_l only shrinks; completeness
when Xbar is empty."""
import math

import numpy as np
import pytest
import shapely

from uav_search_agent.agent import Agent, AgentParams
from uav_search_agent.model.cones import unit
from uav_search_agent.model.dynamics import UavState
from uav_search_agent.estimation.estimator import EstimatorParams
from uav_search_tools.runner import Mission, MissionParams, agent_params_for
from uav_search_world.scenario import Scenario, ScenarioParams, Target, generate
from uav_search_world.link_faults import LinkFaultParams
from uav_search_world.truth import invariant_violations
from uav_search_world.world import World, WorldParams

SEEDS = range(100, 150)        # 50 worlds


def start_near_targets(scenario, rng):
    """UAVs start close to targets, flying toward them, so that detections happen early."""
    uavs = []
    for i, _ in scenario.uavs:
        t = scenario.targets[rng.integers(len(scenario.targets))]
        a = rng.uniform(0, 2 * math.pi)
        x, y = t.x + 60 * math.cos(a), t.y + 60 * math.sin(a)
        uavs.append((i, UavState(x, y, 100.0, heading=math.atan2(t.y - y, t.x - x))))
    scenario.uavs = uavs
    return scenario


def check(mission, stage):
    bad = []
    for i, a in mission.agents.items():
        bad += [(stage, v.uav_id, v.target_id, v.reason) for v in
                invariant_violations(i, a.estimator, mission.scenario.targets)]
    return bad


@pytest.mark.parametrize("seed", SEEDS)
def test_invariant_holds_at_every_step(seed):
    """Through the agents' step protocol (AgentStep); on every third world the relay
    delays estimates up to two steps (so they overtake each other) and duplicates half.
    Xbar_l only shrinks on every world (piece by piece: tests/test_monotone.py)."""
    rng = np.random.default_rng(seed)
    scen = start_near_targets(generate(seed, ScenarioParams(uav_count=3)), rng)
    planner = "mpc" if seed % 2 else "lawnmower"
    faulty = seed % 3 == 0
    link = LinkFaultParams(max_delay=2, duplication=0.5, seed=seed) if faulty else LinkFaultParams()
    m = Mission(scen, MissionParams(duration=15.0, planner=planner, link=link))
    detected, previous = set(), None
    for _ in range(m.steps):
        record = m.step()
        assert record["invariant_violations"] == 0               # after observation: what each UAV shared
        assert check(m, "after fusion") == []
        detected |= set(record["detected_target_ids"])
        areas = np.array([a.estimator.unexplored.areas() for _, a in sorted(m.agents.items())])
        if previous is not None:
            assert np.all(areas <= previous + 1e-6)                # Xbar_l only shrinks
        previous = areas
    assert detected, "the test world must exercise detections"
    if faulty:
        assert m.estimate_links.counts["duplicated"] > 0 and sum(a.late_fused for a in m.agent_steps.values()) > 0


def isolated(scen, duration):
    """A mission whose UAVs never hear each other (no communication range)."""
    return Mission(scen, MissionParams(duration=duration, check_invariant=False, world=WorldParams(comm_range=0.0)))


def test_fusion_is_idempotent_and_order_free():
    scen = start_near_targets(generate(7, ScenarioParams(uav_count=3)), np.random.default_rng(7))
    m = isolated(scen, 15.0)
    for _ in range(m.steps):
        m.step()
    e1, e2, e3 = (m.agents[i].estimate() for i in (1, 2, 3))

    def fused(order):
        a = Agent(9, agent_params_for(scen, MissionParams()))
        for e in order:
            a.fuse(e)
        return a.estimator

    x, y, z = fused([e1, e2, e3]), fused([e3, e1, e2, e1, e3]), fused([e2, e2, e3, e1])
    for other in (y, z):
        assert set(other.targets) == set(x.targets)
        for j in x.targets:
            assert other.targets[j].symmetric_difference(x.targets[j]).area < 1e-6
        sd = shapely.area(shapely.symmetric_difference(other.unexplored.pieces, x.unexplored.pieces))
        assert float(sd.sum()) < 1e-6


def test_without_neighbours_the_invariant_holds_too():
    for seed in (11, 12, 13):
        scen = start_near_targets(generate(seed, ScenarioParams(uav_count=2)), np.random.default_rng(seed))
        m = isolated(scen, 20.0)
        for _ in range(m.steps):
            m.step()
            assert check(m, "isolated") == []
            assert all(len(n) == 0 for n in m.last_neighbours.values())


def test_completeness_when_unexplored_is_empty():
    """A 10 m x 10 m region seen from every cone: Xbar empties, and then every target is listed."""
    region = (100.0, 100.0, 110.0, 110.0)
    targets = [Target(1, 103.0, 104.0, [True] * 8), Target(2, 108.0, 101.5, [True] * 8)]
    scen = Scenario(0, ScenarioParams(region=region), np.zeros((0, 5)), targets, [(1, UavState(0.0, 0.0))])
    params = AgentParams(estimator=EstimatorParams(region=region, tile_size=5.0))
    agent = Agent(1, params)
    world = World(scen)
    centre = np.array([105.0, 105.0])
    for az_k in range(4):
        for elevation in (math.radians(52), math.radians(78)):       # a low and a high cone
            for dx in np.linspace(-8, 8, 5):
                for dy in np.linspace(-8, 8, 5):
                    v = unit(az_k * math.pi / 2, elevation)
                    pos = centre + np.array([dx, dy]) + v[:2] * 100.0 / v[2]
                    s = UavState(pos[0], pos[1], 100.0, heading=math.atan2(-v[1], -v[0]))
                    world.states[1] = s
                    agent.observe(s, world.observe(1).detections)
    assert agent.estimator.unexplored_area() == 0.0
    assert set(agent.estimator.targets) == {1, 2}
    for t in targets:
        assert agent.estimator.targets[t.target_id].covers(shapely.Point(t.x, t.y))
