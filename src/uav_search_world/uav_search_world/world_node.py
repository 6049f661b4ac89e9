"""ROS 2 node of the world: a thin adapter around the ROS-free World (dynamics,
detections, eq. 6), StepLoop (when a step ends), MetricsWorker (Fig. 5 and the
invariant, computed in a child process), ResultsWriter and MissionStats. Topics: docs/messages.md.
  pub /uav<i>/observation, /uav<i>/inbox/{estimate,plan}   to UAV i only, in range
  sub /uav<i>/control, /uav<i>/outbox/{estimate,plan}
  pub /world/mission (latched), /world/metrics (latched, whole mission), /world/communication_graph,
      /world/ground_truth, /clock, /world/markers (RViz, while subscribed)
"""
import json
import sys
import time

from rclpy.duration import Duration
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from uav_search_agent.agent import AgentParams
from uav_search_agent.model.dynamics import DynamicsParams
from uav_search_agent.estimation.estimator import EstimatorParams
from uav_search_agent.protocol.message_bounds import MessageBounds
from uav_search_agent.parameters import uav_model
from uav_search_agent.params_io import build
from uav_search_agent.protocol.rejections import RejectionLog
from uav_search_agent.ros.codec import MessageError
from uav_search_agent.ros.main import run
from uav_search_agent.ros.messages import Limits, control_from_msg, plan_from_msg
from uav_search_agent.ros.params import declare_all
from uav_search_agent.ros.qos import STEP, latched
from uav_search_agent.ros.signing import signed_bytes_of, verified
from uav_search_agent.protocol.signing import WORLD_ID, load_signer, load_verifier, read_mission_id
from uav_search_agent.model.seeker import ConeGeometry, SeekerParams
from uav_search_agent.usage import process_usage
from uav_search_msgs.msg import (CommunicationGraph, ControlCommand, GroundTruth, MissionMetrics, MissionState,
                                 Observation, PlannedInputs, SharedEstimate)
from visualization_msgs.msg import MarkerArray

from .child_process import Child
from .link_faults import LinkFaultParams
from .metrics_worker import MetricsWorker
from .mission_stats import MissionStats
from .parameters import DOCS, WorldNodeParams, mission_world
from .relay import Relay, receivers
from .results import ResultsWriter, outcome
from .ros_metrics_child import MetricsSetup
from .ros_markers import world_markers
from .ros_messages import graph_msg, metrics_msg, mission_state_msg, observation_msg, sim_time, truth_msg
from .scenario import ScenarioParams
from .step_loop import StepLoop
from .truth import summarize
from .world import WorldParams, footprint_polygon


