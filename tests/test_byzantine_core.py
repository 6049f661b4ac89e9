"""Byzantine tolerance, ROS-free (issue 18; estimation/corroboration.py): the robust
combination on hand-made sets, the records' path through the agent and its step,
the invariant on seeded in-process worlds with f = 1, and one author whose records
hold anything within the bounds never making an honest UAV's sets miss a true target."""

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
import shapely
from shapely.geometry import box

from uav_search_agent.agent import Agent, AgentParams
from uav_search_agent.agent_step import AgentStep
from uav_search_agent.estimation.corroboration import CorroboratedEstimator
from uav_search_agent.estimation.estimate_delta import full_delta
from uav_search_agent.estimation.estimator import Estimate
from uav_search_agent.model.polygons import EMPTY
from uav_search_agent.model.tiles import TiledSets
from uav_search_agent.model.uav_model import EstimatorParams, UavModel
from uav_search_agent.protocol.message_bounds import MessageBounds, OutOfBounds, check_target_ids
from uav_search_agent.protocol.wire import MessageError
from uav_search_tools.runner import Mission, MissionParams, with_byzantine_tolerance
from uav_search_world.relay import component, connected
from uav_search_world.link_faults import LinkFaultParams
from uav_search_world.scenario import ScenarioParams, generate
from uav_search_world.truth import invariant_violations
from uav_search_world.world import WorldParams

from helpers import tiled
from test_invariant import start_near_targets

REGION = (0.0, 0.0, 100.0, 100.0)
X_T = box(*REGION)


def estimator(f, me=1, fleet=(1, 2, 3)):
    return CorroboratedEstimator(1, EstimatorParams(region=REGION, tile_size=50.0, byzantine_tolerance=f), me, fleet)


def record(e, cleared, targets=None):
    """An Estimate of one cone: X_T minus ``cleared``, with ``targets``."""
    return Estimate(targets=dict(targets or {}), unexplored=tiled(e.tiling, [X_T.difference(cleared)]))


def same(a, b):
    return shapely.symmetric_difference(a, b).area < 1e-6


def whole(sets, l=0):
    return shapely.union_all(list(sets.pieces[l]))


def hand_made(f):
    """Authors 2 and 3 clear x < 60 and x > 40; this UAV (1) clears [0, 50]^2."""
    e = estimator(f)
    e.fuse_record(2, record(e, box(0, 0, 60, 100)))
    e.fuse_record(3, record(e, box(40, 0, 100, 100)))
    e.own.unexplored.subtract([box(0, 0, 50, 50)])
    e._dirty = True                          # as update() marks it
    return e


def test_ground_counts_as_explored_where_f_plus_one_authors_cleared_it():
    e = hand_made(1)
    explored = box(40, 0, 60, 100).union(box(0, 0, 50, 50))          # two of the three clears
    assert same(whole(e.unexplored), X_T.difference(explored))
    assert same(whole(e.planning_sets), X_T.difference(explored).difference(box(0, 0, 50, 50)))
    e = hand_made(2)
    assert same(whole(e.unexplored), X_T.difference(box(40, 0, 50, 50)))    # all three
    assert same(whole(estimator(1).unexplored), X_T)                       # nobody heard: nothing explored


def test_an_author_never_heard_and_one_liar_clear_nothing_alone():
    e = estimator(1, fleet=(1, 2, 3, 4))
    e.fuse_record(2, record(e, X_T))                   # "all explored"
    assert same(whole(e.unexplored), X_T)
    e.fuse_record(3, record(e, box(0, 0, 50, 100)))
    assert same(whole(e.unexplored), X_T.difference(box(0, 0, 50, 100)))
    e.fuse_record(9, record(e, X_T))                   # not in the fleet: ignored
    e.fuse_record(1, record(e, X_T))                   # this UAV's own id: ignored
    assert same(whole(e.unexplored), X_T.difference(box(0, 0, 50, 100)))


