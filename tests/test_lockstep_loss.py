"""Lockstep with loss at the clean speed, and the world's heartbeat.

The relay simulates the radio, so in lockstep it knows what it lost or delayed
and says so at once (RelayNotice); the receiver's step stops waiting for it
instead of waiting its wait_timeout. ROS-free: the links say exactly which
receivers no copy reaches this step, the relay's notices are those and only
those (never for a late message, never in realtime), the step does not wait
for what is not coming and still waits for what is, and the heartbeat keeps an
agent through a long step but a replayed one does not. Multi-process: a short
lockstep mission with 30% loss, delay and duplication has no wait that timed
out; a stalled agent's long step does not make the others leave."""
import itertools
import json
import signal
import subprocess
import time

import pytest

from uav_search_agent.protocol.message_bounds import MessageBounds
from uav_search_agent.world_watch import WorldWatch
from uav_search_world.link_faults import FaultyLinks, LinkFaultParams
from uav_search_world.relay import Relay

from test_agent_step import Clock, fused, make, planned_with
from test_launcher import _start
from test_lifecycle import _node, _wait_exit
from test_ros_run import resolve

FAULTS = LinkFaultParams(loss=0.3, max_delay=2, duplication=0.3, seed=7)


def _links(n):
    """Every pair of UAVs 1..n in range."""
    return [(a, b, 1.0) for a, b in itertools.combinations(range(1, n + 1), 2)]


# --- the links and the relay, ROS-free ----------------------------------------------------------
@pytest.mark.parametrize("reorder", [True, False])
def test_the_links_name_exactly_the_receivers_no_copy_reaches_at_the_step(reorder):
    import dataclasses
    links = FaultyLinks(dataclasses.replace(FAULTS, reorder=reorder))
    told = 0
    for k in range(60):
        missed = {}
        for sender in (1, 2, 3):
            missed[sender] = links.submit(k, sender, [r for r in (1, 2, 3, 4) if r != sender], ("e", sender, k), "e")
        arrived = {(r, s) for r, s, item in links.due(k) if item[2] == k}
        for sender, receivers in missed.items():
            for r in (1, 2, 3, 4):
                if r != sender:
                    assert ((r, sender) in arrived) == (r not in receivers), (k, sender, r)
        told += sum(map(len, missed.values()))
    assert told > 60                                              # 30% lost, 2/3 of the rest delayed


def test_faultless_links_name_no_receiver():
    links = FaultyLinks()
    assert links.submit(0, 1, [2, 3], "x") == [] and len(links.due(0)) == 2


def test_the_relay_tells_each_receiver_cumulatively_and_only_of_the_current_steps_messages():
    relay, links, lost = Relay(FAULTS, tells=True), _links(4), {}
    for k in range(40):
        delivered = set()
        for sender, kind in itertools.product((1, 2, 3, 4), ("estimate", "plan")):
            for r, (kd, payload) in relay.send(k, kind, sender, (k, sender), links, of_step=k):
                if payload[0] == k:
                    delivered.add((r, kd, payload[1]))
            for n in relay.notices():
                assert n.step == k and list(n.estimates) == sorted(n.estimates)
                lost[(k, n.receiver)] = n                         # the newest is the whole list so far
        told = {(r, kind, s) for (step, r), n in lost.items() if step == k
                for kind, senders in (("estimate", n.estimates), ("plan", n.plans)) for s in senders}
        every = {(r, kind, s) for s, kind in itertools.product((1, 2, 3, 4), ("estimate", "plan"))
                 for r in (1, 2, 3, 4) if r != s}
        assert told == every - delivered and not told & delivered, k
    assert len(lost) > 40
    lost_before = relay.counts["lost"]
    for _ in range(10):       # late messages (estimates of step 38 relayed at 39): relayed, never told of
        relay.send(39, "estimate", 1, "late", links, of_step=38)
    assert relay.counts["lost"] > lost_before and relay.notices() == []


def test_the_relay_tells_nothing_in_realtime_or_without_faults():
    quiet, faultless = Relay(FAULTS, tells=False), Relay(LinkFaultParams(), tells=True)
    for k in range(20):
        for relay in (quiet, faultless):
            relay.send(k, "estimate", 1, b"x", _links(3), of_step=k)
            assert relay.notices() == []
    assert quiet.counts["lost"] > 0


# --- the step ------------------------------------------------------------------------------------
def test_the_step_does_not_wait_for_what_the_relay_says_will_not_come():
    clock = Clock()
    step, agent, out, warnings = make(uav_id=2, wait_timeout=2.0, clock=clock)
    step.not_coming("estimate", 3, 5)                # told before its observation (another topic): kept
    step.observe(5, "s5", [], (1, 3))
    step.receive_estimate(1, 5, "e1")
    assert not step.poll()                           # UAV 1's plan is still to come: waited for
    step.not_coming("plan", 1, 5)
    assert step.poll() and fused(agent) == [(1, "e1")] and planned_with(agent) == [[]]
    assert step.waits_timed_out == 0 and step.not_coming_told == 2 and warnings == []
    assert step.stats({})["not_coming"] == 2


