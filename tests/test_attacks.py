"""Issue 8's attacks on messages, each by a rogue rclpy node on the same domain
publishing on the real topics of a world + agents graph (test_nodes.Graph), and
one hypothesis property test per inbound message type at each receiver.

Each attack asserts the logged reason, that the victim ends exactly where an
undisturbed run of the same scenario ends (the missions are deterministic:
same seed, same mission), 0 invariant violations and a completed mission.
The crash, stall and restart rows are in test_launcher.py and test_nodes.py."""
import array
import copy
import math
import struct
import time
import tracemalloc
from collections import Counter

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings, strategies as st
from shapely.geometry import box

from helpers import spin_until
from test_nodes import Graph, make_scenario, signed
from uav_search_agent.ros import estimate_messages

UAVS = [(1, 60.0, 150.0, 0.0), (2, 90.0, 160.0, 0.0)]     # neighbours all mission long
DURATION, STEPS = 6.0, 12
MIB = 1 << 20


# --- helpers ----------------------------------------------------------------------------
def rogue_node(g, ctx):
    import rclpy
    node = rclpy.create_node("rogue", context=ctx)
    g.ex.add_node(node)
    return node


def publisher(node, cls, topic):
    from uav_search_agent.ros.qos import STEP
    return node.create_publisher(cls, topic, STEP)


def matched(g, pub, n):
    """Until ``n`` subscribers (the victim, the probe) match: nothing published is lost."""
    spin_until(g.ex, lambda: pub.get_subscription_count() >= n)


def rejected(node, kind, text, sender=any):
    """How many ``kind`` messages ``node`` rejected for a reason whose category holds ``text``."""
    return sum(n for (k, c, s), n in node.rejections.counts.items()
               if k == kind and text in c and (sender is any or s == sender))


def total(node):
    return sum(node.rejections.counts.values())


def all_explored(sender, step):
    """The forgery of the issue: every unexplored set empty, no targets."""
    from uav_search_msgs.msg import PolygonSet, SharedEstimate
    return SharedEstimate(sender_id=sender, step=step, unexplored_sets=[PolygonSet(bounds=[0.0] * 4) for _ in range(8)])


def rogue_keystore(tmp_path, keystore):
    """Keys for the same ids and the same (public) mission id, not the fleet's."""
    from uav_search_agent.protocol.signing import create_keystore, read_mission_id
    path = str(tmp_path / "rogue_keys")
    create_keystore(path, list(range(1, 9)), mission_id=read_mission_id(keystore))
    return path


# A run compared step by step with the undisturbed one waits for everything it waits for: a timeout
# that expired (a flood beside the suite's other worker on a loaded machine) would change the run.
PATIENT = dict(agent_overrides=[("wait_timeout", 60.0)], control_timeout=120.0)


def undisturbed(ctx, keystore, path):
    """The same mission with nobody attacking: what the victims must end with."""
    g = Graph(ctx, keystore, path, [1, 2], DURATION, **PATIENT)
    try:
        g.run_to_end()
        return {"records": copy.deepcopy(g.world.records), "inbox": {i: list(v) for i, v in g.inbox.items()},
                "estimators": {i: a.agent.estimator for i, a in g.agents.items()}}
    finally:
        g.close()


def completed_soundly(g):
    g.run_to_end()
    rec = g.world.records
    assert len(rec) == STEPS and sum(r["invariant_violations"] for r in rec) == 0
    assert g.world.summary["status"] == "completed" and not g.world.summary["failed"]


def same_estimator(e, base):
    assert np.all(shapely.equals_exact(e.unexplored.pieces, base.unexplored.pieces, 0.0))
    assert e.targets.keys() == base.targets.keys()
    assert all(shapely.equals_exact(e.targets[j], base.targets[j], 0.0) for j in e.targets)


def unchanged_by_the_attack(g, base):
    """Every UAV's sets and track, and the world's metrics, as in the undisturbed run."""
    assert g.world.records == base["records"]         # Fig. 5 metrics and every UAV's state, step by step
    for i, a in g.agents.items():
        same_estimator(a.agent.estimator, base["estimators"][i])


@pytest.fixture
def scenario(tmp_path):
    return make_scenario(tmp_path, UAVS)[0]


