"""The distributed system in-process: a world node and agent nodes in one
executor (real DDS between them, no sleeps): range gating, fusion, planning
order, the invariant at every step, and rejection of bad input."""
import math

import numpy as np
import pytest
from shapely.geometry import box

from helpers import spin_until
from uav_search_agent.ros import estimate_messages


def make_scenario(tmp_path, uavs, targets=None):
    """A saved scenario with the given UAV states [(id, x, y, heading)]."""
    from uav_search_agent.model.dynamics import UavState
    from uav_search_world.scenario import ScenarioParams, generate
    base = generate(5, ScenarioParams(uav_count=len(uavs)))
    base.uavs = [(i, UavState(x, y, 100.0, heading=h)) for i, x, y, h in uavs]
    if targets is not None:
        base.targets = targets
    path = tmp_path / "scenario.yaml"
    base.save(path)
    return str(path), base


class Graph:
    """World + agents as nodes of one executor, with monitors on their topics."""

    def __init__(self, ctx, keystore, scenario_file, ids, duration, fleet_ids=None, agent_overrides=(),
                 **world_overrides):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter
        from uav_search_agent.ros.agent_node import AgentNode
        from uav_search_world.world_node import WorldNode
        from uav_search_msgs.msg import CommunicationGraph, MissionMetrics, PlannedInputs, SharedEstimate
        params = [Parameter("scenario_file", value=scenario_file), Parameter("duration", value=float(duration)),
                  Parameter("keystore", value=keystore)]
        params += [Parameter(k, value=v) for k, v in world_overrides.items()]
        self.world = WorldNode(context=ctx, parameter_overrides=params)
        self.agents = {i: AgentNode(context=ctx, namespace=f"/uav{i}",
                                    parameter_overrides=[Parameter("uav_id", value=i),
                                                         Parameter("fleet", value=list(fleet_ids or ids)),
                                                         Parameter("keystore", value=keystore),
                                                         *[Parameter(k, value=v) for k, v in agent_overrides]])
                       for i in ids}
        self.probe = rclpy.create_node("probe", context=ctx)
        self.inbox = {i: [] for i in ids}
        self.plans_seen = []
        self.metrics, self.graphs = [], []
        for i in ids:
            self.probe.create_subscription(SharedEstimate, f"/uav{i}/inbox/estimate",
                                           lambda m, i=i: self.inbox[i].append((m.step, m.sender_id)), 100)
            self.probe.create_subscription(PlannedInputs, f"/uav{i}/outbox/plan",
                                           lambda m: self.plans_seen.append((m.step, m.uav_id)), 100)
        self.probe.create_subscription(MissionMetrics, "/world/metrics", self.metrics.append, 100)
        self.probe.create_subscription(CommunicationGraph, "/world/communication_graph", self.graphs.append, 100)
        self.ex = SingleThreadedExecutor(context=ctx)
        for n in [self.world, *self.agents.values(), self.probe]:
            self.ex.add_node(n)

    def run_to_end(self, timeout=120):
        spin_until(self.ex, lambda: self.world.finished, timeout)
        # let the monitors drain what was published last
        spin_until(self.ex, lambda: len(self.metrics) >= len(self.world.records), 10)

    def close(self):
        self.ex.shutdown()
        for n in [self.world, *self.agents.values(), self.probe]:
            n.destroy_node()


