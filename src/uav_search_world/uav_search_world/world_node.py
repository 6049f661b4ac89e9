"""ROS 2 node of the world, an adapter: parameters, signatures and messages in
and out of the ROS-free WorldMission (mission.py). Topics: docs/messages.md.
  pub /uav<i>/observation, /uav<i>/inbox/{estimate,plan}   to UAV i only, in range
  pub /uav<i>/relay_notice   to UAV i, lockstep only: what the relay lost or delayed this step
  sub /uav<i>/control, /uav<i>/outbox/{estimate,plan}
  with estimator.byzantine_tolerance >= 1 also sub /uav<i>/outbox/clears, pub /uav<i>/inbox/clears: the
      records, relayed to the author's connected component (relay.py)
  pub /world/mission (latched; again each HEARTBEAT s of a step), /world/metrics (latched, whole mission),
      /world/communication_graph, /world/ground_truth, /clock, /world/markers (RViz, while subscribed)
"""
import json
import sys
import time

from rclpy.duration import Duration
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from uav_search_agent.model.seeker import ConeGeometry
from uav_search_agent.model.uav_model import uav_model
from uav_search_agent.params_io import build
from uav_search_agent.protocol.signing import WORLD_ID, load_signer, load_verifier, read_mission_id
from uav_search_agent.ros.codec import MessageError
from uav_search_agent.ros.main import run
from uav_search_agent.ros.messages import Limits, control_from_msg, plan_from_msg
from uav_search_agent.ros.params import declare_all
from uav_search_agent.ros.qos import STEP, latched
from uav_search_agent.protocol.inbound import Inbound
from uav_search_agent.ros.signing import deserialized, signed_bytes_of
from uav_search_msgs.msg import (CommunicationGraph, ControlCommand, GroundTruth, MissionMetrics, MissionState,
                                 Observation, PlannedInputs, RelayNotice, SharedEstimate)
from uav_search_agent.ros.relay_notice import notice_msg
from visualization_msgs.msg import MarkerArray

from .child_process import Child
from .metrics_worker import MetricsSetup
from .mission import WorldMission
from .parameters import DOCS
from .ros.markers import world_markers
from .ros.messages import graph_msg, metrics_msg, mission_state_msg, observation_msg, sim_time, truth_msg
from .world_setup import load

INTERRUPT_WAIT = 2.0        # s: the metrics' wait on a signal, within the launcher's grace
HEARTBEAT = 1.0             # s: a step this long gets the MissionState again, a newer beat (world_silence_timeout)
TOPICS = (("control", ControlCommand), ("outbox/estimate", SharedEstimate), ("outbox/plan", PlannedInputs))
RECORD_TOPIC = ("outbox/clears", SharedEstimate)     # with estimator.byzantine_tolerance >= 1
INBOX = {"estimate": "inbox/estimate", "plan": "inbox/plan", "record": "inbox/clears"}   # relayed kind -> topic