# --- the attacks of issue 8's table --------------------------------------------------------
def test_unsigned_all_explored_estimate_before_the_start_and_mid_mission_is_rejected(ros_context, keystore,
                                                                                     scenario):
    from uav_search_msgs.msg import SharedEstimate
    base = undisturbed(ros_context, keystore, scenario)
    g = Graph(ros_context, keystore, scenario, [1, 2], DURATION, **PATIENT)
    victim = g.agents[1]
    rogue = rogue_node(g, ros_context)
    pub = publisher(rogue, SharedEstimate, "/uav1/inbox/estimate")
    try:
        g.ex.remove_node(g.world)                      # the world has not started
        initial = victim.agent.estimator.unexplored.pieces.copy()
        matched(g, pub, 2)
        pub.publish(all_explored(2, 0))
        spin_until(g.ex, lambda: total(victim) == 1)
        assert victim.rejections.last == ("estimate", "unsigned message (no 64-byte signature)")
        assert not g.world.loop.started and victim.agent_step.step is None and victim.agent_step.estimates == {}
        assert np.all(shapely.equals_exact(victim.agent.estimator.unexplored.pieces, initial, 0.0))
        g.ex.add_node(g.world)
        spin_until(g.ex, lambda: (victim.agent_step.step or 0) >= 4)
        for step in (victim.agent_step.step, victim.agent_step.step + 1):
            pub.publish(all_explored(2, step))
        spin_until(g.ex, lambda: total(victim) == 3)
        assert rejected(victim, "estimate", "unsigned message") == 3
        completed_soundly(g)
        unchanged_by_the_attack(g, base)
        assert victim.agent.estimator.unexplored_area() > 0
    finally:
        g.close()


def test_all_explored_signed_by_keys_outside_the_fleet_and_restamped_replays_are_rejected(ros_context, keystore,
                                                                                          scenario, tmp_path):
    """Senders 2-4 with keys not in the fleet (3 and 4 are refused on the head, before
    any signature check); a genuine estimate re-stamped to a later step fails its
    signature; replayed unchanged it is dropped unverified (issue 17: already verified)."""
    from rclpy.serialization import deserialize_message, serialize_message
    from uav_search_agent.ros.qos import STEP
    from uav_search_msgs.msg import SharedEstimate
    rogue_keys = rogue_keystore(tmp_path, keystore)
    g = Graph(ros_context, keystore, scenario, [1, 2], DURATION)
    victim = g.agents[1]
    rogue = rogue_node(g, ros_context)
    pub = publisher(rogue, SharedEstimate, "/uav1/inbox/estimate")
    genuine = []
    rogue.create_subscription(SharedEstimate, "/uav1/inbox/estimate", genuine.append, STEP, raw=True)
    try:
        spin_until(g.ex, lambda: (victim.agent_step.step or 0) >= 4 and pub.get_subscription_count() >= 3)
        k = victim.agent_step.step
        for n, sender in enumerate((2, 3, 4), 1):
            pub.publish(signed(rogue_keys, sender, all_explored(sender, k + 1), "estimate", k + 1))
            spin_until(g.ex, lambda: total(victim) == n)
            assert victim.rejections.last == ("estimate", f"estimate from UAV {sender}, not in the fleet" if sender > 2
                                              else f"estimate rejected: bad signature from sender 2 for estimate "
                                                   f"step {k + 1}")
        old_raw = next(r for r in genuine if deserialize_message(r, SharedEstimate).step == 1)
        restamped = deserialize_message(old_raw, SharedEstimate)
        restamped.step = k + 1                         # the genuine signature kept
        pub.publish(serialize_message(restamped))
        spin_until(g.ex, lambda: total(victim) == 4)
        assert victim.rejections.last == ("estimate", f"estimate rejected: bad signature from sender 2 for estimate "
                                                      f"step {k + 1}")
        late = victim.agent_step.late_fused
        pub.publish(old_raw)                           # replayed unchanged: fused once already, dropped
        spin_until(g.ex, lambda: total(victim) == 5)
        assert "already verified" in victim.rejections.last[1] and victim.agent_step.late_fused == late
        completed_soundly(g)
        assert victim.agent.estimator.unexplored_area() > 0
    finally:
        g.close()


def test_forged_target_lists_are_rejected(ros_context, keystore, scenario, tmp_path):
    """Targets 1-10 in a 1 m box with a genuine estimate's unexplored sets: unsigned, and signed by a rogue key."""
    from uav_search_agent.ros.codec import polygon_set_msg
    from uav_search_msgs.msg import SharedEstimate, TargetEstimate
    rogue_keys = rogue_keystore(tmp_path, keystore)
    base = undisturbed(ros_context, keystore, scenario)
    g = Graph(ros_context, keystore, scenario, [1, 2], DURATION, **PATIENT)
    victim = g.agents[1]
    rogue = rogue_node(g, ros_context)
    pub = publisher(rogue, SharedEstimate, "/uav1/inbox/estimate")
    try:
        spin_until(g.ex, lambda: (victim.agent_step.step or 0) >= 3 and pub.get_subscription_count() >= 2)
        k = victim.agent_step.step
        forged = estimate_messages.estimate_msg(2, k + 1, g.agents[2].agent.estimate())
        one_metre = polygon_set_msg(box(150, 150, 151, 151))
        forged.targets = [TargetEstimate(target_id=j, set=one_metre) for j in range(1, 11)]
        pub.publish(copy.deepcopy(forged))
        pub.publish(signed(rogue_keys, 2, forged, "estimate", k + 1))
        spin_until(g.ex, lambda: total(victim) == 2)
        assert rejected(victim, "estimate", "unsigned message") == 1
        assert victim.rejections.last == ("estimate", f"estimate rejected: bad signature from sender 2 for estimate "
                                                      f"step {k + 1}")
        completed_soundly(g)
        unchanged_by_the_attack(g, base)
    finally:
        g.close()


