"""ROS 2 node of one UAV: decodes and verifies messages, drives ``AgentStep``
(agent_step.py: the step protocol, its waits and deadlines), publishes what it returns.

Topics (relative to the node's namespace, /uav<id> by convention):
  sub observation, inbox/estimate, inbox/plan   from the world: this UAV's observation, neighbours' relayed
  sub /world/mission    MissionState (latched): the UAV model to check (a mismatch exits with code 2), the end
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

from uav_search_msgs.msg import ControlCommand, EstimateSummary, MissionState, Observation, PlannedInputs, SharedEstimate
from visualization_msgs.msg import MarkerArray

from uav_search_agent.agent import Agent, AgentParams
from uav_search_agent.agent_step import AgentStep
from uav_search_agent.mission_check import mission_differences
from uav_search_agent.model.uav_model import uav_model
from uav_search_agent.parameters import AGENT_DOCS, AgentNodeParams
from uav_search_agent.params_io import build
from uav_search_agent.protocol.message_bounds import MessageBounds
from uav_search_agent.protocol.rejections import RejectionLog
from uav_search_agent.protocol.signing import WORLD_ID, load_signer, load_verifier
from uav_search_agent.readable import ReadableEstimate
from uav_search_agent.ros.codec import MessageError, SetEncoder
from uav_search_agent.ros.main import run
from uav_search_agent.ros.markers import estimate_markers
from uav_search_agent.ros.estimate_messages import estimate_msg, estimate_summary_msg
from uav_search_agent.ros.messages import (Limits, control_msg, detections_from_msg, plan_from_msg, plan_msg,
                                           state_from_msg, step_of)
from uav_search_agent.ros.params import declare_all
from uav_search_agent.ros.qos import STEP, latched
from uav_search_agent.ros.signing import signed_bytes_of, verified


class AgentNode(Node):
    def __init__(self, **kwargs):
        super().__init__("agent", **kwargs)
        self.node_params = p = build(AgentNodeParams(), declare_all(self, AgentNodeParams(), AGENT_DOCS))
        params = build(AgentParams(), declare_all(self, AgentParams(), AGENT_DOCS))
        self.bounds = build(MessageBounds(altitude=params.dynamics.altitude), declare_all(self, MessageBounds(), AGENT_DOCS, "bounds."))
        self.uav_id = p.uav_id
        self.signer, self.verifier = load_signer(p.keystore, p.uav_id), load_verifier(p.keystore)
        self.agent = Agent(p.uav_id, params, fleet=list(p.fleet), bounds=self.bounds)
        self.agent_step = AgentStep(self.agent, p.fleet, self.publish_estimate, self.publish_plan, p.wait_timeout,
                                    time.monotonic, self.get_logger().warning)
        self.limits = Limits(self.bounds, params.dynamics, params.seeker, params.estimator.region)
        self.model, self.readable = uav_model(params), ReadableEstimate(self.agent.estimator)
        self.encoder = SetEncoder()
        self.rejections = RejectionLog(self.get_logger().warning)
        self.mission = self.held_observation = None     # the world's MissionState, once verified and checked
        self.done, self.exit_code = False, 0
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
        self.get_logger().info(f"UAV {p.uav_id} ready ({params.planner}, {self.agent.cone_count} cones)")

    # --- in: verify and decode ---------------------------------------------------------------
    def reject(self, kind, reason, sender=None):
        self.rejections.reject(kind, reason, sender)

    def _verified(self, raw, cls, kind, sender_of):
        """The message of signed raw bytes, or None (rejected: size, CDR, signature)."""
        try:
            return verified(raw, cls, kind, self.verifier, sender_of, lambda m: m.step, self.bounds.max_message_bytes)
        except MessageError as exc:
            return self.reject(kind, str(exc))

    def on_mission(self, raw):
        """Check the world's UAV model once; end when the mission is finished."""
        msg = self._verified(raw, MissionState, "mission", lambda m: WORLD_ID)
        if msg is None:
            return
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
        msg = raw if isinstance(raw, Observation) else self._verified(raw, Observation, "observation",
                                                                      lambda m: WORLD_ID)
        if msg is None:
            return
        if not (self.mission is not None and self.outputs_matched()):
            self.held_observation = msg          # processed by check_deadline once ready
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
        """Verify, check the sender (AgentStep.sender_problem), decode, then ``deliver(sender, step, content)``."""
        msg = self._verified(raw, cls, kind, sender_of)
        if msg is None:
            return
        held = None if self.held_observation is None else int(self.held_observation.step)
        try:
            sender, step = int(sender_of(msg)), int(msg.step)
            refuse_if(self.agent_step.sender_problem(kind, sender, step, held))
            content = decode(msg)
        except MessageError as exc:
            return self.reject(kind, str(exc), int(sender_of(msg)))
        deliver(sender, step, content)
        self.progress()

    def check_deadline(self):
        if self.held_observation is not None and self.mission is not None and self.outputs_matched():
            msg, self.held_observation = self.held_observation, None
            self.on_observation(msg)
        self.progress()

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
        if self.node_params.stats_file:
            self.agent_step.save_stats(self.node_params.stats_file, self.rejections.summary())

    interrupted = before_exit


def refuse_if(problem):
    if problem:
        raise MessageError(problem)


def main(args=None):
    return run(AgentNode, "uav_search_agent", args=args)


if __name__ == "__main__":
    sys.exit(main())
