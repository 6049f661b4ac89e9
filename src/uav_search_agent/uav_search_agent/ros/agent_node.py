"""ROS 2 node of one UAV: a thin adapter around ``agent.Agent``.

Topics (relative to the node's namespace, /uav<id> by convention):
  sub observation       uav_search_msgs/Observation     from the world, this UAV only
  sub inbox/estimate    uav_search_msgs/SharedEstimate  neighbours' estimates, relayed in range
  sub inbox/plan        uav_search_msgs/PlannedInputs   neighbours' plans, relayed in range
  sub /world/mission    uav_search_msgs/MissionState    latched: the UAV model to check, the end
  pub outbox/estimate   uav_search_msgs/SharedEstimate  this UAV's atomic estimate (a delta: estimate_delta.py)
  pub outbox/plan       uav_search_msgs/PlannedInputs   this UAV's input sequence
  pub control           uav_search_msgs/ControlCommand  the first input, to the world
  pub estimate_summary  uav_search_msgs/EstimateSummary what it knows, readable (while subscribed)
  pub markers           visualization_msgs/MarkerArray  Xbar_{i,l} and target sets (while subscribed)

Per step k: observe -> publish estimate -> fuse the estimates of the
neighbours named in the observation -> wait for the plans of lower-id
neighbours -> plan -> publish plan and control. Waits end after
``wait_timeout`` seconds (in realtime mode at most 0.6 T) with a warning
naming the missing UAVs. A late estimate (an earlier step) is fused when it
arrives: it is a valid over-approximation, so intersecting with it keeps the
guarantee (docs/model.md). Observations wait until the world's UAV model was
checked against this node's (a mismatch ends the node with code 2).

Every message is signed by its author (estimates, plans, controls by their
UAV; observations and the mission state by the world) and every incoming one
is checked first: size, signature (docs/security.md), then every field
against its bound (message_bounds). A rejected one is counted per reason and
sender, logged without flooding, and changes nothing. The node exits once the
world's mission is FINISHED.
"""
import json
import math
import os
import sys
import time

from rclpy.node import Node
import shapely

from uav_search_msgs.msg import ControlCommand, EstimateSummary, MissionState, Observation, PlannedInputs, SharedEstimate
from visualization_msgs.msg import MarkerArray

from uav_search_agent.agent import Agent, AgentParams
from uav_search_agent.protocol.message_bounds import MessageBounds
from uav_search_agent.percentiles import figures_ms
from uav_search_agent.parameters import AGENT_DOCS, AgentNodeParams, model_mismatch, uav_model
from uav_search_agent.params_io import build
from uav_search_agent.protocol.rejections import RejectionLog
from uav_search_agent.ros.codec import MessageError, SetEncoder
from uav_search_agent.ros.main import run
from uav_search_agent.ros.markers import estimate_markers
from uav_search_agent.ros.messages import (Limits, control_msg, detections_from_msg, estimate_msg,
                           estimate_summary_msg, plan_from_msg, plan_msg, state_from_msg, step_of)
from uav_search_agent.ros.params import declare_all
from uav_search_agent.ros.qos import STEP, latched
from uav_search_agent.ros.signing import signed_bytes_of, verified
from uav_search_agent.protocol.signing import WORLD_ID, load_signer, load_verifier
from uav_search_agent.usage import process_usage