def test_a_rogue_publisher_on_an_outbox_is_not_relayed(ros_context, keystore, scenario, tmp_path):
    """Estimates claiming UAV 1 on /uav1/outbox/estimate: unsigned, signed by a rogue key,
    and signed by UAV 2's own key: the world verifies by UAV 1's key (or, once UAV 1's own
    estimate for the step is in, drops them unverified: not newer), relays none of them."""
    from uav_search_agent.ros.qos import STEP
    from uav_search_msgs.msg import SharedEstimate
    rogue_keys = rogue_keystore(tmp_path, keystore)
    base = undisturbed(ros_context, keystore, scenario)
    g = Graph(ros_context, keystore, scenario, [1, 2], DURATION, **PATIENT)
    rogue = rogue_node(g, ros_context)
    pub = publisher(rogue, SharedEstimate, "/uav1/outbox/estimate")
    relayed = []
    rogue.create_subscription(SharedEstimate, "/uav2/inbox/estimate", relayed.append, STEP, raw=True)
    w = g.world
    try:
        spin_until(g.ex, lambda: w.world.step_index >= 3 and pub.get_subscription_count() >= 1)
        k = w.world.step_index
        forgeries = [all_explored(1, k)]
        forgeries += [signed(ks, sender, all_explored(1, k), "estimate", k) for ks, sender in ((rogue_keys, 1),
                                                                                             (keystore, 2))]
        for n, m in enumerate(forgeries, 1):
            pub.publish(m)
            spin_until(g.ex, lambda: total(w) == n)
        assert rejected(w, "estimate", "on UAV #'s topic: unsigned message", sender=1) == 1
        assert rejected(w, "estimate", "on UAV #'s topic: estimate rejected: bad signature from sender #",
                        sender=1) + rejected(w, "estimate", "not newer than the last verified", sender=1) == 2
        completed_soundly(g)
        assert w.summary["rejections"]["by_sender"]["estimate"] == {"1": 3}
        assert sorted(g.inbox[2]) == sorted(base["inbox"][2])      # the genuine copies, one per step, nothing else
        assert not set(relayed) & set(forgeries[1:])
        unchanged_by_the_attack(g, base)
    finally:
        g.close()


def test_a_rogue_control_right_after_the_agents_own_is_never_applied(ros_context, keystore, scenario):
    """After each of UAV 1's controls, a rogue one for the same step with the largest
    input: unsigned, and signed by UAV 2's key (dropped unverified: not newer than UAV 1's
    own). The world's UAV tracks are the undisturbed ones."""
    from uav_search_agent.ros.qos import STEP
    from uav_search_msgs.msg import ControlCommand
    base = undisturbed(ros_context, keystore, scenario)
    g = Graph(ros_context, keystore, scenario, [1, 2], DURATION, **PATIENT)
    rogue = rogue_node(g, ros_context)
    pub = publisher(rogue, ControlCommand, "/uav1/control")
    sent = []
    u_max = g.world.model.dynamics.input_bound

    def after_the_agents_own(m):
        if m.uav_id == 1 and not sent.count(m.step):   # the agent's own (the rogue hears itself too)
            sent.extend([m.step, m.step])
            pub.publish(ControlCommand(uav_id=1, step=m.step, input=u_max))
            pub.publish(signed(keystore, 2, ControlCommand(uav_id=1, step=m.step, input=-u_max), "control", m.step))

    rogue.create_subscription(ControlCommand, "/uav1/control", after_the_agents_own, STEP)
    w = g.world
    try:
        spin_until(g.ex, lambda: pub.get_subscription_count() >= 2)  # the world and the rogue itself
        completed_soundly(g)
        spin_until(g.ex, lambda: len(sent) == 2 * STEPS and total(w) == len(sent))
        assert rejected(w, "control", "on UAV #'s topic: unsigned message", sender=1) == STEPS
        assert rejected(w, "control", "on UAV #'s topic: dropped unverified: control of UAV # for step #, not "
                                      "newer than the last verified (#)", sender=1) == STEPS
        assert w.summary["missed_controls"] == 0
        unchanged_by_the_attack(g, base)
    finally:
        g.close()