def test_range_gating_fusion_order_and_invariant(ros_context, tmp_path, keystore):
    # UAV 3 starts 260 m from the others, flying away... then toward them:
    # it hears nothing while out of range, and everything once in range.
    uavs = [(1, 60.0, 150.0, math.pi / 2), (2, 90.0, 150.0, math.pi / 2), (3, 330.0, 150.0, math.pi)]
    path, scen = make_scenario(tmp_path, uavs)
    g = Graph(ros_context, keystore, path, [1, 2, 3], duration=8.0)
    try:
        g.run_to_end()
        rec = g.world.records
        assert len(rec) == 16
        assert all(r["invariant_violations"] == 0 for r in rec)
        edges = {m.step: set(zip(m.edge_a, m.edge_b)) for m in g.graphs}
        for i in (1, 2, 3):
            for step, sender in g.inbox[i]:
                a, b = sorted((i, sender))
                assert (a, b) in edges[step], f"UAV {i} got step-{step} estimate from out-of-range UAV {sender}"
        out_of_range = [k for k, e in edges.items() if not any(3 in p for p in e)]
        in_range = [k for k, e in edges.items() if any(3 in p for p in e)]
        assert out_of_range and in_range, "the scenario must take UAV 3 from out of range to in range"
        assert not any(s in out_of_range for s, _ in g.inbox[3])
        assert any(s in in_range for s, _ in g.inbox[3])
        # sequential planning: at every step, plans leave in order of UAV id among neighbours
        by_step = {}
        for step, uav in g.plans_seen:
            by_step.setdefault(step, []).append(uav)
        for step, order in by_step.items():
            connected = [u for u in order if any(u in p for p in edges[step])]
            assert connected == sorted(connected)
        # fusion: UAV 1 and 2 share everything they saw: their unexplored sets agree at the end
        a1, a2 = g.agents[1].agent.estimator, g.agents[2].agent.estimator
        d = np.abs(a1.unexplored.areas() - a2.unexplored.areas()).max()
        assert a1.unexplored.areas().sum() < 8 * 90000
        assert d < 0.05 * 90000
        assert all(n.rejections.counts == {} for n in g.agents.values()) and g.world.rejections.counts == {}
    finally:
        g.close()


def bad_estimates(good):
    """Malformed or spoofed copies of a good SharedEstimate, with the reason each must give."""
    import array
    import copy
    out = []

    def variant(reason, change):
        m = copy.deepcopy(good)
        change(m)
        out.append((reason, m))

    variant("own id", lambda m: setattr(m, "sender_id", 1))
    variant("not in the fleet", lambda m: setattr(m, "sender_id", 7))
    variant("for step", lambda m: setattr(m, "step", m.step + 5))
    variant("WKB type", lambda m: setattr(m.unexplored_sets[0], "wkb", array.array("B", b"\x01\x03garbage")))
    variant("disagree", lambda m: setattr(m.unexplored_sets[1], "area", float("nan")))
    variant("unexplored sets, expected 8", lambda m: setattr(m, "unexplored_sets", m.unexplored_sets[:3]))
    variant("outside the region", lambda m: setattr(m.unexplored_sets[2], "wkb",
                                                     array.array("B", __import__("shapely").to_wkb(box(-500, 0, 10, 10)))))
    variant("exceeds", lambda m: setattr(m.unexplored_sets[2], "wkb", array.array("B", b"\x01" * (2 << 20))))
    variant("a full estimate with a base step or a piece list", lambda m: setattr(m, "pieces", [3]))
    variant("state digest of 15 bytes", lambda m: setattr(m, "state_digest", list(m.state_digest[:15])))
    return out


def bad_deltas(good):
    """Malformed delta variants of a good full SharedEstimate (every piece of cone 1 listed), with their reasons."""
    import copy
    out = []

    def variant(reason, change):
        m = copy.deepcopy(good)
        m.full, m.base_step, m.pieces = False, m.step - 1, list(range(36))
        m.unexplored_sets = [m.unexplored_sets[0]] + [type(m.unexplored_sets[0])() for _ in range(7)]
        change(m)
        out.append((reason, m))

    variant("outside [0, 287]", lambda m: setattr(m, "pieces", list(range(35)) + [288]))
    variant("not strictly increasing", lambda m: setattr(m, "pieces", [0] + list(range(35))))
    variant("not before the estimate's step", lambda m: setattr(m, "base_step", m.step + 1))
    variant("state digest of 0 bytes", lambda m: setattr(m, "state_digest", []))
    variant("outside the tiles listed", lambda m: setattr(m, "pieces", list(range(1, 36))))
    return out