class WorldNode(Node):
    def __init__(self, **kwargs):
        super().__init__("world", **kwargs)
        self.p = build(WorldNodeParams(), declare_all(self, WorldNodeParams(), DOCS))
        self.signer, self.verifier = load_signer(self.p.keystore, WORLD_ID), load_verifier(self.p.keystore)
        self.mission_id = read_mission_id(self.p.keystore)
        self.relay = Relay(build(LinkFaultParams(), declare_all(self, LinkFaultParams(), DOCS, "link.")))
        self._load_model()
        self.period = self.model.dynamics.period
        self.steps = int(round(self.p.duration / self.period))
        self.ids = self.world.uav_ids
        self.loop = StepLoop(self.ids, self.p.mode, self.p.control_timeout, self.p.start_timeout, time.monotonic())
        self.writer = ResultsWriter(self.p.output_dir, self.scenario)
        self.stats = MissionStats()
        self.rejections = RejectionLog(self.get_logger().warning)
        est = self.model.estimator
        self.metrics_child = Child("uav_search_world.ros_metrics_child", MetricsSetup(
            self.scenario, self.period, est, len(ConeGeometry().cones), self.bounds))
        self.metrics = MetricsWorker(self.steps, self.writer, self.metrics_child.call, self._publish_metrics,
                                     lambda i, reason: self.reject("estimate", f"UAV {i}: {reason}"),
                                     self.p.sets_steps)
        self.controls, self.estimates, self.links = {}, {}, []
        self.finished = self.done = False
        self.exit_code = 0
        self.t_first_step = None
        self._make_topics()
        self.publish_mission(MissionState.RUNNING, "running")
        self.timer = self.create_timer(self.period if self.p.mode == "realtime" else 0.02, self.tick)
        self.get_logger().info(f"world: seed {self.scenario.seed}, UAVs {self.ids}, {len(self.scenario.targets)} "
                               f"targets, {self.steps} steps, {self.p.mode}")

    def _load_model(self):
        """The UAV model (shared with the agents), the scenario and its World."""
        scen = build(ScenarioParams(), declare_all(self, ScenarioParams(), DOCS, "scenario."))
        wparams = build(WorldParams(), declare_all(self, WorldParams(), DOCS, "world."))
        parts = {g: build(d, declare_all(self, d, DOCS, g + ".")) for g, d in
                 (("seeker", SeekerParams()), ("dynamics", DynamicsParams()), ("estimator", EstimatorParams()))}
        self.model = AgentParams(**parts).validate()
        self.bounds = build(MessageBounds(altitude=self.model.dynamics.altitude),
                            declare_all(self, MessageBounds(), DOCS, "bounds."))
        self.scenario, self.world = mission_world(self.p, scen, wparams, self.model, self.bounds)
        self.limits = Limits(self.bounds, self.model.dynamics, self.model.seeker, self.model.estimator.region)

    def _make_topics(self):
        self.pub_obs, self.pub_inbox_e, self.pub_inbox_p = {}, {}, {}
        for i in self.ids:
            self.pub_obs[i] = self.create_publisher(Observation, f"/uav{i}/observation", STEP)
            self.pub_inbox_e[i] = self.create_publisher(SharedEstimate, f"/uav{i}/inbox/estimate", STEP)
            self.pub_inbox_p[i] = self.create_publisher(PlannedInputs, f"/uav{i}/inbox/plan", STEP)
            self.create_subscription(ControlCommand, f"/uav{i}/control", lambda m, i=i: self.on_control(i, m), STEP,
                                     raw=True)
            # the relay takes and forwards the serialized bytes: no conversion per receiver
            self.create_subscription(SharedEstimate, f"/uav{i}/outbox/estimate",
                                     lambda raw, i=i: self.on_estimate(i, raw), STEP, raw=True)
            self.create_subscription(PlannedInputs, f"/uav{i}/outbox/plan",
                                     lambda raw, i=i: self.on_plan(i, raw), STEP, raw=True)
        self.pub_mission = self.create_publisher(MissionState, "/world/mission", latched())
        self.pub_metrics = self.create_publisher(MissionMetrics, "/world/metrics", latched(max(1, self.steps)))
        self.pub_graph = self.create_publisher(CommunicationGraph, "/world/communication_graph", STEP)
        self.pub_truth = self.create_publisher(GroundTruth, "/world/ground_truth", STEP)
        self.pub_clock = self.create_publisher(Clock, "/clock", STEP)
        self.pub_markers = self.create_publisher(MarkerArray, "/world/markers", STEP)

    @property
    def records(self):
        return self.metrics.records

    def reject(self, kind, reason, sender=None):
        self.rejections.reject(kind, reason, sender)    # also called from the metrics thread

    def publish_mission(self, state, status):
        m = mission_state_msg(state, status, self.world.step_index, self.steps, self.ids, self.scenario.params.region,
                              uav_model(self.model), self.mission_id, self.p.mode, self.period)
        self.pub_mission.publish(signed_bytes_of(m, "mission", m.step, self.signer))

    # --- start-up: every agent on the graph ----------------------------------------
    def agents_ready(self):
        """Every agent on the graph, and every subscriber expected on every topic
        (``extra_subscribers``: e.g. 1 for a recorder, which must miss nothing)."""
        extra = self.p.extra_subscribers
        monitors = [self.pub_graph, self.pub_truth, self.pub_metrics, self.pub_clock] if extra else []
        if any(p.get_subscription_count() < extra for p in monitors):
            return False
        return all(self.pub_obs[i].get_subscription_count() >= 1 + extra
                   and self.pub_inbox_e[i].get_subscription_count() >= 1 + extra
                   and self.pub_inbox_p[i].get_subscription_count() >= 1 + extra
                   and all(self.count_publishers(f"/uav{i}/{t}") >= 1 for t in ("control", "outbox/estimate",
                                                                                   "outbox/plan"))
                   for i in self.ids)

    # --- the step loop --------------------------------------------------------------
    def tick(self):
        if self.finished:
            return
        now = time.monotonic()
        if not self.loop.started:
            action = self.loop.poll_start(now, self.agents_ready())
            if action == "start":
                self.t_first_step = now
                self.begin_step()
            elif action == "abort":
                self.get_logger().error(f"agents did not come up within start_timeout ({self.p.start_timeout} s)")
                self.finish("aborted")
            return
        end = self.loop.poll(now, period_elapsed=self.p.mode == "realtime")
        if end is not None:
            self.end_step(end)

    def begin_step(self):
        w, k = self.world, self.world.step_index
        stamp = sim_time(k, self.period)
        self.pub_clock.publish(Clock(clock=stamp))
        self.links = w.links()
        nb = {i: n - self.loop.lost for i, n in w.neighbours(self.links).items()}    # nobody waits for the silent
        self.pub_graph.publish(graph_msg(k, self.ids, self.links, stamp))
        if self.p.publish_truth:
            self.pub_truth.publish(truth_msg(k, self.scenario, w.states, stamp))
        self.controls, self.estimates = {}, {}
        self.loop.begin(k, time.monotonic())
        self.stats.step_began()
        footprints = {}
        for i in self.ids:
            obs = w.observe(i)
            footprints[i] = footprint_polygon(obs)
            self.pub_obs[i].publish(signed_bytes_of(observation_msg(obs, nb[i], footprints[i], w.noise_bound, stamp),
                                                    "observation", k, self.signer))
        self.publish_relayed(self.relay.due(k))       # what the faulty links delayed to this step
        if self.pub_markers.get_subscription_count() > 0:          # RViz, only while someone looks
            self.pub_markers.publish(world_markers(
                self.scenario.obstacles, [(t.target_id, t.x, t.y) for t in self.scenario.targets],
                dict(w.states), footprints, stamp))

    def end_step(self, end):
        """Advance, send the next observations, then measure the step just ended:
        the metrics are off the critical path, computed while the agents work."""
        k = end.step
        if end.timed_out and end.late:
            self.get_logger().warning(f"step {k}: UAV(s) {end.late} late (control, plan or estimate) after "
                                      f"{self.p.control_timeout} s; a missing control keeps the previous input")
        if end.newly_lost:
            self.get_logger().warning(f"UAV(s) {end.newly_lost} lost-link: flown on their last input and no longer "
                                      "waited for until they send again")
        self.stats.mark("all_in")
        self.metrics.hold(k, self.estimates, self.world.states)     # measured once step k + 1's are relayed
        self.world.advance(dict(self.controls))
        if self.world.step_index >= self.steps:
            self.finish("completed")
        else:
            self.begin_step()

    # --- incoming ----------------------------------------------------------------------
    def _verified(self, raw, cls, kind, i):
        """The message UAV i sent on its own topic, once size and signature check (by i's key)."""
        try:
            return verified(raw, cls, kind, self.verifier, lambda m: i, lambda m: m.step, self.bounds.max_message_bytes)
        except MessageError as exc:
            self.reject(kind, f"on UAV {i}'s topic: {exc}", i)
            return None

    def _accepted(self, kind, i, m, claimed, old_ok=False):
        """UAV i's signed message names i and the current step (or, ``old_ok``, an earlier one)."""
        k = self.world.step_index
        if claimed != i:
            self.reject(kind, f"on /uav{i}/ topics but names UAV {claimed}", i)
        elif self.finished or not self.loop.started or m.step > k or (m.step < k and not old_ok):
            self.reject(kind, f"UAV {i} {kind} for step {m.step}, world at step {k}", i)
        else:
            return True
        return False

    def on_control(self, i, raw):
        m = self._verified(raw, ControlCommand, "control", i)
        if m is None or not self._accepted("control", i, m, m.uav_id):
            return
        try:
            u = control_from_msg(m, self.limits)
        except MessageError as exc:
            return self.reject("control", f"UAV {i}: {exc}", i)
        self.controls[i] = u
        self.loop.arrive("control", i)
        if len(self.controls) == len(self.ids):
            self.stats.mark("controls")
        self.tick_lockstep()

    def tick_lockstep(self):
        if self.p.mode == "lockstep":
            self.tick()

    def forward(self, kind, i, raw, t_received):
        """Hand UAV i's message to its neighbours in range, through the (faulty) links."""
        self.publish_relayed(self.relay.send(self.world.step_index, kind, i, raw, self.links))
        if receivers(self.links, i):
            self.stats.relayed(kind, t_received)

    def publish_relayed(self, copies):
        for r, (kind, raw) in copies:
            (self.pub_inbox_e if kind == "estimate" else self.pub_inbox_p)[r].publish(raw)

    def on_estimate(self, i, raw):
        """Relay UAV i's signed estimate to its neighbours (eq. 6), late ones too (fusing an
        older estimate is sound); the receivers check the content themselves, the
        world decodes it for the metrics off the critical path."""
        t_received = time.monotonic()
        m = self._verified(raw, SharedEstimate, "estimate", i)
        if m is None or not self._accepted("estimate", i, m, m.sender_id, old_ok=True):
            return
        self.stats.estimate_bytes.append(len(raw))          # what the relay carried, not what it refused
        self.forward("estimate", i, raw, t_received)
        if m.step < self.world.step_index:
            return
        self.stats.mark(f"estimate_{i}")
        self.estimates[i] = raw           # decoded for the metrics once the next step is under way
        self.loop.arrive("estimate", i)
        if len(self.estimates) == len(self.ids):
            self.metrics.release()
        self.tick_lockstep()

    def on_plan(self, i, raw):
        """Relay UAV i's signed plan to its neighbours at this step, after checking its bounds."""
        t_received = time.monotonic()
        m = self._verified(raw, PlannedInputs, "plan", i)
        if m is None or not self._accepted("plan", i, m, m.uav_id):
            return
        try:
            plan_from_msg(m, self.limits)
        except MessageError as exc:
            return self.reject("plan", f"UAV {i}: {exc}", i)
        self.stats.mark(f"plan_{i}")
        self.stats.plan_bytes.append(len(raw))
        self.forward("plan", i, raw, t_received)
        self.loop.arrive("plan", i)
        self.tick_lockstep()

    # --- metrics and the end ----------------------------------------------------------
    def _publish_metrics(self, rec):
        self.pub_metrics.publish(metrics_msg(rec, sim_time(rec["step"], self.period)))

    def finish(self, status):
        """End the mission: every step's metrics, then summary.json with its status."""
        if self.finished:
            return
        self.finished = True
        records = self.metrics.close()                 # every step's metrics are in
        self.metrics_child.close()
        wall = time.monotonic() - (self.t_first_step or self.loop.t_created)
        summary = summarize(records, self.scenario, wall, self.period)
        summary.update({"mode": self.p.mode, "missed_controls": self.loop.missed_controls,
                        "missed_controls_by_uav": {str(i): n for i, n in sorted(self.loop.missed_by_uav.items())},
                        "control_timeouts": self.loop.timeouts, "lost_link": sorted(self.loop.lost),
                        "relay_faults": self.relay.counts, "mission_id": self.mission_id,
                        "unmeasured_estimates": self.metrics.unmeasured,
                        **self.stats.figures(len(records) * self.period, len(self.ids)),
                        "rejections": self.rejections.summary(), "usage": process_usage()})
        if self.metrics.errors:
            summary["metrics_errors"] = self.metrics.errors
            status = "aborted" if status == "completed" else status
        self.summary = self.writer.finish(outcome(summary, status))
        self.publish_mission(MissionState.FINISHED, status)
        self.exit_code = 1 if self.summary["failed"] else 0
        self.done = True
        self.get_logger().info(f"mission {status}: {json.dumps(self.summary)}")

    def before_exit(self, timeout=2.0):
        """Until every subscriber (a recorder, the agents) acknowledged the last messages."""
        for pub in self.publishers:
            pub.wait_for_all_acked(Duration(seconds=timeout))

    def interrupted(self):
        """A signal stopped the node: write what was measured, marked interrupted."""
        self.finish("interrupted")
        self.before_exit(timeout=0.5)


def main(args=None):
    return run(WorldNode, "uav_search_world", args=args)


if __name__ == "__main__":
    sys.exit(main())