def test_plans_with_absurd_start_states_from_a_fleet_key_are_rejected_by_bounds(ros_context, keystore, scenario):
    """A compromised UAV 2 signs plans starting at x = 1e300, altitude 1e6 and 3000 m:
    rejected by bounds at the agent and at the world, quickly, without growing memory,
    and the mission runs as undisturbed (no step timed out, no wait timed out)."""
    from uav_search_agent.ros import messages as mc
    from uav_search_agent.model.dynamics import UavState
    from uav_search_msgs.msg import PlannedInputs
    base = undisturbed(ros_context, keystore, scenario)
    g = Graph(ros_context, keystore, scenario, [1, 2], DURATION, **PATIENT)
    victim, w = g.agents[1], g.world
    rogue = rogue_node(g, ros_context)
    to_agent = publisher(rogue, PlannedInputs, "/uav1/inbox/plan")
    to_world = publisher(rogue, PlannedInputs, "/uav2/outbox/plan")
    absurd = [(UavState(1e300, 150.0, 100.0), "|state.x| = 1e+300 m exceeds 1e+06 m"),
              (UavState(150.0, 150.0, 1e6), "state.z = 1e+06 m is outside 100 +- 10 m"),
              (UavState(150.0, 150.0, 3000.0), "state.z = 3000 m is outside 100 +- 10 m")]
    try:
        spin_until(g.ex, lambda: (victim.agent_step.step or 0) >= 3 and victim.agent_step.planned
                   and to_agent.get_subscription_count() >= 1
                   and to_world.get_subscription_count() >= 1)
        k, kw = victim.agent_step.step, w.world.step_index
        tracemalloc.start()
        worst = 0.0
        for start, reason in absurd:
            for node, call, step in ((victim, victim.on_plan, k), (w, lambda raw: w.on_plan(2, raw), kw)):
                raw = signed(keystore, 2, mc.plan_msg(2, step, start, [0.0] * 6), "plan", step)
                unlimited(node)                        # UAV 2's own plan for the step may be in: not newer
                t0 = time.perf_counter()
                call(raw)
                worst = max(worst, time.perf_counter() - t0)
                prefix = "UAV 2: " if node is w else ""
                assert node.rejections.last == ("plan", f"{prefix}rejected: {reason}")
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert worst < w.period, f"a rejection took {worst:.3f} s, longer than a step"
        assert peak < 4 * MIB, f"rejecting absurd plans allocated {peak / MIB:.1f} MiB"
        assert rejected(victim, "plan", "rejected: ", sender=2) == 3
        assert rejected(w, "plan", "rejected: ", sender=2) == 3
        for start, _ in absurd:                        # and the same over DDS, from the rogue node
            current = victim.agent_step.step
            to_agent.publish(signed(keystore, 2, mc.plan_msg(2, current, start, [0.0] * 6), "plan", current))
            step = w.world.step_index
            to_world.publish(signed(keystore, 2, mc.plan_msg(2, step, start, [0.0] * 6), "plan", step))
        spin_until(g.ex, lambda: total(victim) == 6 and total(w) == 6)
        assert rejected(victim, "plan", "rejected: ", sender=2) + rejected(victim, "plan", "already verified") == 6
        completed_soundly(g)
        assert w.loop.timeouts == 0 and w.summary["missed_controls"] == 0
        assert all(a.agent_step.waits_timed_out == 0 for a in g.agents.values())
        unchanged_by_the_attack(g, base)
    finally:
        g.close()


def big_estimate(sender, step, template, targets=60, vertices=19999):
    """A well-formed estimate of about 19 MB: ``targets`` phantom targets with ``vertices``-vertex sets."""
    from uav_search_agent.ros.codec import polygon_set_msg
    from uav_search_msgs.msg import TargetEstimate
    t = np.linspace(0, 2 * np.pi, vertices, endpoint=False)
    ring = shapely.Polygon(np.column_stack((150 + 50 * np.cos(t), 150 + 50 * np.sin(t))))
    m = copy.deepcopy(template)
    m.sender_id, m.step = sender, step
    m.targets = [TargetEstimate(target_id=j, set=polygon_set_msg(ring)) for j in range(1, targets + 1)]
    return m