def test_robust_target_sets_leave_f_authors_out():
    a, b, c, mine = box(0, 0, 30, 30), box(10, 10, 40, 40), box(20, 0, 50, 30), box(15, 15, 35, 35)
    e = estimator(1, fleet=(1, 2, 3, 4))
    e.fuse_record(2, record(e, EMPTY, {7: a}))
    assert same(e.targets[7], X_T)                     # one other author alone may lie: X_T
    e.fuse_record(3, record(e, EMPTY, {7: b}))
    assert same(e.targets[7], a.union(b))              # f = 1: the union of each one left out
    e.fuse_record(4, record(e, EMPTY, {7: c}))
    assert same(e.targets[7], a.intersection(b).union(a.intersection(c)).union(b.intersection(c)))
    e.own.targets[7] = mine
    e._dirty = True
    assert same(e.targets[7], mine.intersection(a.intersection(b).union(a.intersection(c)).union(b.intersection(c))))
    e = estimator(1)
    e.own.targets[5] = mine
    e.fuse_record(2, record(e, EMPTY, {5: box(0, 0, 1, 1)}))     # a lie: far from the truth
    assert same(e.targets[5], mine)                    # its own set is one honest author's


def test_shared_estimates_are_not_fused():
    e = estimator(1)
    e.fuse(record(e, X_T))
    assert e.ignored_estimates == 1 and same(whole(e.unexplored), X_T)


def test_a_liars_invented_target_ids_are_refused_with_its_record():
    """Issue 18: a liar's record listing 64 ids of targets that do not exist would push an
    honest UAV's estimate (the union of every author's list) past bounds.max_targets,
    and every receiver would reject it; records are admitted with ids 1..max_targets."""
    bounds = MessageBounds()
    e = estimator(1)
    e.fuse_record(3, record(e, EMPTY, {j: box(j, 0, j + 1, 1) for j in range(1, 11)}))      # the 10 true ones
    e.fuse_record(2, record(e, EMPTY, {j: X_T for j in range(11, 11 + bounds.max_targets)}))
    with pytest.raises(OutOfBounds, match="exceed"):
        check_target_ids(list(e.snapshot().targets), bounds)              # what the receivers check
    agent = agents(1, fleet=(1, 2, 3))[1]
    invented = SimpleNamespace(targets=[SimpleNamespace(target_id=j, set=None) for j in range(60, 70)])
    with pytest.raises(MessageError, match="target id"):
        agent.record_stream.decode(invented)                             # refused, logged, never fused
    assert check_target_ids([65], agent.stream.bounds) == [65]         # an estimate still may (never fused at f >= 1)
    e = estimator(1)                                                    # the most a liar can list now
    e.fuse_record(3, record(e, EMPTY, {j: box(j, 0, j + 1, 1) for j in range(1, 11)}))
    e.fuse_record(2, record(e, EMPTY, {j: X_T for j in range(1, bounds.max_targets + 1)}))
    assert check_target_ids(list(e.snapshot().targets), bounds) == list(range(1, bounds.max_targets + 1))


def test_the_world_refuses_target_ids_above_max_targets_with_f1(tmp_path):
    from uav_search_world.parameters import mission_world
    scenario = generate(1, ScenarioParams(region=REGION, target_count=2, obstacle_count=0, uav_start_region=REGION))
    scenario.targets[1] = replace(scenario.targets[1], target_id=65)
    path = str(tmp_path / "scenario.yaml")
    scenario.save(path)
    model = UavModel(estimator=EstimatorParams(region=REGION, byzantine_tolerance=1))
    p = SimpleNamespace(scenario_file=path)
    with pytest.raises(ValueError, match="1..bounds.max_targets"):
        mission_world(p, ScenarioParams(region=REGION, uav_start_region=REGION), WorldParams(), model, MessageBounds())
    f0 = replace(model, estimator=EstimatorParams(region=REGION))
    mission_world(p, ScenarioParams(region=REGION, uav_start_region=REGION), WorldParams(), f0, MessageBounds())   # as before


def agents(f, fleet=(1, 2)):
    params = AgentParams(estimator=EstimatorParams(region=REGION, tile_size=50.0, byzantine_tolerance=f))
    return {i: Agent(i, params, fleet=fleet) for i in fleet}