def signed(keystore, sender, msg, kind, step):
    """Raw bytes of ``msg`` signed with ``sender``'s key from the keystore (0: the world)."""
    from uav_search_agent.ros.signing import signed_bytes_of
    from uav_search_agent.protocol.signing import load_signer
    return signed_bytes_of(msg, kind, step, load_signer(keystore, sender))


def test_bad_input_is_rejected_for_its_reason_and_a_good_message_is_then_accepted(ros_context, tmp_path, keystore):
    """Content a valid key signed (a faulty UAV) fails the content checks; forged,
    unsigned and replayed messages fail the signature; a good one is then accepted."""
    import copy
    import shapely
    from rclpy.serialization import serialize_message
    from uav_search_agent.ros import messages as mc
    from uav_search_msgs.msg import ControlCommand, Detection
    uavs = [(1, 60.0, 150.0, 0.0), (2, 90.0, 160.0, 0.0)]
    path, _ = make_scenario(tmp_path, uavs)
    g = Graph(ros_context, keystore, path, [1, 2], duration=6.0)
    agent = g.agents[1]

    def last():
        return agent.rejections.last

    try:
        spin_until(g.ex, lambda: (agent.agent_step.step or 0) >= 2 and agent.agent_step.planned)
        k = agent.agent_step.step
        good = estimate_messages.estimate_msg(2, k, g.agents[2].agent.estimate())
        before = (agent.agent.estimator.unexplored.pieces.copy(), dict(agent.agent.estimator.targets))
        for reason, m in bad_estimates(good) + bad_deltas(good):
            n = sum(agent.rejections.counts.values())
            agent.inbound.admission.checks.clear()      # many in one step: content, not the budget (test_floods),
            agent.inbound.admission.seen.clear()        # nor the one-per-step rule
            agent.on_estimate(signed(keystore, m.sender_id if m.sender_id <= 8 else 2, m, "estimate", m.step))
            assert sum(agent.rejections.counts.values()) == n + 1 and last()[0] == "estimate"
            assert reason in last()[1], (reason, last())
        for reason, raw in (("unsigned", serialize_message(copy.deepcopy(good))),
                            ("bad signature from sender 2", signed(keystore, 3, copy.deepcopy(good), "estimate", k)),
                            ("bad signature", signed(keystore, 2, copy.deepcopy(good), "estimate", k - 1))):  # replay
            agent.inbound.admission.checks.clear()
            agent.inbound.admission.seen.clear()
            agent.on_estimate(raw)
            assert last()[0] == "estimate" and reason in last()[1], (reason, last())
        for reason, inputs in (("must be finite", [float("nan"), 0.0]), ("inputs exceed", [0.0] * 100),
                               ("exceeds", [1.0, 0.0])):
            agent.inbound.admission.checks.clear()
            agent.inbound.admission.seen.clear()
            agent.on_plan(signed(keystore, 2, mc.plan_msg(2, k, g.agents[2].agent.state, inputs), "plan", k))
            assert last()[0] == "plan" and reason in last()[1], (reason, last())
        far = g.agents[2].agent.state.__class__(1e300, 0.0, 100.0)
        agent.inbound.admission.seen.clear()
        agent.on_plan(signed(keystore, 2, mc.plan_msg(2, k, far, [0.0, 0.0]), "plan", k))
        assert last()[0] == "plan" and "state.x" in last()[1]
        obs = copy.deepcopy(g.agents[1].last_observation)
        obs.step = k + 1
        obs.detections = [Detection(target_id=3, measurement=[100.0, 100.0], box=[94.0, 94.0, 106.0, 106.0])]  # [w] = 6 m
        agent.on_observation(signed(keystore, 0, obs, "observation", obs.step))
        agent.check_deadline()                           # takes the held observation (what its timer does)
        assert last()[0] == "observation" and "noise bound" in last()[1]
        obs.step, obs.detections = 10**7 + 1, []          # beyond bounds.max_step
        agent.on_observation(signed(keystore, 0, obs, "observation", obs.step))
        assert last()[0] == "observation" and "step 10000001, outside 0..10000000" in last()[1], last()   # on the head
        obs = copy.deepcopy(g.agents[1].last_observation)
        obs.step = k + 1                                 # a next step's, signed by UAV 2's key
        agent.inbound.admission.seen.clear()            # the world's step k+1 one above was taken
        agent.on_observation(signed(keystore, 2, obs, "observation", k + 1))
        assert last()[0] == "observation" and "bad signature from sender 0" in last()[1]
        after = agent.agent.estimator
        assert np.all(shapely.equals_exact(after.unexplored.pieces, before[0], 0.0))
        assert after.targets.keys() == before[1].keys() and agent.agent_step.step == k
        # a good message is then accepted: no rejection, and it is kept for fusion
        n = sum(agent.rejections.counts.values())
        agent.inbound.admission.checks.clear()
        agent.inbound.admission.seen.clear()            # UAV 2's genuine step-k estimate may be in already
        agent.agent_step.estimates.pop((k, 2), None)
        agent.agent_step.fused = False
        agent.on_estimate(signed(keystore, 2, good, "estimate", k))
        assert sum(agent.rejections.counts.values()) == n and (k, 2) in agent.agent_step.estimates
        # the world: spoofed, stale, forged and out-of-bound controls, each for its reason
        w = g.world
        kw = w.world.step_index
        for reason, sender, m in (
                ("names UAV 2", 1, ControlCommand(uav_id=2, step=kw, input=0.0)),
                ("world at step", 1, ControlCommand(uav_id=1, step=kw + 3, input=0.0)),
                ("exceeds", 1, ControlCommand(uav_id=1, step=kw, input=0.5)),
                ("bad signature from sender 1", 2, ControlCommand(uav_id=1, step=kw, input=0.0))):
            w.inbound.admission.last.clear()             # UAV 1's own control may be in: not newer (test_floods)
            w.on_control(1, signed(keystore, sender, m, "control", m.step))
            assert w.rejections.last[0] == "control" and reason in w.rejections.last[1], (reason, w.rejections.last)
        # the mission goes on to the end, with the invariant intact
        g.run_to_end()
        assert len(g.world.records) == 12
        assert all(r["invariant_violations"] == 0 for r in g.world.records)
    finally:
        g.close()