def test_a_19_mb_estimate_is_rejected_by_size_before_deserialization_and_never_relayed(ros_context, keystore,
                                                                                        scenario, monkeypatch):
    """Signed by a fleet key (a compromised UAV), sent to both agents and to the world:
    each rejects it by its size without deserializing it; the world relays nothing of it."""
    from uav_search_agent.ros import signing as ros_signing
    from uav_search_agent.ros.qos import STEP
    from uav_search_msgs.msg import SharedEstimate
    deserialized = []
    real = ros_signing.deserialize_message
    monkeypatch.setattr(ros_signing, "deserialize_message",
                        lambda raw, cls: deserialized.append(len(raw)) or real(raw, cls))
    base = undisturbed(ros_context, keystore, scenario)
    g = Graph(ros_context, keystore, scenario, [1, 2], DURATION, **PATIENT)
    w = g.world
    rogue = rogue_node(g, ros_context)
    to_agents = {i: publisher(rogue, SharedEstimate, f"/uav{i}/inbox/estimate") for i in (1, 2)}
    to_world = publisher(rogue, SharedEstimate, "/uav2/outbox/estimate")    # the world would relay it to UAV 1
    inbox_sizes = {1: [], 2: []}
    for i in (1, 2):
        rogue.create_subscription(SharedEstimate, f"/uav{i}/inbox/estimate",
                                  lambda raw, i=i: inbox_sizes[i].append(len(raw)), STEP, raw=True)
    try:
        spin_until(g.ex, lambda: w.world.step_index >= 3 and to_world.get_subscription_count() >= 1
                   and all(p.get_subscription_count() >= 3 for p in to_agents.values()))
        k = w.world.step_index
        template = estimate_messages.estimate_msg(1, k, g.agents[1].agent.estimate())
        big = {i: signed(keystore, i, big_estimate(i, k, template), "estimate", k) for i in (1, 2)}
        assert 19 * 10**6 < len(big[1]) < 20 * 10**6
        to_agents[1].publish(big[2])                   # "from UAV 2" to UAV 1
        to_agents[2].publish(big[1])                   # "from UAV 1" to UAV 2
        to_world.publish(big[2])
        spin_until(g.ex, lambda: all(total(a) == 1 for a in g.agents.values()) and total(w) == 1, timeout=60)
        for i, sender in ((1, 2), (2, 1)):
            assert g.agents[i].rejections.last == (
                "estimate", f"estimate of {len(big[sender])} bytes exceeds bounds.max_message_bytes {MIB}")
        assert w.rejections.last == (
            "estimate", f"on UAV 2's topic: estimate of {len(big[2])} bytes exceeds bounds.max_message_bytes {MIB}")
        completed_soundly(g)
        assert deserialized and max(deserialized) <= MIB
        # in each inbox the one the rogue sent there itself, and no relayed copy
        assert all(sum(n > MIB for n in sizes) == 1 for sizes in inbox_sizes.values()), inbox_sizes
        unchanged_by_the_attack(g, base)
    finally:
        g.close()


