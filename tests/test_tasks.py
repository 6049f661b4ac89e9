"""The survey as shared tasks (planning/tasks.py): the allocation converges to a
conflict-free assignment over a faulty relay, a silent UAV's tasks are
re-claimed, and the lanes follow a region that is not its box."""
import math

import shapely
from shapely.geometry import Polygon

from uav_search_agent.model.dynamics import DynamicsParams, UavState
from uav_search_agent.model.seeker import ConeGeometry, SeekerParams
from uav_search_agent.planning import lanes
from uav_search_agent.planning.lanes import HEADINGS, NAMES
from uav_search_agent.planning.tasks import Claims, TaskBook  # Claims: protocol/claims.py
from uav_search_world.link_faults import FaultyLinks, LinkFaultParams

TASKS = 20
FLEET = (1, 2, 3, 4)


def positions(uav):
    """A fixed cost of each task for each UAV (its distance to it)."""
    return lambda t: abs(5.0 * t - 25.0 * uav) + 0.1 * t


def run_fleet(books, steps, links, valued, running=None, first=0):
    """Every step: each running UAV (in id order) hears what the links deliver,
    allocates, and sends its Claims to all the others through ``links``."""
    for k in range(first, first + steps):
        alive = [i for i in books if running is None or running(i, k)]
        for i in alive:
            books[i].tick(k, [j for j in FLEET if j != i])
        for i in alive:
            for r, s, (step, claims) in links.due(k):
                if r in alive:
                    books[r].hear(s, step, claims)
            books[i].allocate(valued, lambda t: True, positions(i))
            links.submit(k, i, [j for j in FLEET if j != i], (k, books[i].news()), "plan")


def holders(books, alive):
    out = {}
    for i in alive:
        for t in books[i].mine:
            out.setdefault(t, []).append(i)
    return out


def test_allocation_converges_conflict_free_under_loss_delay_and_duplication():
    """From no prior claims at all (every UAV starts empty), over 30% loss, up to
    3 steps of delay and 10% duplication: every task is held by exactly one UAV,
    in fair shares, and the assignment then stays put."""
    links = FaultyLinks(LinkFaultParams(loss=0.3, max_delay=3, duplication=0.1, seed=7))
    books = {i: TaskBook(i, 10, 90) for i in FLEET}
    for b in books.values():
        b.prior({i: () for i in FLEET})
    valued = set(range(TASKS))
    run_fleet(books, 60, links, valued)
    held = holders(books, FLEET)
    assert sorted(held) == list(range(TASKS)) and all(len(v) == 1 for v in held.values())
    assert all(4 <= len(books[i].mine) <= 6 for i in FLEET)
    before = {i: books[i].mine for i in FLEET}
    run_fleet(books, 40, links, valued, first=60)
    assert {i: books[i].mine for i in FLEET} == before


def test_a_silent_uavs_tasks_are_reclaimed_within_the_lease():
    """UAV 3 stops at step 20: after the lease (10 steps in range without a plan)
    the others hold its tasks between them, each once, and UAV 3's are gone."""
    links = FaultyLinks(LinkFaultParams(loss=0.3, seed=3))
    books = {i: TaskBook(i, 10, 90) for i in FLEET}
    shares = {i: tuple(range(5 * (i - 1), 5 * i)) for i in FLEET}
    for b in books.values():
        b.prior(shares)
    valued = set(range(TASKS))
    run_fleet(books, 20, links, valued)
    assert {i: set(books[i].mine) for i in FLEET} == {i: set(s) for i, s in shares.items()}
    run_fleet(books, 16, links, valued, running=lambda i, k: i != 3, first=20)
    held = holders(books, (1, 2, 4))
    assert sorted(held) == list(range(TASKS)) and all(len(v) == 1 for v in held.values())
    assert 3 not in books[1].live()


