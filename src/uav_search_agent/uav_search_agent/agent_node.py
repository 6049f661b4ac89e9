"""ROS 2 node of one UAV: a thin adapter around ``agent.Agent``.

Topics (relative to the node's namespace, /uav<id> by convention):
  sub observation      uav_search_msgs/Observation     from the world, this UAV only
  sub inbox/estimate   uav_search_msgs/SharedEstimate  neighbours' estimates, relayed in range
  sub inbox/plan       uav_search_msgs/PlannedInputs   neighbours' plans, relayed in range
  pub outbox/estimate  uav_search_msgs/SharedEstimate  this UAV's atomic estimate
  pub outbox/plan      uav_search_msgs/PlannedInputs   this UAV's input sequence
  pub control          uav_search_msgs/ControlCommand  the first input, to the world
  pub markers          visualization_msgs/MarkerArray  Xbar_{i,l} and target sets, while subscribed

Per step k: observe -> publish estimate -> fuse the estimates of the
neighbours named in the observation -> wait for the plans of lower-id
neighbours -> plan -> publish plan and control. Waits end after
``wait_timeout`` seconds with a warning naming the missing UAVs.
Every incoming message is validated first; a rejected one is logged and
counted in ``rejections`` and changes nothing.
"""
from collections import Counter
import sys
import time

from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
import shapely

from uav_search_msgs.msg import ControlCommand, Observation, PlannedInputs, SharedEstimate
from visualization_msgs.msg import MarkerArray

from .agent import Agent, AgentParams
from .markers import estimate_markers
from .msg_conversions import (MessageError, SetDecoder, SetEncoder, control_msg, detections_from_msg,
                              estimate_from_msg, estimate_msg, plan_from_msg, plan_msg, state_from_msg)
from .params_io import build, flatten
from .ros_main import run

QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)


def declare_flat(node, defaults):
    """Declare every dotted parameter with its default; return {name: value}."""
    out = {}
    for name, default in defaults.items():
        node.declare_parameter(name, default)
        out[name] = node.get_parameter(name).value
    return out


