"""ROS 2 node of one UAV: decodes and verifies messages, drives ``AgentStep``
(agent_step.py: the step protocol, its waits and deadlines), publishes what it returns.

Topics (relative to the node's namespace, /uav<id> by convention):
  sub observation, inbox/estimate, inbox/plan   from the world: this UAV's observation, neighbours' relayed
  sub /world/mission    MissionState (latched): the UAV model to check (a mismatch exits with code 2), the end
The node leaves on the world's silence or another mission's keystore (world_watch.py).
An observation is taken once every message that arrived before it was handled,
and only the newest one waiting: an agent that is behind (restarted, or on a
busy machine) joins at the world's current step instead of working off a backlog.
  pub outbox/estimate, outbox/plan, control    this UAV's estimate delta, input sequence and first input
  pub estimate_summary, markers                 what it knows, readable (only while subscribed)
Every message is signed by its author and every incoming one is checked first:
size, signature (docs/security.md), then every field against its bound
(message_bounds); a rejected one is counted, logged without flooding, and changes
nothing. Observations are held until the mission is checked and the outputs matched.
"""
import sys
import time

from rclpy.node import Node
from rclpy.serialization import deserialize_message

from uav_search_msgs.msg import ControlCommand, EstimateSummary, MissionState, Observation, PlannedInputs, SharedEstimate
from visualization_msgs.msg import MarkerArray

from uav_search_agent.agent import Agent, AgentParams
from uav_search_agent.agent_step import AgentStep
from uav_search_agent.durable_files import ReservedFile, WriteFailure
from uav_search_agent.mission_check import mission_differences
from uav_search_agent.model.uav_model import uav_model
from uav_search_agent.parameters import AGENT_DOCS, AgentNodeParams
from uav_search_agent.params_io import build
from uav_search_agent.protocol.message_bounds import MessageBounds
from uav_search_agent.protocol.rejections import RejectionLog
from uav_search_agent.protocol.signing import WORLD_ID, load_signer, load_verifier
from uav_search_agent.readable import ReadableEstimate
from uav_search_agent.world_watch import WorldWatch
from uav_search_agent.ros.codec import MessageError, SetEncoder
from uav_search_agent.ros.main import run
from uav_search_agent.ros.markers import estimate_markers
from uav_search_agent.ros.estimate_messages import estimate_msg, estimate_summary_msg
from uav_search_agent.ros.messages import (Limits, control_msg, detections_from_msg, plan_from_msg, plan_msg,
                                           state_from_msg, step_of)
from uav_search_agent.ros.params import declare_all
from uav_search_agent.ros.qos import STEP, latched
from uav_search_agent.protocol.inbound import Inbound
from uav_search_agent.ros.signing import deserialized, signed_bytes_of