def test_records_travel_from_agent_to_agent():
    assert agents(0)[1].share_record(0, [2]) is None
    a = agents(1)
    a[1].estimator.update(X_T, [box(0, 0, 50, 50)] * a[1].cone_count, {})
    delta = a[1].share_record(0, [2])
    a[2].receive_record(1, delta)
    heard = a[2].estimator.heard[1].unexplored
    assert same(whole(heard, 3), X_T.difference(box(0, 0, 50, 50)))
    assert a[2].record_stream.complete(1, 0)
    a[2].receive_record(2, delta)                      # its own id
    a[2].receive_record(5, delta)                      # not in the fleet
    assert 2 not in a[2].record_stream.mirrors and 5 not in a[2].record_stream.mirrors


def test_the_step_shares_records_and_fuses_them_when_it_fuses_never_waiting_for_them():
    a = agents(1)
    shared, planned = [], []
    steps = {i: AgentStep(ag, (1, 2), lambda s, d: None, lambda *p: planned.append(p),
                          share_record=lambda s, d, i=i: shared.append((i, s, d))) for i, ag in a.items()}
    from uav_search_agent.model.dynamics import UavState
    for i in (1, 2):
        steps[i].observe(0, UavState(20.0 * i, 20.0, 100.0), {}, ())
    assert [(i, s) for i, s, _ in shared] == [(1, 0), (2, 0)]
    steps[2].receive_record(1, 0, shared[0][2])
    assert steps[2].records_fused == 0                 # held until the step fuses
    assert steps[2].poll()                             # no neighbour: plans at once, no wait for records
    assert steps[2].records_fused == 1
    steps[2].receive_record(1, 0, shared[0][2])        # late: fused at once
    assert steps[2].records_fused == 2


def test_records_reach_the_connected_component():
    graph = {1: {2}, 2: {1, 3}, 3: {2}, 4: set()}
    assert connected(graph, 1) == [2, 3] and connected(graph, 3) == [1, 2] and connected(graph, 4) == []
    assert component([(1, 2, 10.0), (2, 3, 10.0)], 1) == [2, 3] and component([(1, 2, 10.0)], 4) == []


def small_world(seed, uavs=3):
    params = ScenarioParams(region=(0.0, 0.0, 160.0, 160.0), uav_start_region=(0.0, 0.0, 160.0, 160.0),
                            obstacle_count=2, target_count=5, uav_count=uavs)
    return start_near_targets(generate(seed, params), np.random.default_rng(seed))


def mission(scenario, f, duration=20.0, planner="cover", **kw):
    return Mission(scenario, with_byzantine_tolerance(MissionParams(duration=duration, planner=planner, **kw), f))


def violations(m, uavs):
    return sum(len(invariant_violations(i, m.agents[i].estimator, m.scenario.targets)) for i in uavs)


@pytest.mark.parametrize("seed", range(200, 210))
def test_the_invariant_holds_with_f1_on_seeded_worlds(seed):
    faulty = seed % 2 == 0
    link = LinkFaultParams(loss=0.2, max_delay=2, duplication=0.3, seed=seed) if faulty else LinkFaultParams()
    m = mission(small_world(seed), 1, planner="cover" if seed % 3 else "mpc", link=link)
    previous = None
    for _ in range(m.steps):
        rec = m.step()
        assert rec["invariant_violations"] == 0 and violations(m, m.agents) == 0
        areas = np.array([a.estimator.unexplored.areas() for _, a in sorted(m.agents.items())])
        assert previous is None or np.all(areas <= previous + 1e-6)       # Xbar_l only shrinks
        previous = areas
    assert previous.sum() < 0.999 * 3 * 8 * 160.0 ** 2                   # corroborated ground exists
    assert sum(s.records_fused for s in m.agent_steps.values()) > 0


class LyingMission(Mission):
    """UAV ``liar``'s records and estimates replaced by ``forge(step, tiling, rng)`` (an Estimate)."""

    def __init__(self, scenario, params, liar, forge, seed=0):
        super().__init__(scenario, params)
        self.liar, self.forge, self.rng = liar, forge, np.random.default_rng(seed)

    def _lie(self, step):
        return full_delta(step, self.forge(step, self.agents[self.liar].estimator.tiling, self.rng))

    def _share(self, i, step, delta):
        super()._share(i, step, self._lie(step) if i == self.liar else delta)

    def _share_record(self, i, step, delta):
        super()._share_record(i, step, self._lie(step) if i == self.liar else delta)


def all_explored(step, tiling, rng, targets=()):
    pieces = np.full((8, len(tiling)), EMPTY, dtype=object)
    return Estimate(targets=dict(targets), unexplored=TiledSets(tiling, pieces))