# --- property tests: every inbound type at each receiver ------------------------------------
# Raw bytes as a node gets them: garbage, corrupted signed messages, and well-formed
# messages with random fields (NaN, inf, huge, near the bounds) signed by a fleet key, so
# the content checks run, not only the signature. Called on nodes that are not spinning.
EXAMPLES = 1000
PROPERTY = settings(max_examples=EXAMPLES, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
NUMBERS = st.one_of(st.floats(), st.sampled_from([0.0, -0.0, 1e300, -1e300, 1e6, 3000.0, 110.0, 100.0, 150.0,
                                                  math.nan, math.inf, -math.inf, 5e-324]),
                    st.floats(-400.0, 700.0))


def small_ints(top, near=()):
    near = [min(max(v, 0), top) for v in near] or [0]
    return st.one_of(st.sampled_from(near), st.integers(0, 12), st.integers(0, top))


U32, U64 = 2**32 - 1, 2**64 - 1


@pytest.fixture
def paused(ros_context, keystore, scenario):
    """World + UAVs 1, 2 run until UAV 1 planned step 1, then stop spinning."""
    from uav_search_agent.protocol.signing import load_signer
    g = Graph(ros_context, keystore, scenario, [1, 2], 600.0)
    try:
        one, two = g.agents[1].agent_step, g.agents[2].agent_step
        spin_until(g.ex, lambda: one.step == 1 and one.planned and two.planned)
        g.signers = {i: load_signer(keystore, i) for i in range(9)}
        yield g
    finally:
        g.close()


def raw_message(data, g, msg, kind, honest):
    """Bytes of ``msg`` (already randomised), signed mostly by ``honest`` (the key its
    sender field names), sometimes by another, unsigned, truncated or corrupted."""
    from rclpy.serialization import serialize_message
    from uav_search_agent.ros.signing import signed_bytes_of
    how = data.draw(st.sampled_from(["signed"] * 6 + ["other key", "unsigned", "truncated", "corrupted", "garbage"]))
    if how == "garbage":
        cdr_header = b"\x00\x01\x00\x00"
        return data.draw(st.one_of(st.binary(max_size=200), st.binary(max_size=200).map(lambda b: cdr_header + b)))
    if how == "unsigned":
        msg.signature = []
        return serialize_message(msg)
    signer = g.signers[honest if how != "other key" else data.draw(st.sampled_from(sorted(set(range(9)) - {honest})))]
    try:
        raw = signed_bytes_of(msg, kind, msg.step, signer)
    except RuntimeError:     # a plan with no inputs: rmw pads its CDR after the signature, so it cannot be signed
        msg.signature = []
        return serialize_message(msg)
    if how == "truncated":
        return raw[:data.draw(st.integers(0, len(raw) - 1))]
    if how == "corrupted":
        at = data.draw(st.integers(0, len(raw) - 4))
        return raw[:at] + data.draw(st.sampled_from([b"\xff\xff\xff\xff", b"\x00\x00\x00\x80", b"\x00\x00\x00\x00"])) \
            + raw[at + 4:]
    return raw


def random_state(data, m):
    """Randomise 1-3 fields of a UavState message, or (1 in 4) none, so that some pass the bounds."""
    if data.draw(st.integers(0, 3)) == 0:
        return
    for name in data.draw(st.sets(st.sampled_from(["x", "y", "z", "flight_path_angle", "heading", "yaw_rate",
                                                   "yaw_rate_derivative"]), min_size=1, max_size=3)):
        v = data.draw(NUMBERS)
        if name in ("x", "y", "z"):
            setattr(m.position, name, v)
        else:
            setattr(m, name, v)


def random_polygon_set(data, valid):
    """A PolygonSet: ``valid`` (a genuine one) as it is or with a wrong summary, a random box, or random bytes."""
    from uav_search_msgs.msg import PolygonSet
    how = data.draw(st.sampled_from(["valid", "summary", "box", "bytes"]))
    if how == "valid":
        return copy.deepcopy(valid)
    if how == "summary":
        s = copy.deepcopy(valid)
        s.area, s.vertex_count = data.draw(NUMBERS), data.draw(small_ints(U32))
        s.bounds = [data.draw(NUMBERS) for _ in range(4)]
        return s
    if how == "box":                 # any numbers, NaN too: WKB by hand (shapely refuses NaN rings)
        x, y, dx, dy = (data.draw(NUMBERS) for _ in range(4))
        ring = [(x, y), (x + dx, y), (x + dx, y + dy), (x, y + dy), (x, y)]
        wkb = struct.pack("<BIII", 1, 3, 1, 5) + b"".join(struct.pack("<dd", *p) for p in ring)
        return PolygonSet(wkb=array.array("B", wkb), area=dx * dy, vertex_count=4, bounds=[x, y, x + dx, y + dy])
    return PolygonSet(wkb=array.array("B", data.draw(st.binary(max_size=120))), bounds=[0.0] * 4)


def random_estimate(data, template, step):
    from uav_search_msgs.msg import TargetEstimate
    m = copy.deepcopy(template)
    m.sender_id = data.draw(small_ints(U32, near=[2, 2, 2, 1, 3, 9]))
    m.step = data.draw(small_ints(U64, near=[step - 1, step, step, step + 1, step + 2]))
    valid = template.unexplored_sets[0]
    if data.draw(st.booleans()):
        m.targets = [TargetEstimate(target_id=data.draw(small_ints(U32, near=[1, 5, 10, 1000, 1001])),
                                    set=random_polygon_set(data, valid))
                     for _ in range(data.draw(st.integers(0, 3)))]
    how = data.draw(st.sampled_from(["keep", "keep", "one", "count"]))
    if how == "one":
        m.unexplored_sets[data.draw(st.integers(0, 7))] = random_polygon_set(data, valid)
    elif how == "count":
        n = data.draw(st.sampled_from([0, 1, 7, 9, 65]))
        m.unexplored_sets = (list(m.unexplored_sets) * 9)[:n]
    return m


def random_plan(data, template, step):
    m = copy.deepcopy(template)
    m.uav_id = data.draw(small_ints(U32, near=[2, 2, 2, 1, 3, 9]))
    m.step = data.draw(small_ints(U64, near=[step - 1, step, step, step + 1, step + 2]))
    random_state(data, m.start_state)
    if data.draw(st.booleans()):
        m.inputs = data.draw(st.lists(st.one_of(NUMBERS, st.floats(-0.15, 0.15)), max_size=8))
    return m


def agent_snapshot(a):
    e = a.agent.estimator
    s = a.agent_step
    return (e.unexplored.pieces.copy(), dict(e.targets), s.step, dict(s.estimates), dict(s.plans), a.mission,
            a.done, a.exit_code, a.agent.state, s.neighbours, s.fused, s.planned, s.late_fused)


def assert_agent_unchanged(a, before):
    pieces, targets, *rest = before
    e = a.agent.estimator
    assert np.all(shapely.equals_exact(e.unexplored.pieces, pieces, 0.0))
    assert e.targets.keys() == targets.keys() and all(e.targets[j] is targets[j] for j in targets)
    now = agent_snapshot(a)[2:]
    assert all(x is y or x == y for x, y in zip(now, rest)), (now, rest)


OUTCOMES = {}      # test name -> Counter of "accepted" and of the rejections' categories


def outcome(name, node, rejected_now):
    from uav_search_agent.protocol.rejections import category
    OUTCOMES.setdefault(name, Counter())[
        category(node.rejections.last[1]) if rejected_now else "accepted"] += 1


def exercised(name, reasons=3):
    """Some messages were accepted, and well-signed ones rejected for ``reasons`` content reasons."""
    seen = OUTCOMES.pop(name)
    assert sum(seen.values()) >= EXAMPLES, seen
    content = [c for c in seen if c != "accepted" and not any(
        w in c for w in ("signature", "undeserializable", "unsigned", "unsignable"))]
    assert seen["accepted"] > 0 and len(content) >= reasons, seen


def unlimited(node):
    """A fresh admission without a budget: these properties explore content, not floods (test_floods.py)."""
    from uav_search_agent.protocol.admission import Admission
    node.inbound.admission = Admission(10**9, node.inbound.admission.newer_only)


def agent_property(data, g, call, make, name):
    """One generated message to UAV 1: nothing escapes; a rejected one changes nothing."""
    a = g.agents[1]
    unlimited(a)
    raw = make(data, a)
    before, n = agent_snapshot(a), total(a)
    call(raw)
    outcome(name, a, total(a) > n)
    if total(a) > n:
        assert_agent_unchanged(a, before)


def check_property(name, example, **exercised_kw):
    """Run ``example(data)`` on PROPERTY's generated examples, then check that they
    exercised acceptance and the content rejections (``exercised``)."""
    @PROPERTY
    @given(st.data())
    def run(data):
        example(data)

    run()
    exercised(name, **exercised_kw)


def fleet_key(sender):
    return sender if 0 <= sender <= 8 else 2


def test_property_observations_at_the_agent(paused):
    from uav_search_msgs.msg import Detection
    g = paused
    template = copy.deepcopy(g.agents[1].last_observation)
    w1, w2 = g.agents[1].agent.params.estimator.noise_bound

    def detection(data):
        y = [data.draw(st.one_of(st.floats(-50, 350), NUMBERS)) for _ in range(2)]
        fair = [y[0] - w1, y[1] - w2, y[0] + w1, y[1] + w2]
        return Detection(target_id=data.draw(small_ints(U32, near=[1, 3, 10, 1001])), measurement=y,
                         box=fair if data.draw(st.booleans()) else [data.draw(NUMBERS) for _ in range(4)])

    def make(data, a):
        m = copy.deepcopy(template)
        m.uav_id = data.draw(small_ints(U32, near=[1, 1, 1, 2]))
        k = a.agent_step.step
        m.step = data.draw(small_ints(U64, near=[k + 1, k + 1, k, k + 2]))
        random_state(data, m.state)
        m.detections = [detection(data) for _ in range(data.draw(st.integers(0, 3)))]
        m.neighbours = data.draw(st.sampled_from([[2], [2], [1, 2], [2, 3], [2, 2]]))
        return raw_message(data, g, m, "observation", 0)

    check_property("observations_at_the_agent", lambda data: agent_property(
        data, g, g.agents[1].on_observation, make, "observations_at_the_agent"))


def test_property_estimates_at_the_agent(paused):
    g = paused
    template = estimate_messages.estimate_msg(2, 1, g.agents[2].agent.estimate())

    def make(data, a):
        m = random_estimate(data, template, a.agent_step.step)
        return raw_message(data, g, m, "estimate", fleet_key(m.sender_id))

    check_property("estimates_at_the_agent", lambda data: agent_property(
        data, g, g.agents[1].on_estimate, make, "estimates_at_the_agent"))


def test_property_plans_at_the_agent(paused):
    from uav_search_agent.ros import messages as mc
    g = paused
    template = mc.plan_msg(2, 1, g.agents[2].agent.state, [0.0] * 6)

    def make(data, a):
        m = random_plan(data, template, a.agent_step.step)
        return raw_message(data, g, m, "plan", fleet_key(m.uav_id))

    check_property("plans_at_the_agent", lambda data: agent_property(
        data, g, g.agents[1].on_plan, make, "plans_at_the_agent"))


def test_property_mission_states_at_the_agent(paused):
    import json
    g = paused
    template = copy.deepcopy(g.agents[1].mission)

    def make(data, a):
        m = copy.deepcopy(template)
        m.state = data.draw(st.sampled_from([1, 1, 2, 0, 255]))
        m.status = data.draw(st.sampled_from(["", "completed", "aborted", "\u00e9" * 300]))
        m.step, m.steps = data.draw(small_ints(U64, near=[1, 2])), data.draw(small_ints(U64, near=[1200]))
        m.uav_ids = data.draw(st.lists(small_ints(U32, near=[1, 2]), max_size=4))
        m.mode = data.draw(st.sampled_from(["lockstep", "realtime", "x"]))
        m.period = data.draw(NUMBERS)
        m.region = [data.draw(NUMBERS) for _ in range(4)]
        if data.draw(st.booleans()):
            m.uav_model = data.draw(st.sampled_from(["", "{", "[]", "7", json.dumps({"dynamics.speed": 1.0}),
                                                     '{"dynamics.speed": 1%s}' % ("0" * 400), "1e999"]))
        return raw_message(data, g, m, "mission", 0)

    def example(data):
        a = g.agents[1]
        a.mission, a.done, a.exit_code = template, False, 0      # each example from a running node...
        if data.draw(st.integers(0, 3)) == 0:                   # ...or one that has not had the mission yet
            a.mission = None
        agent_property(data, g, a.on_mission, make, "mission_states_at_the_agent")

    # reasons: uav_model not a JSON object; the rest is the world's word
    check_property("mission_states_at_the_agent", example, reasons=1)


def world_snapshot(w):
    return (dict(w.controls), dict(w.estimates), dict(w.world.states), w.world.step_index, w.finished,
            {k: set(v) for k, v in w.loop.arrived.items()}, set(w.loop.lost), w.loop.step)


def world_property(data, g, make, callback, name):
    """One generated message on UAV i's topic: nothing escapes; a rejected one
    (counted for sender i: the metrics thread counts its own without one) changes nothing."""
    w = g.world
    unlimited(w)
    i = data.draw(st.sampled_from(w.ids))
    raw = make(data, i, w.world.step_index)
    before, n = world_snapshot(w), sum(c for (_, _, s), c in w.rejections.counts.items() if s == i)
    callback(w, i, raw)
    rejected_now = sum(c for (_, _, s), c in w.rejections.counts.items() if s == i) > n
    outcome(name, w, rejected_now)
    if rejected_now:
        now = world_snapshot(w)
        assert now[0] == before[0] and now[1].keys() == before[1].keys()
        assert all(now[1][j] is before[1][j] for j in now[1]) and now[2:] == before[2:]


def test_property_controls_at_the_world(paused):
    from uav_search_agent.ros import messages as mc
    g = paused

    def make(data, i, k):
        m = mc.control_msg(data.draw(small_ints(U32, near=[i, i, i, 3 - i])),
                           data.draw(small_ints(U64, near=[k, k, k - 1, k + 1])),
                           data.draw(st.one_of(NUMBERS, st.floats(-0.15, 0.15))))
        return raw_message(data, g, m, "control", i)

    check_property("controls_at_the_world", lambda data: world_property(
        data, g, make, lambda w, i, raw: w.on_control(i, raw), "controls_at_the_world"))


def test_property_estimates_at_the_world(paused):
    g = paused
    template = estimate_messages.estimate_msg(2, 1, g.agents[2].agent.estimate())

    def make(data, i, k):
        m = random_estimate(data, template, k)
        m.sender_id = data.draw(st.sampled_from([i, i, i, m.sender_id]))
        return raw_message(data, g, m, "estimate", i)

    # reasons: its claimed sender and step; the receivers check the content
    check_property("estimates_at_the_world", lambda data: world_property(
        data, g, make, lambda w, i, raw: w.on_estimate(i, raw), "estimates_at_the_world"), reasons=2)


def test_property_plans_at_the_world(paused):
    from uav_search_agent.ros import messages as mc
    g = paused
    template = mc.plan_msg(2, 1, g.agents[2].agent.state, [0.0] * 6)

    def make(data, i, k):
        m = random_plan(data, template, k)
        m.uav_id = data.draw(st.sampled_from([i, i, i, m.uav_id]))
        return raw_message(data, g, m, "plan", i)

    check_property("plans_at_the_world", lambda data: world_property(
        data, g, make, lambda w, i, raw: w.on_plan(i, raw), "plans_at_the_world"))