class AgentNode(Node):
    def __init__(self, **kwargs):
        super().__init__("agent", **kwargs)
        self.node_params = p = build(AgentNodeParams(), declare_all(self, AgentNodeParams(), AGENT_DOCS))
        params = build(AgentParams(), declare_all(self, AgentParams(), AGENT_DOCS))
        self.bounds = build(MessageBounds(altitude=params.dynamics.altitude), declare_all(self, MessageBounds(), AGENT_DOCS, "bounds."))
        self.uav_id = p.uav_id
        self.signer, self.verifier = load_signer(p.keystore, p.uav_id), load_verifier(p.keystore)
        self.inbound = Inbound(self.verifier, self.bounds)
        self.agent = Agent(p.uav_id, params, fleet=list(p.fleet), bounds=self.bounds)
        self.agent_step = AgentStep(self.agent, p.fleet, self.publish_estimate, self.publish_plan, p.wait_timeout,
                                    time.monotonic, self.get_logger().warning)
        self.limits = Limits(self.bounds, params.dynamics, params.seeker, params.estimator.region)
        self.model, self.readable = uav_model(params), ReadableEstimate(self.agent.estimator)
        self.encoder = SetEncoder()
        self.rejections = RejectionLog(self.get_logger().warning)
        self.mission = self.held_observation = None     # the world's MissionState, once verified and checked
        self.done, self.exit_code = False, 0
        try:                        # the stats' space, taken now: a full disk at the end cannot lose them
            self.stats_file = ReservedFile(p.stats_file) if p.stats_file else None
        except OSError as exc:
            raise ValueError(f"stats_file: {exc.strerror}") from None
        prefix = f"uav{p.uav_id}/" if self.get_namespace() == "/" else ""
        self.pub_estimate, self.pub_plan, self.pub_control, self.pub_summary, self.pub_markers = (
            self.create_publisher(cls, prefix + topic, STEP) for cls, topic in (
                (SharedEstimate, "outbox/estimate"), (PlannedInputs, "outbox/plan"), (ControlCommand, "control"),
                (EstimateSummary, "estimate_summary"), (MarkerArray, "markers")))
        for cls, topic, cb, qos in ((Observation, prefix + "observation", self.on_observation, STEP),
                                    (SharedEstimate, prefix + "inbox/estimate", self.on_estimate, STEP),
                                    (PlannedInputs, prefix + "inbox/plan", self.on_plan, STEP),
                                    (MissionState, "/world/mission", self.on_mission, latched())):
            self.create_subscription(cls, topic, cb, qos, raw=True)
        self.create_timer(0.05, self.check_deadline)
        self.take_held = self.create_timer(1e-4, self.check_deadline)    # fires behind what is queued now
        self.take_held.cancel()
        self.watch = WorldWatch(p.world_silence_timeout, self.verifier.mission_id, time.monotonic())
        self.create_timer(0.25, self.watch_world)
        self.get_logger().info(f"UAV {p.uav_id} ready ({params.planner}, {self.agent.cone_count} cones)")

    # --- in: verify and decode ---------------------------------------------------------------
    def reject(self, kind, reason, sender=None):
        self.rejections.reject(kind, reason, sender)

    def _current_step(self):
        """This UAV's step, or the held observation's before the start (-1 before any)."""
        if self.agent_step.step is not None:
            return self.agent_step.step
        return -1 if self.held_observation is None else int(self.held_observation.step)

    def _verified(self, raw, cls, kind, problem=None, lo=0, signer=None):
        """The message of signed raw bytes, or None (rejected: size, head, ``problem(head)``, admission
        outside ``lo``.., signature by ``signer`` (None: the UAV the head names), CDR). Nothing is
        deserialized before the signature is verified (protocol/inbound.py)."""
        try:
            head = self.inbound.read(raw, kind)
            refuse_if(problem(head) if problem else None)
            k = self._current_step()
            self.inbound.begin(k, k - self.bounds.late_steps)
            self.inbound.check(kind, head, lo, self.bounds.max_step, head.uav if signer is None else signer)
            msg = deserialized(raw, cls, kind)
        except MessageError as exc:
            return self.reject(kind, str(exc))
        self.inbound.accepted(kind, head)          # a replay, even of one its content checks refuse, is dropped
        return msg

    def on_mission(self, raw):
        """Check the world's UAV model once; end when the mission is finished."""
        msg = self._verified(raw, MissionState, "mission", signer=WORLD_ID)
        if msg is None:
            return self._foreign_mission(raw)
        try:
            unchecked = msg.uav_model if self.mission is None else None
            diff = mission_differences(msg.mode, msg.period, unchecked, self.model)
        except ValueError as exc:
            return self.reject("mission", str(exc))
        if diff:
            self.get_logger().error("the world's UAV model differs from this node's; refusing to fly: "
                                    + "; ".join(diff))
            self.done, self.exit_code = True, 2
            return
        self.mission = msg
        self.agent_step.period = msg.period if msg.mode == "realtime" else None
        if msg.state == MissionState.FINISHED:
            self.get_logger().info(f"mission {msg.status} at step {msg.step}: exiting")
            self.done = True

    def outputs_matched(self):
        """True once the world, and the ``extra_subscribers`` (a recorder), subscribe
        to all three outputs: nothing published is lost."""
        return all(p.get_subscription_count() >= 1 + self.node_params.extra_subscribers
                   for p in (self.pub_estimate, self.pub_plan, self.pub_control))

    def on_observation(self, raw):
        msg = raw if isinstance(raw, Observation) else self._verified(
            raw, Observation, "observation", lambda h: self.agent_step.observation_problem(h.uav, h.step),
            signer=WORLD_ID)
        if msg is None:
            return
        if not isinstance(raw, Observation) or not (self.mission is not None and self.outputs_matched()):
            self._hold(msg)          # processed by check_deadline once ready
            return
        try:
            refuse_if(self.agent_step.observation_problem(msg.uav_id, msg.step))
            step_of(msg, self.bounds)
            state = state_from_msg(msg.state, self.limits)
            detections = detections_from_msg(msg, self.agent.params.estimator.noise_bound, self.bounds)
            neighbours = tuple(sorted(int(n) for n in msg.neighbours if n != self.uav_id))
        except MessageError as exc:
            return self.reject("observation", str(exc))
        self.stamp, self.last_observation = msg.header.stamp, msg
        self.agent_step.observe(int(msg.step), state, detections, neighbours)
        self.progress()

    def on_estimate(self, raw):
        self._from_neighbour(raw, SharedEstimate, "estimate", lambda m: m.sender_id, self.agent.stream.decode,
                             self.agent_step.receive_estimate)

    def on_plan(self, raw):
        self._from_neighbour(raw, PlannedInputs, "plan", lambda m: m.uav_id, lambda m: plan_from_msg(m, self.limits),
                             self.agent_step.receive_plan)

    def _from_neighbour(self, raw, cls, kind, sender_of, decode, deliver):
        """Check the sender and step on the head (AgentStep.sender_problem; at most bounds.late_steps
        behind), verify, decode, then ``deliver(sender, step, content)``."""
        held = None if self.held_observation is None else int(self.held_observation.step)
        msg = self._verified(raw, cls, kind, lambda h: self.agent_step.sender_problem(kind, h.uav, h.step, held),
                             lo=max(0, self._current_step() - self.bounds.late_steps))
        if msg is None:
            return
        sender, step = int(sender_of(msg)), int(msg.step)
        try:
            content = decode(msg)
        except MessageError as exc:
            return self.reject(kind, str(exc), sender)
        deliver(sender, step, content)
        self.progress()

    def check_deadline(self):
        self.take_held.cancel()
        if self.held_observation is not None and self.mission is not None and self.outputs_matched():
            msg, self.held_observation = self.held_observation, None
            self.on_observation(msg)
        self.progress()

    # --- lifecycle: the held observation, the world's silence, another mission ---------------
    def _hold(self, msg):
        """Keep the newest observation; take it once what arrived before it was handled."""
        if self.held_observation is None or msg.step > self.held_observation.step:
            self.held_observation = msg
        self.take_held.reset()

    def _foreign_mission(self, raw):
        """A MissionState that did not verify: note the mission it names (WorldWatch decides)."""
        try:
            self.watch.foreign_mission(deserialize_message(raw, MissionState).mission_id, time.monotonic())
        except Exception:  # undeserializable: already rejected as such
            pass

    def watch_world(self):
        leave = self.watch.check(time.monotonic(), self.agent_step.step,
                                 self.count_publishers("/world/mission") > 0, self.mission is not None)
        if leave is not None and not self.done:
            (self.get_logger().error if leave.code == 2 else self.get_logger().warning)(leave.reason)
            self.done, self.exit_code = True, leave.code

    # --- out: encode, sign, publish ----------------------------------------------------------
    def progress(self):
        if self.agent_step.poll():
            self.publish_readable()

    def _publish_signed(self, pub, msg, kind, step):
        pub.publish(signed_bytes_of(msg, kind, step, self.signer))

    def publish_estimate(self, step, delta):
        msg = estimate_msg(self.uav_id, step, delta, self.stamp, self.encoder)
        self._publish_signed(self.pub_estimate, msg, "estimate", step)

    def publish_plan(self, step, state, inputs):
        plan = plan_msg(self.uav_id, step, state, inputs, self.stamp, self.agent.claims())
        self._publish_signed(self.pub_plan, plan, "plan", step)
        self._publish_signed(self.pub_control, control_msg(self.uav_id, step, inputs[0], self.stamp), "control", step)

    def publish_readable(self):
        """The summary and the RViz markers of this UAV's sets after fusion, each only while someone subscribes."""
        est, step = self.agent.estimator, self.agent_step.step
        if self.pub_summary.get_subscription_count() > 0:
            area = self.readable.unexplored_area()
            self.pub_summary.publish(estimate_summary_msg(self.uav_id, step, est, area, self.stamp))
        if self.pub_markers.get_subscription_count() > 0:
            sets = self.readable.unexplored_sets()
            self.pub_markers.publish(estimate_markers(self.uav_id, sets, est.targets, self.stamp))

    def before_exit(self):
        stats_file, self.stats_file = self.stats_file, None
        try:
            if stats_file:
                self.agent_step.save_stats(stats_file, self.rejections.summary())
        except WriteFailure as exc:
            self.get_logger().error(f"stats not saved: {exc}")

    interrupted = before_exit


def refuse_if(problem):
    if problem:
        raise MessageError(problem)


def main(args=None):
    return run(AgentNode, "uav_search_agent", args=args, stop_mid_callback=True)


if __name__ == "__main__":
    sys.exit(main())