class AgentNode(Node):
    def __init__(self, **kwargs):
        super().__init__("agent", **kwargs)
        self.node_params = p = build(AgentNodeParams(), declare_all(self, AgentNodeParams(), AGENT_DOCS))
        params = build(AgentParams(), declare_all(self, AgentParams(), AGENT_DOCS))
        self.bounds = build(MessageBounds(altitude=params.dynamics.altitude),
                            declare_all(self, MessageBounds(), AGENT_DOCS, "bounds."))
        self.uav_id = uav_id = p.uav_id
        self.signer, self.verifier = load_signer(p.keystore, uav_id), load_verifier(p.keystore)
        self.wait_timeout = p.wait_timeout
        self.agent = Agent(uav_id, params, fleet=list(p.fleet), bounds=self.bounds)
        self.limits = Limits(self.bounds, params.dynamics, params.seeker, params.estimator.region)
        self.model = uav_model(params)
        self.encoder = SetEncoder()
        self.rejections = RejectionLog(self.get_logger().warning)
        self.union_cache = {}
        self.waits_timed_out = 0          # steps planned after wait_timeout without every neighbour's input
        self.late_fused = 0
        self.phases = {"estimate_out": [], "fused": [], "planned": []}   # ms after the observation arrived
        self.step = None
        self.mission = None               # the world's MissionState, once verified and checked
        self.done, self.exit_code = False, 0
        self.held_observation = None
        self._reset_step_state()
        prefix = f"uav{uav_id}/" if self.get_namespace() == "/" else ""
        self.pub_estimate = self.create_publisher(SharedEstimate, prefix + "outbox/estimate", STEP)
        self.pub_plan = self.create_publisher(PlannedInputs, prefix + "outbox/plan", STEP)
        self.pub_control = self.create_publisher(ControlCommand, prefix + "control", STEP)
        self.pub_summary = self.create_publisher(EstimateSummary, prefix + "estimate_summary", STEP)
        self.pub_markers = self.create_publisher(MarkerArray, prefix + "markers", STEP)
        for cls, topic, cb, qos in ((Observation, prefix + "observation", self.on_observation, STEP),
                                    (SharedEstimate, prefix + "inbox/estimate",
                                     self.on_estimate, STEP),
                                    (PlannedInputs, prefix + "inbox/plan", self.on_plan, STEP),
                                    (MissionState, "/world/mission", self.on_mission, latched())):
            self.create_subscription(cls, topic, cb, qos, raw=True)
        self.create_timer(0.05, self.check_deadline)
        self.get_logger().info(f"UAV {uav_id} ready ({params.planner}, {self.agent.cone_count} cones)")

    def _reset_step_state(self):
        self.neighbours, self.estimates, self.plans = (), {}, {}
        self.fused = self.planned = False
        self.deadline = None

    def reject(self, kind, reason, sender=None):
        self.rejections.reject(kind, reason, sender)

    def _verified(self, raw, cls, kind, sender_of):
        """The message of signed raw bytes, or None (rejected: size, CDR, signature)."""
        try:
            return verified(raw, cls, kind, self.verifier, sender_of, lambda m: m.step,
                            self.bounds.max_message_bytes)
        except MessageError as exc:
            self.reject(kind, str(exc))
            return None

    def _publish_signed(self, pub, msg, kind):
        pub.publish(signed_bytes_of(msg, kind, self.step, self.signer))

    # --- the mission ------------------------------------------------------------------
    def on_mission(self, raw):
        """Check the world's UAV model once; end when the mission is finished."""
        msg = self._verified(raw, MissionState, "mission", lambda m: WORLD_ID)
        if msg is None:
            return
        if msg.mode not in ("lockstep", "realtime") or not (math.isfinite(msg.period) and msg.period > 0):
            return self.reject("mission", f"mission state with mode {msg.mode!r} and period {msg.period:g}")
        if self.mission is None:
            try:
                theirs = json.loads(msg.uav_model)
                if not isinstance(theirs, dict):
                    raise ValueError("not an object")
                diff = model_mismatch(self.model, theirs)
            except (ValueError, TypeError, OverflowError):   # not JSON, not {name: value}, or numbers beyond float
                return self.reject("mission", "uav_model is not a JSON object of the UAV model's values")
            if diff:
                self.get_logger().error("the world's UAV model differs from this node's; refusing to fly: "
                                        + "; ".join(diff))
                self.done, self.exit_code = True, 2
                return
        self.mission = msg
        if msg.state == MissionState.FINISHED:
            self.get_logger().info(f"mission {msg.status} at step {msg.step}: exiting")
            self.done = True

    def step_timeout(self):
        """How long a step waits for its neighbours: wait_timeout, and in realtime
        mode at most 0.6 T, so that a control leaves every period."""
        if self.mission is not None and self.mission.mode == "realtime":
            return min(self.wait_timeout, 0.6 * self.mission.period)
        return self.wait_timeout

    # --- callbacks ---------------------------------------------------------------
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
            if msg.uav_id != self.uav_id:
                raise MessageError(f"observation for UAV {msg.uav_id}, this is UAV {self.uav_id}")
            if self.step is not None and msg.step <= self.step:
                raise MessageError(f"observation for step {msg.step}, already at step {self.step}")
            step_of(msg, self.bounds)
            state = state_from_msg(msg.state, self.limits)
            detections = detections_from_msg(msg, self.agent.params.estimator.noise_bound, self.bounds)
            neighbours = tuple(sorted(int(n) for n in msg.neighbours if n != self.uav_id))
        except MessageError as exc:
            return self.reject("observation", str(exc))
        early_e = {(k, s): e for (k, s), e in self.estimates.items() if k == msg.step}
        early_p = {(k, s): p for (k, s), p in self.plans.items() if k == msg.step and s in neighbours}
        self._reset_step_state()
        self.t_observed = time.monotonic()
        self.step, self.neighbours, self.stamp = int(msg.step), neighbours, msg.header.stamp
        self.last_observation = msg
        self.estimates, self.plans = early_e, early_p
        self.agent.observe(state, detections)
        delta = self.agent.share(self.step, neighbours)
        self._publish_signed(self.pub_estimate, estimate_msg(self.uav_id, self.step, delta, msg.header.stamp,
                                                             self.encoder), "estimate")
        self.mark("estimate_out")
        self.agent.prepare()                # the planner's work that waits for no neighbour
        self.deadline = time.monotonic() + self.step_timeout()
        self.progress()

    def _check_sender(self, kind, sender, step):
        if sender == self.uav_id:
            raise MessageError(f"{kind} from this UAV's own id {sender}")
        if sender not in self.node_params.fleet:
            raise MessageError(f"{kind} from UAV {sender}, not in the fleet")
        if self.step is None and self.held_observation is None:
            return                          # not started (or restarted): which step is current is not known yet
        current = self.step if self.step is not None else int(self.held_observation.step)
        if step > current + 1:
            raise MessageError(f"{kind} for step {step}, a future step (current step is {current})")

    def on_estimate(self, raw):
        msg = self._verified(raw, SharedEstimate, "estimate", lambda m: m.sender_id)
        if msg is None:
            return
        try:
            sender, step = int(msg.sender_id), int(msg.step)
            self._check_sender("estimate", sender, step)
            delta = self.agent.stream.decode(msg)
        except MessageError as exc:
            return self.reject("estimate", str(exc), int(msg.sender_id))
        est = self.agent.receive(sender, delta)        # the sender's whole state, or over a gap the pieces sent
        if self.step is not None and (step < self.step or (step == self.step and self.fused)):
            self.agent.fuse(est)            # late, or from a UAV this step did not wait for: still sound
            self.late_fused += 1
            return
        self.estimates[(step, sender)] = est
        self.progress()

    def on_plan(self, raw):
        msg = self._verified(raw, PlannedInputs, "plan", lambda m: m.uav_id)
        if msg is None:
            return
        try:
            sender, step = int(msg.uav_id), int(msg.step)
            self._check_sender("plan", sender, step)
            plan = plan_from_msg(msg, self.limits)
        except MessageError as exc:
            return self.reject("plan", str(exc), int(msg.uav_id))
        if sender > self.uav_id or (self.step is not None and step < self.step):
            return      # a broadcast this UAV never uses (Sec. V: only lower ids plan first), or too late
        self.plans[(step, sender)] = plan
        self.progress()

    def check_deadline(self):
        if self.held_observation is not None and self.mission is not None and self.outputs_matched():
            msg, self.held_observation = self.held_observation, None
            self.on_observation(msg)
        if self.step is not None and not self.planned and self.deadline and time.monotonic() > self.deadline:
            self.progress(timed_out=True)

    # --- the step's progress ---------------------------------------------------------
    def progress(self, timed_out=False):
        if self.step is None or self.planned:
            return
        k = self.step
        if not self.fused:
            missing = [n for n in self.neighbours if (k, n) not in self.estimates]
            if missing and not timed_out:
                return
            if missing:
                self.get_logger().warning(f"step {k}: no estimate from UAV(s) {missing} within "
                                          f"{self.step_timeout():g} s")
            for (_, n), est in sorted(self.estimates.items()):
                self.agent.fuse(est)
            self.fused = True
            self.mark("fused")
        lower = [n for n in self.neighbours if n < self.uav_id]
        missing = [n for n in lower if (k, n) not in self.plans]
        if missing and not timed_out:
            return
        if missing:
            self.get_logger().warning(f"step {k}: no plan from UAV(s) {missing} within {self.step_timeout():g} s")
        if timed_out:
            self.waits_timed_out += 1
        seq = self.agent.plan([self.plans[(k, n)] for n in lower if (k, n) in self.plans])
        self._publish_signed(self.pub_plan, plan_msg(self.uav_id, k, self.agent.state, seq, self.stamp), "plan")
        self._publish_signed(self.pub_control, control_msg(self.uav_id, k, seq[0], self.stamp), "control")
        self.planned = True
        self.mark("planned")
        self.publish_readable()
        self.estimates = {key: v for key, v in self.estimates.items() if key[0] > k}
        self.plans = {key: v for key, v in self.plans.items() if key[0] > k}

    def mark(self, phase):
        self.phases[phase].append(1e3 * (time.monotonic() - self.t_observed))

    def publish_readable(self):
        """The summary and the RViz markers of this UAV's sets after fusion,
        each only while someone subscribes."""
        est = self.agent.estimator
        if self.pub_summary.get_subscription_count() > 0:
            area = est.unexplored.union_area(self.union_cache)
            self.pub_summary.publish(estimate_summary_msg(self.uav_id, self.step, est, area, self.stamp))
        if self.pub_markers.get_subscription_count() > 0:
            sets = [shapely.union_all(est.unexplored.pieces[l]) for l in range(len(est.unexplored))]
            self.pub_markers.publish(estimate_markers(self.uav_id, sets, est.targets, self.stamp))

    # --- the end ---------------------------------------------------------------------
    def stats(self):
        return {"uav": self.uav_id, "last_step": self.step, "late_fused": self.late_fused,
                "waits_timed_out": self.waits_timed_out, "estimate_gaps": self.agent.stream.gaps,
                "step_phases_ms": {name: figures_ms(v) for name, v in self.phases.items()},
                "rejections": self.rejections.summary(), "usage": process_usage()}

    def before_exit(self):
        path = self.node_params.stats_file
        if path:
            with open(path + ".tmp", "w") as f:
                json.dump(self.stats(), f, indent=2)
            os.replace(path + ".tmp", path)

    interrupted = before_exit


def main(args=None):
    return run(AgentNode, "uav_search_agent", args=args)


if __name__ == "__main__":
    sys.exit(main())