class AgentNode(Node):
    def __init__(self, **kwargs):
        super().__init__("agent", **kwargs)
        uav_id = self.declare_parameter("uav_id", 1).value
        fleet = list(self.declare_parameter("fleet", [1, 2, 3, 4]).value)
        self.wait_timeout = float(self.declare_parameter("wait_timeout", 5.0).value)
        self.extra_subscribers = self.declare_parameter("extra_subscribers", 0).value
        values = declare_flat(self, flatten(AgentParams()))
        if not isinstance(uav_id, int) or uav_id < 1:
            raise ValueError(f"uav_id must be an integer >= 1, got {uav_id!r}")
        if not (self.wait_timeout > 0):
            raise ValueError(f"wait_timeout must be > 0, got {self.wait_timeout!r}")
        if not isinstance(self.extra_subscribers, int) or self.extra_subscribers < 0:
            raise ValueError(f"extra_subscribers must be an integer >= 0, got {self.extra_subscribers!r}")
        params = build(AgentParams(), values)
        self.uav_id = uav_id
        self.agent = Agent(uav_id, params, fleet=fleet)
        self.decoder = SetDecoder(params.estimator.region, self.agent.estimator.tiling)
        self.encoder = SetEncoder()
        self.rejections = Counter()
        self.step = None
        self.held_observation = None
        self._reset_step_state()
        prefix = f"uav{uav_id}/" if self.get_namespace() == "/" else ""
        self.pub_estimate = self.create_publisher(SharedEstimate, prefix + "outbox/estimate", QOS)
        self.pub_plan = self.create_publisher(PlannedInputs, prefix + "outbox/plan", QOS)
        self.pub_control = self.create_publisher(ControlCommand, prefix + "control", QOS)
        self.pub_markers = self.create_publisher(MarkerArray, prefix + "markers", QOS)
        self.create_subscription(Observation, prefix + "observation", self.on_observation, QOS)
        self.create_subscription(SharedEstimate, prefix + "inbox/estimate", self.on_estimate, QOS)
        self.create_subscription(PlannedInputs, prefix + "inbox/plan", self.on_plan, QOS)
        self.create_timer(0.05, self.check_deadline)
        self.get_logger().info(f"UAV {uav_id} ready ({params.planner}, {self.agent.cone_count} cones)")

    def _reset_step_state(self):
        self.neighbours, self.estimates, self.plans = (), {}, {}
        self.fused = self.planned = False
        self.deadline = None

    def reject(self, kind, reason):
        self.rejections[kind] += 1
        self.get_logger().warning(f"rejected {kind}: {reason}")

    # --- callbacks ---------------------------------------------------------------
    def outputs_matched(self):
        """True once the world, and the ``extra_subscribers`` (a recorder), subscribe
        to all three outputs: nothing published is lost."""
        return all(p.get_subscription_count() >= 1 + self.extra_subscribers
                   for p in (self.pub_estimate, self.pub_plan, self.pub_control))

    def on_observation(self, msg):
        if not self.outputs_matched():
            self.held_observation = msg          # processed by check_deadline once matched
            return
        try:
            if msg.uav_id != self.uav_id:
                raise MessageError(f"observation for UAV {msg.uav_id}, this is UAV {self.uav_id}")
            if self.step is not None and msg.step <= self.step:
                raise MessageError(f"observation for step {msg.step}, already at step {self.step}")
            state = state_from_msg(msg.state)
            detections = detections_from_msg(msg)
            neighbours = tuple(sorted(int(n) for n in msg.neighbours if n != self.uav_id))
        except MessageError as exc:
            return self.reject("observation", str(exc))
        early_e = {(k, s): e for (k, s), e in self.estimates.items() if k == msg.step and s in neighbours}
        early_p = {(k, s): p for (k, s), p in self.plans.items() if k == msg.step and s in neighbours}
        self._reset_step_state()
        self.step, self.neighbours, self.stamp = int(msg.step), neighbours, msg.header.stamp
        self.estimates, self.plans = early_e, early_p
        self.agent.observe(state, detections)
        self.pub_estimate.publish(estimate_msg(self.uav_id, self.step, self.agent.estimate(), msg.header.stamp,
                                               self.encoder))
        self.deadline = time.monotonic() + self.wait_timeout
        self.progress()

    def _accepted_steps(self):
        """The current step and the next; before the first observation is processed,
        the step of the one held (neighbours may already be sending for it)."""
        if self.step is not None:
            return (self.step, self.step + 1)
        return (int(self.held_observation.step),) if self.held_observation is not None else (0,)

    def _check_sender(self, kind, sender, step):
        if sender == self.uav_id:
            raise MessageError(f"{kind} from this UAV's own id {sender}")
        if step not in self._accepted_steps():
            raise MessageError(f"{kind} for step {step}, current step is {self.step}")
        if step == self.step and sender not in self.neighbours:
            raise MessageError(f"{kind} from UAV {sender}, not a neighbour at step {step} ({list(self.neighbours)})")

    def on_estimate(self, msg):
        try:
            sender, step = int(msg.sender_id), int(msg.step)
            self._check_sender("estimate", sender, step)
            est = estimate_from_msg(msg, self.agent.estimator.tiling, self.agent.cone_count, self.decoder,
                                    self.agent.params.estimator.max_vertices,
                                    self.agent.params.estimator.simplify_tolerance)
        except MessageError as exc:
            return self.reject("estimate", str(exc))
        self.estimates[(step, sender)] = est
        self.progress()

    def on_plan(self, msg):
        try:
            sender, step = int(msg.uav_id), int(msg.step)
            plan = plan_from_msg(msg)
            if len(plan[1]) == 0:
                raise MessageError("plan with no inputs")
            if sender > self.uav_id:
                return      # a broadcast this UAV never uses: only lower ids plan before it (Sec. V)
            self._check_sender("plan", sender, step)
        except MessageError as exc:
            return self.reject("plan", str(exc))
        self.plans[(step, sender)] = plan
        self.progress()

    def check_deadline(self):
        if self.held_observation is not None and self.outputs_matched():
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
                self.get_logger().warning(f"step {k}: no estimate from UAV(s) {missing} within {self.wait_timeout} s")
            for n in self.neighbours:
                if (k, n) in self.estimates:
                    self.agent.fuse(self.estimates[(k, n)])
            self.fused = True
        lower = [n for n in self.neighbours if n < self.uav_id]
        missing = [n for n in lower if (k, n) not in self.plans]
        if missing and not timed_out:
            return
        if missing:
            self.get_logger().warning(f"step {k}: no plan from UAV(s) {missing} within {self.wait_timeout} s")
        seq = self.agent.plan([self.plans[(k, n)] for n in lower if (k, n) in self.plans])
        self.pub_plan.publish(plan_msg(self.uav_id, k, self.agent.state, seq, self.stamp))
        self.pub_control.publish(control_msg(self.uav_id, k, seq[0], self.stamp))
        self.planned = True
        self.publish_markers()
        self.estimates = {key: v for key, v in self.estimates.items() if key[0] > k}
        self.plans = {key: v for key, v in self.plans.items() if key[0] > k}

    def publish_markers(self):
        """This UAV's sets after fusion, for RViz, only while someone subscribes."""
        if self.pub_markers.get_subscription_count() == 0:
            return
        est = self.agent.estimator
        sets = [shapely.union_all(est.unexplored.pieces[l]) for l in range(len(est.unexplored))]
        self.pub_markers.publish(estimate_markers(self.uav_id, sets, est.targets, self.stamp))


def main(args=None):
    return run(AgentNode, "uav_search_agent", args=args)


if __name__ == "__main__":
    sys.exit(main())