def test_realtime_mode_paces_steps_by_the_wall_clock(ros_context, tmp_path, keystore):
    import time
    uavs = [(1, 60.0, 150.0, 0.0), (2, 90.0, 160.0, 0.0)]
    path, _ = make_scenario(tmp_path, uavs)
    g = Graph(ros_context, keystore, path, [1, 2], duration=3.0, mode="realtime")
    try:
        spin_until(g.ex, lambda: g.world.loop.started)
        t0 = time.monotonic()
        g.run_to_end()
        elapsed = time.monotonic() - t0
        assert len(g.world.records) == 6
        assert elapsed >= 5 * 0.5 - 0.1            # steps 1..5 each wait for their period
        assert g.world.loop.missed_controls == 0
        assert all(r["invariant_violations"] == 0 for r in g.world.records)
    finally:
        g.close()


def test_rviz_markers_and_the_live_monitor(ros_context, tmp_path, keystore):
    """Markers in frame "map" while someone subscribes: one box per obstacle, one
    footprint per UAV, each UAV's Xbar per cone and target sets; the watch node's
    rows agree with what the agents shared and with the ground truth."""
    import shapely
    from rclpy.parameter import Parameter
    from uav_search_tools.watch_node import WatchNode, render
    from visualization_msgs.msg import Marker, MarkerArray
    uavs = [(1, 60.0, 150.0, math.pi / 2), (2, 120.0, 150.0, math.pi / 2)]
    path, scen = make_scenario(tmp_path, uavs)
    g = Graph(ros_context, keystore, path, [1, 2], duration=4.0)
    seen = {"world": [], 1: [], 2: []}
    g.probe.create_subscription(MarkerArray, "/world/markers", seen["world"].append, 100)
    for i in (1, 2):
        g.probe.create_subscription(MarkerArray, f"/uav{i}/markers", seen[i].append, 100)
    watch = WatchNode(context=ros_context, parameter_overrides=[Parameter("fleet", value=[1, 2]),
                                                                Parameter("clear", value=False)])
    g.ex.add_node(watch)
    try:
        g.run_to_end()
        def at_last_step(arrays):         # markers of the last step (7, t = 3.5 s) are in
            return arrays and arrays[-1].markers[0].header.stamp.sec == 3 and arrays[-1].markers[0].header.stamp.nanosec == 5e8

        spin_until(g.ex, lambda: all(at_last_step(seen[k]) for k in seen) and watch.truth is not None
                   and all(watch.latest.get(i) is not None and watch.latest[i].step == 7 for i in (1, 2)), 20)
        last = [m for m in seen["world"][-1].markers if m.action == Marker.ADD]
        assert all(m.header.frame_id == "map" for m in last)
        boxes = [m for m in last if m.ns == "obstacles"]
        assert len(boxes) == len(scen.obstacles) and all(m.type == Marker.CUBE for m in boxes)
        assert sorted(m.id for m in last if m.ns == "footprints") == [1, 2]
        est = g.agents[1].agent.estimator
        mine = {m.ns: m for m in seen[1][-1].markers if m.action == Marker.ADD and m.ns.endswith(("_1", "_8"))}
        for l, ns in ((0, "uav1/unexplored_1"), (7, "uav1/unexplored_8")):
            union = shapely.union_all(est.unexplored.pieces[l])
            rings = sum(len(p.interiors) + 1 for p in shapely.get_parts(union))
            assert len(mine[ns].points) == 2 * (shapely.get_num_coordinates(union) - rings)
        targets = sorted(m.id for m in seen[1][-1].markers if m.ns == "uav1/target_sets")
        assert targets == sorted(est.targets)
        rows = watch.rows()
        for r in rows:
            shared = watch.latest[r["uav"]]
            assert r["step"] == 7 and r["violations"] == 0
            whole = shapely.area(g.agents[r["uav"]].agent.sender.last_shared).sum(axis=1)   # the watch rebuilt it
            assert np.allclose(r["area_per_cone"], whole, rtol=1e-12)
            assert r["targets"] == sorted(t.target_id for t in shared.targets)
        assert np.allclose(np.mean([r["area_per_cone"] for r in rows], axis=0),
                           g.world.records[-1]["unexplored_area_per_cone"])
        edges = set(zip(g.graphs[-1].edge_a, g.graphs[-1].edge_b))
        assert rows[0]["neighbours"] == ([2] if (1, 2) in edges else [])
        assert len(render(rows, watch.metrics).splitlines()) == 4
    finally:
        watch.destroy_node()
        g.close()