def test_a_uav_that_joins_takes_a_share_and_old_news_is_ignored():
    """UAV 4 starts at step 40 with nothing: the others release tasks to it; a
    delayed copy of an older plan does not undo newer claims."""
    links = FaultyLinks(LinkFaultParams())
    books = {i: TaskBook(i, 10, 90) for i in FLEET}
    for b in books.values():
        b.prior({i: () for i in FLEET})
    valued = set(range(TASKS))
    run_fleet(books, 40, links, valued, running=lambda i, k: i != 4)
    assert len(books[4].mine) == 0 and sum(len(books[i].mine) for i in (1, 2, 3)) == TASKS
    run_fleet(books, 60, links, valued, first=40)
    assert all(len(books[i].mine) >= 4 for i in FLEET)
    held = holders(books, FLEET)
    assert all(len(v) == 1 for v in held.values())
    b = books[1]
    now = b.claims[2]
    b.hear(2, 0, Claims((0, 1, 2), ()))
    assert b.claims[2] == now


def l_shape():
    return Polygon([(0, 0), (160, 0), (160, 70), (70, 70), (70, 160), (0, 160)])


def with_hole():
    return Polygon([(0, 0), (160, 0), (160, 160), (0, 160)], [[(60, 60), (100, 60), (100, 100), (60, 100)]])


def test_lanes_follow_the_region_and_their_footprints_cover_it_exactly():
    """For an L-shaped region and one with a hole: every lane's straight pass
    (start to end, a sample every V T) removes the exact per-cone footprints
    F_{i,l} from X_T; nothing of any cone's set is left, lanes whose strip misses
    X_T are dropped, and the lanes end at the extent of X_T in their strip."""
    dyn, seeker, g = DynamicsParams(), SeekerParams(), ConeGeometry()
    for area in (l_shape(), with_hole()):
        region = area.bounds
        found, geom = lanes.lanes(region, g, seeker, dyn, 100.0, 2.0, area)
        every, _ = lanes.lanes(region, g, seeker, dyn, 100.0, 2.0)
        assert set(found) <= set(every)
        left = [area] * len(g.cones)
        for lane in found:
            ends = lanes.lane_ends(region, lane, geom, 10.0, area)
            h = HEADINGS[NAMES.index(lane.heading)]
            length = math.dist(ends.start, ends.end)
            n = int(math.ceil(length / (dyn.speed * dyn.period))) + 1
            for k in range(n + 1):
                d = k * dyn.speed * dyn.period
                s = UavState(ends.start[0] + d * math.cos(h), ends.start[1] + d * math.sin(h), heading=h)
                _, parts = g.cone_footprints(s, seeker)
                left = [a.difference(p) for a, p in zip(left, parts)]
        assert [round(a.area, 9) for a in left] == [0.0] * len(g.cones)
    found, _ = lanes.lanes((0, 0, 160, 160), g, seeker, dyn, 100.0, 2.0, l_shape())
    every, geom = lanes.lanes((0, 0, 160, 160), g, seeker, dyn, 100.0, 2.0)
    east = [lane for lane in every if lane.heading == "E"]
    top = max(east, key=lambda lane: lane.offset)
    if top.offset - geom.half_spacing >= 70:              # a strip over the missing corner only
        ends = lanes.lane_ends((0, 0, 160, 160), top, geom, 10.0, l_shape())
        assert ends.end[0] < 160 - geom.exit - 1.0
    assert shapely.area(l_shape()) == 160 * 70 + 70 * 90


def test_claims_and_news_in_a_plan_are_bounded():
    """message_bounds: at most max_tasks task ids in [0, max_tasks), none twice;
    news pairs of equal length, ids below max_uavs, steps not after the plan's."""
    import pytest
    from uav_search_agent.protocol.message_bounds import MessageBounds, OutOfBounds, check_claims, check_seen
    b = MessageBounds(max_tasks=8, max_uavs=4)
    assert check_claims([0, 7, 3], b) == (0, 7, 3)
    assert check_seen([1, 3], [10, 12], b, 12) == ((1, 10), (3, 12))
    for bad in ([8], [1, 1], list(range(9)), [-1], [1.5]):
        with pytest.raises(OutOfBounds):
            check_claims(bad, b)
    for uavs, steps in (([1], [13]), ([4], [1]), ([1, 1], [1, 2]), ([1, 2], [1]), ([0, 1, 2, 3, 0], [0] * 5)):
        with pytest.raises(OutOfBounds):
            check_seen(uavs, steps, b, 12)