def random_lie(step, tiling, rng, truth):
    """Anything within the bounds: per piece empty, the whole tile or a random box in it;
    tiny or misplaced sets for true and made-up target ids."""
    pieces = np.empty((8, len(tiling)), dtype=object)
    for (l, t), _ in np.ndenumerate(pieces):
        x0, y0, x1, y1 = tiling.bounds[t]
        kind = rng.integers(3)
        if kind == 2:
            xa, xb = np.sort(rng.uniform(x0, x1, 2))
            ya, yb = np.sort(rng.uniform(y0, y1, 2))
            pieces[l, t] = shapely.normalize(box(xa, ya, xb + 1e-3, yb + 1e-3))
        else:
            pieces[l, t] = tiling.boxes[t] if kind else EMPTY
    targets = {}
    for t in truth:
        if rng.random() < 0.7:
            x, y = (t.x, t.y) if rng.random() < 0.3 else rng.uniform(0, 160, 2)
            targets[t.target_id] = box(x + 2.0, y + 2.0, x + 2.5, y + 2.5)   # tiny, never holding the truth
    targets[999] = box(1, 1, 2, 2)
    return Estimate(targets=targets, unexplored=TiledSets(tiling, pieces))


def honest(m, liar):
    return [i for i in m.agents if i != liar]


@pytest.mark.parametrize("trial", range(6))
def test_no_single_author_can_shrink_an_honest_uavs_sets_below_the_truth(trial):
    """Seeded trials: UAV 2's records and estimates are random within the bounds, or
    adversarial (all explored; all explored with tiny target sets near the truth)."""
    scen = small_world(300 + trial, uavs=4)
    truth = scen.targets
    forge = [lambda s, t, r: random_lie(s, t, r, truth),
             all_explored,
             lambda s, t, r: all_explored(s, t, r, {x.target_id: box(x.x + 3, x.y + 3, x.x + 4, x.y + 4)
                                                     for x in truth})][trial % 3]
    m = LyingMission(scen, with_byzantine_tolerance(MissionParams(duration=15.0, planner="cover"), 1), 2, forge,
                     seed=trial)
    for _ in range(m.steps):
        m.step()
        assert violations(m, honest(m, 2)) == 0
    assert m.agents[1].estimator.heard[2].unexplored.areas().sum() < 8 * 160.0 ** 2     # the lie was heard


def test_an_in_process_liar_breaks_f0_and_not_f1():
    """UAV 2's record and estimate: "all explored, no targets"."""
    counts = {}
    for f in (0, 1):
        m = LyingMission(small_world(400, uavs=4), with_byzantine_tolerance(MissionParams(duration=10.0), f), 2,
                         all_explored)
        counts[f] = 0
        for _ in range(m.steps):
            m.step()
            counts[f] += violations(m, honest(m, 2))
    assert counts[1] == 0 and counts[0] > 0, counts


def test_inprocess_refuses_an_f_out_of_range(capsys):
    from uav_search_tools import inprocess
    with pytest.raises(SystemExit) as e:
        inprocess.main(["--byzantine-tolerance", "4", "--duration", "1", "--out", "/nonexistent/never"])
    assert e.value.code == 2 and "estimator.byzantine_tolerance must be an integer in" in capsys.readouterr().err


def test_three_uavs_certify_a_small_region_with_f1():
    """With f = 1 a UAV releases a lane with no value left in its own planning sets
    (tasks.py, rule 1): the others fly it too, so each lane is seen by f + 1 = 2 UAVs."""
    from uav_search_tools.runner import run
    sc = generate(5, ScenarioParams(region=(0.0, 0.0, 150.0, 150.0), uav_start_region=(0.0, 0.0, 150.0, 150.0),
                                    obstacle_count=2, target_count=3, uav_count=3))
    records, summary, m = run(sc, with_byzantine_tolerance(MissionParams(duration=400.0, planner="cover",
                                                                         stop_when_certified=True), 1))
    assert summary["time_to_certify"] is not None and summary["invariant_violations"] == 0
    assert records[-1]["certified"] and summary["targets_detected"] == 3
    assert all(a.planner.release_spent for a in m.agents.values())
