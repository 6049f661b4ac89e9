"""Issue 17 item 1, floods cost almost nothing: the CDR head reader on bytes of
real messages, the admission rules (dedupe, window, newer-only, budget), and a
flood of replayed genuine estimates onto a lockstep mission: every replay is
dropped before decoding and the mission ends exactly as without it."""
import copy

import pytest

from test_attacks import PATIENT, STEPS, UAVS, completed_soundly, undisturbed, unchanged_by_the_attack
from test_nodes import Graph, make_scenario


@pytest.fixture
def fleet(tmp_path, keystore):
    from uav_search_agent.protocol.signing import load_signer, load_verifier
    return {i: load_signer(keystore, i) for i in range(3)}, load_verifier(keystore)


def messages():
    """(kind, message, the UAV its head names) of every signed type, with awkward string lengths."""
    from uav_search_agent.ros import messages as mc
    from uav_search_agent.model.dynamics import UavState
    from uav_search_msgs.msg import ControlCommand, MissionState, Observation, SharedEstimate
    state = UavState(1.0, 2.0, 100.0)
    mission = MissionState(state=2, status="completed", mission_id="m" * 7, mode="lockstep", period=0.5, step=77,
                           steps=1200, uav_ids=[1, 2], uav_model="{}")
    mission.header.frame_id = "map"
    obs = Observation(uav_id=2, step=2**40 + 3, neighbours=[1])
    obs.header.frame_id = "a-frame-of-odd-length"
    return [("estimate", SharedEstimate(sender_id=2, step=9, state_digest=[1] * 16), 2),
            ("plan", mc.plan_msg(1, 31, state, [0.0] * 6), 1),
            ("control", ControlCommand(uav_id=2, step=0, input=0.1), 2),
            ("observation", obs, 2),
            ("mission", mission, 0)]


@pytest.mark.parametrize("kind,msg,uav", messages(), ids=lambda v: v if isinstance(v, str) else "")
def test_the_head_of_real_messages_names_their_uav_and_step_and_the_signed_bytes_verify(fleet, kind, msg, uav):
    from uav_search_agent.protocol.cdr_head import read_head
    from uav_search_agent.ros.signing import signed_bytes_of
    signers, verifier = fleet
    signer = 0 if kind in ("observation", "mission") else uav
    raw = signed_bytes_of(msg, kind, msg.step, signers[signer])
    head = read_head(raw, kind)
    assert (head.uav, head.step, head.signature) == (uav, msg.step, raw[-64:])
    verifier.verify(kind, signer, head.step, head.signed, head.signature)       # no re-serialization


def test_heads_that_cannot_be_read_are_refused_with_a_reason(fleet):
    from rclpy.serialization import serialize_message
    from uav_search_agent.protocol.cdr_head import HeadError, read_head
    from uav_search_agent.ros.signing import signed_bytes_of
    kind, msg, _ = messages()[0]
    raw = signed_bytes_of(copy.deepcopy(msg), kind, msg.step, fleet[0][2])
    msg.signature = []
    for bad, reason in [(serialize_message(msg), "unsigned"), (b"", "encapsulation none"),
                        (b"\x01" + raw[1:], "not little-endian"), (raw[:4] + raw[-68:], "truncated")]:
        with pytest.raises(HeadError, match=reason):
            read_head(bad, kind)


class H:
    """A head as cdr_head.Head gives it."""
    def __init__(self, uav, step, signature=b"s"):
        self.uav, self.step, self.signature = uav, step, signature


def test_admission_drops_replays_old_steps_and_what_is_over_budget_and_only_verified_heads_count():
    from uav_search_agent.protocol.admission import Admission
    a = Admission(max_per_step=3)
    a.begin(5, 0)
    assert a.refusal("estimate", H(2, 5), 0, 10) is None
    a.verified("estimate", H(2, 5))
    assert "already verified" in a.refusal("estimate", H(2, 5), 0, 10)          # a replay
    assert "already verified" in a.refusal("estimate", H(2, 5, b"other"), 0, 10)  # one estimate per step
    a.verified("mission", H(0, 5))
    assert a.refusal("mission", H(0, 5, b"other"), 0, 10) is None              # another body: checked
    assert "outside 4..10" in a.refusal("estimate", H(2, 3), 4, 10)
    assert a.refusal("estimate", H(3, 5), 0, 10) is None                       # another link, its own budget
    assert a.refusal("estimate", H(2, 8), 0, 10) is None                       # second check of (estimate, 2)
    assert a.refusal("estimate", H(2, 9), 0, 10) is None                       # third
    assert "max_per_step 3" in a.refusal("estimate", H(2, 7), 0, 10)
    assert all(a.refusal("estimate", H(2, s), 0, 10) is None for s in (6, 6, 6, 6, 6))  # awaited: never cut
    assert a.refusal("plan", H(2, 7), 0, 10) is None                           # per topic
    a.begin(6, 6)                                                             # next step: fresh budget...
    assert a.refusal("estimate", H(2, 8), 0, 10) is None
    assert a.refusal("estimate", H(2, 5), 0, 10) is None                       # ...and step 5 forgotten
    assert dict(a.dropped) == {"duplicate": 2, "outside": 1, "budget": 1}