def test_stale_claims_are_taken_only_by_an_idle_uav():
    """A claimer without news for the timeout may be lost or busy out of range: a UAV
    with lanes of its own left does not race it; one with nothing left takes a fair
    share of them, cheapest first."""
    from uav_search_agent.planning.tasks import allocate
    args = dict(held={2: frozenset({1})}, valued={0, 1, 2, 3}, cost=lambda t: -t, stale={3: frozenset({2, 3})})
    busy = allocate(1, (0,), pending=lambda t: True, **args)
    assert busy.mine == (0,) and busy.taken == ()
    idle = allocate(1, (0,), pending=lambda t: False, **args)
    assert idle.taken == (3,) and idle.mine == (0, 3)              # ceil(2 / 2) = 1, the cheapest
    b = TaskBook(1, 10, 20)
    b.prior({1: (0,), 2: (1,), 3: (2, 3)})
    b.hear(2, 25, Claims((1,), ()))
    b.tick(25, in_range=())
    assert set(b.live()) == {2} and set(b.stale()) == {3}           # 3: no news for 25 > 20 steps


def test_a_stale_claimer_the_heard_majority_outlasts_is_taken_over_by_a_busy_uav():
    """A claimer without news while most of the others are heard from is likely
    lost: a UAV with fewer lanes left than its stale ones takes a fair share
    before it is idle; when most of the others are stale too (the fleet is
    scattered, not one UAV lost), or it has as many left, it does not race them."""
    from uav_search_agent.planning.tasks import allocate
    stale = {3: frozenset({2, 3, 5})}
    args = dict(valued={0, 1, 2, 3, 4, 5}, pending=lambda t: t == 0, cost=lambda t: t)
    early = allocate(1, (0,), held={2: frozenset({1}), 4: frozenset({4})}, stale=stale, **args)
    assert early.taken == (2,) and early.mine == (0, 2)            # ceil(3 / 3) = 1, the cheapest
    scattered = allocate(1, (0,), held={2: frozenset({1})}, stale={**stale, 4: frozenset({4})}, **args)
    assert scattered.taken == ()
    busy = allocate(1, (0, 1, 4), held={2: frozenset(), 4: frozenset()}, stale=stale,
                    **{**args, "pending": lambda t: t in (0, 1, 4)})
    assert busy.taken == ()


def test_a_residue_is_not_work_in_the_loads_the_releases_and_a_busy_takeover():
    """A lane with a few pairs left (flown, or cleared by the others) is no lane's
    flight of work: a UAV holding only residues is dealt the free lanes and is
    released one by a loaded UAV; a busy UAV takes no residue from a stale claimer.
    Without ``worth`` every valued lane counts, as before."""
    from uav_search_agent.planning.tasks import allocate
    deal = dict(held={2: frozenset({2, 3})}, valued={0, 1, 2, 3, 4, 5}, pending=lambda t: t > 3, cost=lambda t: t)
    assert allocate(1, (0, 1), **deal).taken == (4,)                    # loads 2 and 2: one each
    assert allocate(1, (0, 1), worth={2, 3, 4, 5}, **deal).taken == (4, 5)     # its residues 0, 1: load 0
    give = dict(held={2: frozenset({3, 4})}, valued={0, 1, 2, 3, 4}, pending=lambda t: t < 3, cost=lambda t: t,
                keep=0)
    assert allocate(1, (0, 1, 2), **give).dropped == ()
    assert allocate(1, (0, 1, 2), worth={0, 1, 2}, **give).dropped == (2,)    # UAV 2 holds only residues
    stale = dict(held={2: frozenset({1}), 4: frozenset({4})}, valued={0, 1, 2, 3, 4, 5}, pending=lambda t: t == 0,
                 cost=lambda t: t, stale={3: frozenset({2, 3, 5})})
    assert allocate(1, (0,), **stale).taken == (2,)
    assert allocate(1, (0,), worth={0, 1, 3, 4, 5}, **stale).taken == (3,)   # 2 is a residue