def parse_summary_line(line):
    """'cone 3: 123.4 m^2, 56 vertices, bounds [0, 1, 2, 3] m' -> (id, area, vertices or None, bounds)."""
    import re
    m = re.fullmatch(r"(?:cone|target) (\d+): ([\d.]+) m\^2(?:, (\d+) vertices)?, bounds \[([^\]]*)\] m", line)
    assert m, line
    return (int(m.group(1)), float(m.group(2)), None if m.group(3) is None else int(m.group(3)),
            [float(v) for v in m.group(4).split(",")])


def test_readable_summary_matches_the_sets_and_agents_leave_when_the_mission_ends(ros_context, tmp_path, keystore):
    import shapely
    from uav_search_agent.model.polygons import summary_of
    from uav_search_msgs.msg import EstimateSummary, MissionState
    uavs = [(1, 60.0, 150.0, math.pi / 2), (2, 120.0, 150.0, math.pi / 2)]
    path, _ = make_scenario(tmp_path, uavs)
    g = Graph(ros_context, keystore, path, [1, 2], duration=5.0)
    summaries, states = [], []
    g.probe.create_subscription(EstimateSummary, "/uav1/estimate_summary", summaries.append, 100)
    from uav_search_agent.ros.qos import latched
    g.probe.create_subscription(MissionState, "/world/mission", states.append, latched())
    try:
        g.run_to_end()
        spin_until(g.ex, lambda: summaries and summaries[-1].step == 9 and all(a.done for a in g.agents.values())
                   and states and states[-1].state == MissionState.FINISHED)
        assert all(a.exit_code == 0 for a in g.agents.values())
        assert states[-1].state == MissionState.FINISHED and states[-1].status == "completed"
        s, est = summaries[-1], g.agents[1].agent.estimator
        assert s.uav_id == 1 and s.targets_listed == len(est.targets) and len(s.unexplored_sets) == 8
        union = shapely.union_all([shapely.union_all(est.unexplored.pieces[l]) for l in range(8)]).area
        assert s.unexplored_area == pytest.approx(union, rel=1e-9)
        for l, line in enumerate(s.unexplored_sets):
            cone, area, n, bounds = parse_summary_line(line)
            want_area, want_n, want_bounds = summary_of(est.unexplored.pieces[l])
            assert cone == l + 1 and n == want_n and area == pytest.approx(want_area, abs=0.06)
            assert bounds == pytest.approx(want_bounds, abs=1e-3 * max(1.0, max(map(abs, want_bounds))))
        for line, (j, geom) in zip(s.target_sets, sorted(est.targets.items())):
            tid, area, _, bounds = parse_summary_line(line)
            assert tid == j and area == pytest.approx(geom.area, abs=0.06)
        assert len(s.target_sets) == len(est.targets)
    finally:
        g.close()