class WorldNode(Node):
    def __init__(self, **kwargs):
        super().__init__("world", **kwargs)
        s = load(lambda defaults, prefix="": build(defaults, declare_all(self, defaults, DOCS, prefix)))
        self.p, self.bounds, self.model, self.scenario, self.ids = s.p, s.bounds, s.model, s.scenario, s.world.uav_ids
        self.signer, self.verifier = load_signer(self.p.keystore, WORLD_ID), load_verifier(self.p.keystore)
        self.inbound = Inbound(self.verifier, self.bounds, newer_only=True)     # one in-order publisher per topic
        self.limits = Limits(self.bounds, self.model.dynamics, self.model.seeker, self.model.estimator.region)
        self.period = self.model.dynamics.period
        metrics = Child("uav_search_world.ros.metrics_child", MetricsSetup(
            self.scenario, self.period, self.model.estimator, len(ConeGeometry().cones), self.bounds))
        self.core = WorldMission(s, metrics, self, read_mission_id(self.p.keystore))
        self.done, self.exit_code, self.beat, self.t_told = False, 0, 0, None
        records = self.model.estimator.byzantine_tolerance >= 1     # f = 0: no record topic at all
        self.topics = TOPICS + ((RECORD_TOPIC,) if records else ())
        outputs = (("observation", Observation), ("inbox/estimate", SharedEstimate), ("inbox/plan", PlannedInputs),
                   ("relay_notice", RelayNotice))
        self.pub = {(i, t): self.create_publisher(c, f"/uav{i}/{t}", STEP) for i in self.ids for t, c in
                    outputs + ((("inbox/clears", SharedEstimate),) if records else ())}
        calls = (self.on_control, self.on_estimate, self.on_plan, self.on_record)
        for i in self.ids:                # raw: the relay forwards the serialized bytes, converted for no receiver
            for (t, c), call in zip(self.topics, calls):
                self.create_subscription(c, f"/uav{i}/{t}", lambda raw, i=i, call=call: call(i, raw), STEP, raw=True)
        self.pub_mission = self.create_publisher(MissionState, "/world/mission", latched())
        self.pub_metrics = self.create_publisher(MissionMetrics, "/world/metrics", latched(max(1, self.core.steps)))
        self.pub_graph, self.pub_truth, self.pub_clock, self.pub_markers = (self.create_publisher(c, t, STEP) for c, t in (
            (CommunicationGraph, "/world/communication_graph"), (GroundTruth, "/world/ground_truth"), (Clock, "/clock"),
            (MarkerArray, "/world/markers")))
        self.publish_mission(MissionState.RUNNING, "running")
        self.timer = self.create_timer(self.period if self.p.mode == "realtime" else 0.02, self.core.tick)
        self.create_timer(HEARTBEAT / 4, self.heartbeat)
        self.get_logger().info(f"world: seed {self.scenario.seed}, UAVs {self.ids}, {len(self.scenario.targets)} "
                               f"targets, {self.core.steps} steps, {self.p.mode}")

    def __getattr__(self, name):
        """The mission's state (world, loop, records, summary, rejections...) is the core's."""
        if name == "core":
            raise AttributeError(name)
        return getattr(self.core, name)

    def publish_mission(self, state, status):
        m = mission_state_msg(state, status, self.core.world.step_index, self.core.steps, self.ids,
                              self.scenario.params.region, uav_model(self.model), self.core.mission_id, self.p.mode,
                              self.period, beat=self.beat)
        self.beat += 1
        self.pub_mission.publish(signed_bytes_of(m, "mission", m.step, self.signer))

    def heartbeat(self):
        """Each HEARTBEAT s of a step: the MissionState again, a newer beat (the world is there, however long
        the step takes)."""
        if self.t_told is not None and not self.core.finished and time.monotonic() - self.t_told >= HEARTBEAT:
            self.t_told = time.monotonic()
            self.publish_mission(MissionState.RUNNING, "running")

    # --- the port of WorldMission -------------------------------------------------------
    def agents_ready(self):
        """Every agent on the graph, and every subscriber expected on every topic
        (``extra_subscribers``: e.g. 1 for a recorder, which must miss nothing; it does not record the records)."""
        extra = self.p.extra_subscribers
        monitors = (self.pub_graph, self.pub_truth, self.pub_metrics, self.pub_clock)
        if extra and any(p.get_subscription_count() < extra for p in monitors):
            return False
        return all(p.get_subscription_count() >= 1 + (0 if t == INBOX["record"] else extra)
                   for (_, t), p in self.pub.items()) and not self.missing_agents()

    def missing_agents(self):
        """The UAV ids with a topic of theirs that no node publishes (an agent not started, or one that refused)."""
        return [i for i in self.ids if any(self.count_publishers(f"/uav{i}/{t}") < 1 for t, _ in self.topics)]

    def step_began(self, s):
        self.t_told, stamp = time.monotonic(), sim_time(s.step, self.period)
        self.pub_clock.publish(Clock(clock=stamp))
        self.pub_graph.publish(graph_msg(s.step, self.ids, s.links, stamp))
        if self.p.publish_truth:
            self.pub_truth.publish(truth_msg(s.step, self.scenario, s.states, stamp))
        for i, obs in s.observations.items():
            m = observation_msg(obs, s.neighbours[i], s.footprints[i], self.core.world.noise_bound, stamp)
            self.pub[(i, "observation")].publish(signed_bytes_of(m, "observation", s.step, self.signer))
        if self.pub_markers.get_subscription_count() > 0:          # RViz, only while someone looks
            targets = [(t.target_id, t.x, t.y) for t in self.scenario.targets]
            self.pub_markers.publish(world_markers(self.scenario.obstacles, targets, s.states, s.footprints, stamp,
                                                   self.scenario.params.area()))

    def relay(self, copies):
        for r, (kind, raw) in copies:
            self.pub[(r, INBOX[kind])].publish(raw)

    def notify(self, notices):
        for n in notices:
            m = notice_msg(n, sim_time(n.step, self.period))
            self.pub[(n.receiver, "relay_notice")].publish(signed_bytes_of(m, "notice", n.step, self.signer))

    def publish_metrics(self, rec):
        self.pub_metrics.publish(metrics_msg(rec, sim_time(rec["step"], self.period)))

    def mission_ended(self, summary):
        self.publish_mission(MissionState.FINISHED, summary["status"])
        self.done, self.exit_code = True, 1 if summary["failed"] else 0
        self.get_logger().info(f"mission {summary['status']}: {json.dumps(summary)}")

    # --- incoming: size, head, WorldMission's checks, admission, signature (by UAV i's key), bounds --------
    def _accepted(self, raw, cls, kind, i, decode=None):
        """(its head, its decoded content) of UAV i's message, or None: rejected, for its reason.
        Nothing is deserialized before the signature is verified; an estimate or record never is (relayed as bytes)."""
        try:
            head = self.inbound.read(raw, kind)
        except MessageError as exc:
            return self.core.reject(kind, f"on UAV {i}'s topic: {exc}", i)
        if not self.core.admits(kind, i, head.step, head.uav):
            return None
        self.inbound.begin(self.core.world.step_index, 0)
        try:
            self.inbound.check(kind, head, 0, self.bounds.max_step, i)
        except MessageError as exc:
            return self.core.reject(kind, f"on UAV {i}'s topic: {exc}", i)
        try:
            content = decode(deserialized(raw, cls, kind), self.limits) if decode else None
        except MessageError as exc:
            return self.core.reject(kind, f"UAV {i}: {exc}", i)
        self.inbound.accepted(kind, head)
        return head, content

    def on_control(self, i, raw):
        if got := self._accepted(raw, ControlCommand, "control", i, control_from_msg):
            self.core.control(i, got[1])

    def on_estimate(self, i, raw):
        t_received = time.monotonic()
        if got := self._accepted(raw, SharedEstimate, "estimate", i):
            self.core.estimate(i, got[0].step, raw, t_received)

    def on_record(self, i, raw):
        t_received = time.monotonic()
        if self._accepted(raw, SharedEstimate, "record", i):
            self.core.record(i, raw, t_received)

    def on_plan(self, i, raw):
        t_received = time.monotonic()
        if self._accepted(raw, PlannedInputs, "plan", i, plan_from_msg):
            self.core.plan(i, raw, t_received)

    # --- the end ----------------------------------------------------------------------
    def before_exit(self, timeout=2.0):
        """Until every subscriber (a recorder, the agents) acknowledged the last messages,
        for at most ``timeout`` s in all (subscribers that are gone never acknowledge)."""
        deadline = time.monotonic() + timeout
        for pub in self.publishers:
            pub.wait_for_all_acked(Duration(seconds=max(0.0, deadline - time.monotonic())))

    def interrupted(self):
        """A signal stopped the node: write what was measured, marked interrupted."""
        self.core.finish("interrupted", "stopped by a signal", metrics_wait=min(self.p.metrics_wait, INTERRUPT_WAIT))
        self.before_exit(timeout=0.5)


def main(args=None):
    return run(WorldNode, "uav_search_world", args=args)


if __name__ == "__main__":
    sys.exit(main())