def test_newer_only_links_drop_what_is_not_newer_than_the_last_verified():
    from uav_search_agent.protocol.admission import Admission
    a = Admission(max_per_step=100, newer_only=True)
    a.begin(0, 0)
    assert a.refusal("control", H(1, 4), 0, 10) is None        # checked, failed: nothing remembered
    assert a.refusal("control", H(1, 4), 0, 10) is None
    a.verified("control", H(1, 4))
    assert "not newer than the last verified (4)" in a.refusal("control", H(1, 4), 0, 10)
    assert "not newer" in a.refusal("control", H(1, 3), 0, 10)
    assert a.refusal("control", H(1, 5), 0, 10) is None
    assert a.refusal("estimate", H(1, 4), 0, 10) is None       # each kind its own link
    assert not a.seen


def test_rejections_are_counted_without_scanning_the_counts():
    from uav_search_agent.protocol.rejections import RejectionLog
    lines = []
    log = RejectionLog(lines.append, interval=1e9, clock=lambda: 0.0)
    for k in range(2000):
        log.reject("estimate", f"UAV 1 for step {k}, outside {k}..{k + 1}", 1)
    assert len(lines) == 1 and log.summary()["estimate"] == {"UAV # for step #, outside #..#": 2000}


# --- a flood of replays on a lockstep mission ---------------------------------------------
class Replayer:
    """Captures UAV 1's and UAV 2's genuine signed estimates and replays UAV 1's latest onto
    /uav1/outbox/estimate and, cycling, UAV 2's onto /uav1/inbox/estimate: a burst on every
    new capture (so every step is flooded, however busy the machine) and one more pair every 5 ms;
    ``flooded``: the steps (of UAV 1's latest) during which it replayed."""

    BURST = 20

    def __init__(self, g, ctx):
        import rclpy
        from uav_search_agent.ros.qos import STEP
        from uav_search_msgs.msg import SharedEstimate
        self.node = rclpy.create_node("replayer", context=ctx)
        g.ex.add_node(self.node)
        self.captured = {1: [], 2: []}
        for i in (1, 2):
            self.node.create_subscription(SharedEstimate, f"/uav{i}/outbox/estimate",
                                          lambda raw, i=i: self.capture(i, raw), STEP, raw=True)
        self.outbox = self.node.create_publisher(SharedEstimate, "/uav1/outbox/estimate", STEP)
        self.inbox = self.node.create_publisher(SharedEstimate, "/uav1/inbox/estimate", STEP)
        self.sent, self.flooded = 0, set()
        self.node.create_timer(0.005, self.replay)

    def capture(self, i, raw):
        if raw in self.captured[i]:                     # its own replays come back on /uav1/outbox
            return
        self.captured[i].append(raw)
        for _ in range(self.BURST):
            self.replay()

    def replay(self):
        from uav_search_agent.protocol.cdr_head import read_head
        if self.captured[1] and self.captured[2]:
            self.outbox.publish(self.captured[1][-1])
            self.inbox.publish(self.captured[2][self.sent % len(self.captured[2])])
            self.sent += 2
            self.flooded.add(read_head(self.captured[1][-1], "estimate").step)


def counting_deserializations(monkeypatch):
    """Counts what the agent and world nodes deserialize, by kind."""
    from collections import Counter
    import uav_search_agent.ros.agent_node as agent_node
    import uav_search_world.world_node as world_node
    counts = Counter()
    for module in (agent_node, world_node):
        real = module.deserialized

        def counted(raw, cls, kind, real=real, name=module.__name__):
            counts[(name.rsplit(".", 1)[1], kind)] += 1
            return real(raw, cls, kind)
        monkeypatch.setattr(module, "deserialized", counted)
    return counts


def estimates(counts):
    """The estimates deserialized (the last plans and the FINISHED may reach an agent after the world ended)."""
    return {key: n for key, n in counts.items() if key[1] == "estimate"}


def test_replayed_genuine_estimates_are_dropped_before_decoding_and_change_nothing(ros_context, keystore,
                                                                                    tmp_path, monkeypatch):
    path = make_scenario(tmp_path, UAVS)[0]
    counts = counting_deserializations(monkeypatch)
    base = undisturbed(ros_context, keystore, path)
    base_counts = estimates(counts)
    counts.clear()
    g = Graph(ros_context, keystore, path, [1, 2], 6.0, **PATIENT)
    try:
        r = Replayer(g, ros_context)
        completed_soundly(g)
        unchanged_by_the_attack(g, base)
        assert g.inbox[2] == base["inbox"][2]                   # every genuine copy relayed, none more
        assert estimates(counts) == base_counts                  # not one replay deserialized,
        assert ("world_node", "estimate") not in counts         # and the world relays bytes, decoding none
        world, uav1 = g.world.inbound.admission.dropped, g.agents[1].inbound.admission.dropped
        assert len(r.flooded) >= STEPS // 2               # replays through the mission (not a count of the wall clock)
        assert world["old"] > 0 and uav1["duplicate"] + uav1["outside"] > 0
        assert world["old"] + uav1["duplicate"] + uav1["outside"] <= r.sent
    finally:
        g.close()


def test_the_flood_benchmark_reads_its_figures_from_a_missions_files(tmp_path):
    import json
    from uav_search_tools.flood import figures
    summary = {"real_time_factor": 0.9, "missed_controls": 3, "steps": 40, "simulated_time": 20.0,
               "usage": {"peak_rss_mib": 100.0}, "rejections": {"control": {"a": 5}, "by_sender": {"control": {"1": 5}}},
               "agents": {"uav1": {"usage": {"peak_rss_mib": 120.0}, "rejections": {"estimate": {"b": 7}}}}}
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    (tmp_path / "metrics.jsonl").write_text("{}\n" * 40)
    assert figures(str(tmp_path), 30.0) == {"rtf": 0.9, "missed": 3, "measured": 40, "flown": 60,
                                            "rss": {"uav1": 120.0, "world": 100.0}, "rejections": 12}