def test_a_silent_uav_costs_one_timeout_and_its_neighbour_plans_after_wait_timeout(ros_context, tmp_path, keystore):
    """UAV 2 is on the graph but never answers (a hung agent): step 0 and step 1
    end on control_timeout, then UAV 2 is lost-link and not waited for; UAV 1,
    its neighbour, plans after wait_timeout at step 0 and 1 and then no longer waits."""
    import rclpy
    from uav_search_agent.ros.qos import STEP
    from uav_search_msgs.msg import ControlCommand, Observation, PlannedInputs, RelayNotice, SharedEstimate
    uavs = [(1, 60.0, 150.0, math.pi / 2), (2, 100.0, 150.0, math.pi / 2)]
    path, _ = make_scenario(tmp_path, uavs)
    # control_timeout well above UAV 1's wait_timeout + step on a loaded machine: at 0.6 s a load
    # spike made UAV 1 late in both timed-out steps, lost-link too, and then never waited for
    g = Graph(ros_context, keystore, path, [1], duration=3.0, fleet_ids=[1, 2], agent_overrides=[("wait_timeout", 0.3)],
              control_timeout=1.5)
    hung = rclpy.create_node("agent", namespace="/uav2", context=ros_context)
    pubs = [hung.create_publisher(t, f"/uav2/{n}", STEP) for t, n in
            ((ControlCommand, "control"), (SharedEstimate, "outbox/estimate"), (PlannedInputs, "outbox/plan"))]
    hung.create_subscription(Observation, "/uav2/observation", lambda m: None, STEP)
    hung.create_subscription(RelayNotice, "/uav2/relay_notice", lambda m: None, STEP)
    for n in ("inbox/estimate", "inbox/plan"):
        hung.create_subscription(SharedEstimate if "estimate" in n else PlannedInputs, f"/uav2/{n}", lambda m: None, STEP)
    g.ex.add_node(hung)
    try:
        g.run_to_end(timeout=60)
        w = g.world
        assert len(w.records) == 6 and all(r["invariant_violations"] == 0 for r in w.records)
        assert w.loop.timeouts == 2 and w.loop.lost == {2}
        # UAV 2 misses all 6; UAV 1 is never late but in the two steps that ended on the timeout, where a
        # loaded machine may hold its control past control_timeout (it plans after wait_timeout there)
        missed = w.summary["missed_controls_by_uav"]
        assert missed["2"] == 6 and missed.get("1", 0) <= 2 and w.summary["lost_link"] == [2]
        assert g.agents[1].agent_step.waits_timed_out == 2     # steps 0 and 1; then 2 is no longer its neighbour
    finally:
        hung.destroy_node()
        del pubs
        g.close()