def test_a_uav_tours_its_lanes_of_work_before_its_residues():
    """cover.py's work_first: of the held unflown lanes, those clearing at least
    cover.residue_value pairs are toured first; with none, all of them (a UAV
    holding a lost UAV's lanes flew residues of 0-9 pairs before its one lane
    of 266: UAVs 3 and 4 lost at 60 s, seed 16, 871.5 s, with it 425.5 s)."""
    from uav_search_agent.planning.cover import Pass, work_first

    def lane(task, value):
        return Pass(0.0, 0, task, 0.0, (0.0, 0.0, 0.0), (1.0, 0.0), (0, 1), value, 1.0, None, task)
    held = [lane(1, 9), lane(2, 266), lane(3, 0), lane(4, 100)]
    assert [c.task for c in work_first(held, 100)] == [2, 4]
    assert [c.task for c in work_first(held[:1] + held[2:3], 100)] == [1, 3]
    assert [c.task for c in work_first(held, 0)] == [1, 2, 4]      # 0: every lane with value is work


def test_a_residue_goes_to_a_uav_without_work_not_back():
    """Rule 3 for residues: a UAV that holds work and a pending residue releases
    the residue while some live UAV holds no work, and the deal gives it to that
    UAV, not back; a UAV with only residues, or with f >= 1, keeps its own."""
    from uav_search_agent.planning.tasks import allocate
    common = dict(valued={0, 1, 3}, worth={0}, cost=lambda t: t)
    release = allocate(1, (0, 1), held={2: frozenset({3})}, pending=lambda t: t in (0, 1), keep=0, **common)
    assert release.dropped == (1,) and release.mine == (0,)
    assert allocate(1, (0,), held={2: frozenset({3})}, pending=lambda t: t == 0, keep=0, **common).taken == ()
    assert allocate(2, (3,), held={1: frozenset({0})}, pending=lambda t: False, **common).taken == (1,)
    only_residues = dict(valued={1, 3, 4}, worth=set(), cost=lambda t: t, pending=lambda t: t in (1, 4), keep=1)
    assert allocate(1, (1, 4), held={2: frozenset({3})}, **only_residues).dropped == ()
    assert allocate(1, (0, 1), held={2: frozenset({3})}, pending=lambda t: t in (0, 1), keep=0,
                    release_spent=True, **common).dropped == ()


def cover_with_every_held_lane_flown():
    """A cover planner (UAV 1 of 2) that planned once from south of the region, with its
    share marked flown, and the passes of an empty raster (nothing left in its sets)."""
    import numpy as np
    from uav_search_agent.agent import Agent, AgentParams
    agent = Agent(1, AgentParams(planner="cover"), fleet=[1, 2])
    start = UavState(150.0, -60.0, heading=math.pi / 2)
    agent.planner.plan(start, agent.estimator.unexplored)
    planner = agent.planner
    tasks, _ = planner.lane_tasks(start.z)
    planner.flown = {(tasks[n].heading, tasks[n].row) for n in planner.book.mine}
    empty = np.zeros_like(planner._grid())
    return planner, start, [planner._passes(empty, k, start.z) for k in range(len(HEADINGS))]


def test_a_uav_whose_lanes_hold_nothing_more_waits_at_the_centre():
    """cover.py's rendezvous (f = 0): every held lane flown and none with value left:
    a pass of no value through the region's centre, not its share flown again."""
    planner, start, passes = cover_with_every_held_lane_flown()
    x0, y0, x1, y1 = planner.region
    best = planner._best((start.x, start.y, start.heading), passes, start.z)
    assert best.task is None and best.value == 0 and abs(best.lateral - (x0 + x1) / 2) <= planner.params.cell
    along = [best.approach[1], best.end[1]] if best.heading in (1, 3) else [best.approach[0], best.end[0]]
    assert min(along) < (y0 + y1) / 2 < max(along)
    assert best.heading == 1          # north: the heading it flies, reached soonest


def test_a_pass_chosen_again_is_not_routed_afresh():
    """Re-deciding on the approach to the same pass keeps the path it follows (routed anew
    from each pose, the tracker's lag made a UAV orbit a lane's approach for 40 s)."""
    from uav_search_agent.planning.cover import same_pass
    planner, start, passes = cover_with_every_held_lane_flown()
    pose = (start.x, start.y, start.heading)
    best = planner._best(pose, passes, start.z)
    assert same_pass(best, planner._rerate(pose, best)) and not same_pass(best, best._replace(row=best.row + 1))
    planner._follow(pose, best)
    follower = planner.follower
    planner._deferred.raster.masks[:] = False        # its sets: empty, as the passes above
    planner._decide(start, (), done=False)
    assert planner.follower is follower and planner.goal is best