def test_a_notice_of_another_step_or_sender_does_not_cut_the_wait():
    clock = Clock()
    step, agent, out, warnings = make(uav_id=2, wait_timeout=2.0, clock=clock)
    step.not_coming("estimate", 3, 4)                # of step 4: forgotten at step 5
    step.observe(5, "s5", [], (3,))
    step.not_coming("estimate", 3, 3)                # an earlier step's: ignored
    step.not_coming("estimate", 4, 5)                # another sender's
    assert not step.poll()
    clock.now += 2.5
    assert step.poll() and step.waits_timed_out == 1 and warnings


# --- the heartbeat ---------------------------------------------------------------------------------
def test_heartbeats_keep_an_agent_through_a_long_step_and_a_replayed_one_does_not():
    watch, t = WorldWatch(3.0, "m", 0.0), 0.0
    assert watch.check(t, 7, False, True) is None             # step 7 observed
    for beat in range(1, 41):                                  # a 40 s step, a beat per second
        t += 1.0
        watch.heartbeat(beat, t)
        for _ in range(4):
            assert watch.check(t + 0.25 * _, 7, False, True) is None
    for _ in range(int(3.0 / 0.25) + 2):                     # the world died; its old beats replayed
        t += 0.25
        watch.heartbeat(40 - _ % 5, t)
        leave = watch.check(t, 7, False, True)
    assert leave is not None and leave.code == 1 and "nor a heartbeat" in leave.reason


def test_a_notice_out_of_bounds_is_rejected():
    from uav_search_msgs.msg import RelayNotice
    from uav_search_agent.ros.codec import MessageError
    from uav_search_agent.ros.relay_notice import not_coming_of
    b = MessageBounds(max_uavs=8)
    assert not_coming_of(RelayNotice(estimate_senders=[1, 3], plan_senders=[3]), b) == [
        ("estimate", 1), ("estimate", 3), ("plan", 3)]
    for bad, why in (([1, 8], "outside"), ([2, 2], "listed twice"), (list(range(9)), "exceed")):
        with pytest.raises(MessageError, match=why):
            not_coming_of(RelayNotice(estimate_senders=bad), b)


# --- multi-process -------------------------------------------------------------------------------
def _agent_stats(out):
    return [json.loads(p.read_text()) for p in sorted(out.glob("uav*.stats.json"))]


def test_lockstep_with_loss_delay_and_duplication_waits_for_no_lost_estimate(tmp_path):
    """30% loss, delay up to 2 steps, 10% duplication: with the default 2 s wait_timeout, each
    lost or delayed copy would cost its receiver a 2 s wait; the notices cut every one."""
    out = tmp_path / "lossy"
    p = _start(out, "--no-figures", "--link-loss", "0.3", "--link-delay", "2", "--link-duplication", "0.1",
               duration=8, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    stdout, err = p.communicate(timeout=300)
    assert p.returncode == 0, err + stdout
    summary, stats = json.loads((out / "summary.json").read_text()), _agent_stats(out)
    assert summary["relay_faults"]["lost"] > 10 and summary["invariant_violations"] == 0
    assert len(stats) == 4 and sum(s["not_coming"] for s in stats) > 20
    # a wait may still time out if the machine stalls an agent for 2 s; never one per lost copy
    assert sum(s["waits_timed_out"] for s in stats) <= 2, [s["waits_timed_out"] for s in stats]


def test_a_stalled_agents_long_step_does_not_make_the_others_leave(tmp_path, keystore):
    """UAV 2 stopped (SIGSTOP): the world waits control_timeout (8 s) for it, four times UAV 1's
    world_silence_timeout (2 s); the heartbeat keeps UAV 1, and the mission goes on."""
    out = tmp_path / "out"
    world = _node(resolve("uav_search_world", "world"), "fleet:=[1, 2]", "scenario.uav_count:=2",
                  "control_timeout:=8.0", f"output_dir:={out}", f"keystore:={keystore}")
    agents = [_node(resolve("uav_search_agent", "agent"), "fleet:=[1, 2]", f"uav_id:={i}", f"keystore:={keystore}",
                    "world_silence_timeout:=2.0", ns=f"/uav{i}") for i in (1, 2)]
    metrics = out / "metrics.jsonl"

    def steps_measured():
        return len(metrics.read_text().splitlines()) if metrics.exists() else 0

    try:
        deadline = time.monotonic() + 90
        while steps_measured() < 3:
            assert time.monotonic() < deadline and all(p.poll() is None for p in (world, *agents))
            time.sleep(0.1)
        agents[1].send_signal(signal.SIGSTOP)
        t_stopped, stalled_at = time.monotonic(), steps_measured()
        deadline, after = t_stopped + 60, None
        # the metrics may lag the world by a few steps: wait out the 8 s step, then for 2 steps measured after it
        while after is None or steps_measured() < after + 2:
            assert time.monotonic() < deadline
            assert agents[0].poll() is None and world.poll() is None
            if after is None and time.monotonic() - t_stopped > 8.5:
                after = max(steps_measured(), stalled_at + 1)
            time.sleep(0.1)
    finally:
        agents[1].send_signal(signal.SIGCONT)
        world.send_signal(signal.SIGINT)
        texts = [_wait_exit(p, 30) for p in (world, *agents)]
    assert "the world is gone" not in texts[1], texts[1]
