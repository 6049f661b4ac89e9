"""ROS 2 node of the world: ground truth, dynamics, detections, relay, clock.

Topics (absolute):
  pub /uav<i>/observation       uav_search_msgs/Observation    to UAV i only
  sub /uav<i>/control           uav_search_msgs/ControlCommand
  sub /uav<i>/outbox/estimate   uav_search_msgs/SharedEstimate relayed to in-range UAVs'
  sub /uav<i>/outbox/plan       uav_search_msgs/PlannedInputs   /uav<j>/inbox/... (eq. 6)
  pub /world/communication_graph, /world/ground_truth, /world/metrics, /clock
  pub /world/markers            visualization_msgs/MarkerArray obstacles, targets, UAVs, footprints (RViz)

Modes: ``lockstep`` advances step k when every UAV has sent its estimate, plan
and control for k (or after ``control_timeout`` s, warning with the late UAVs'
ids): deterministic. ``realtime`` advances every period T of wall time; a
missing control is replaced by the previous input and counted. In both modes
step 0 waits for every UAV (start-up: their publishers are still matching).

The metrics of step k (decoding every estimate, the invariant on ground truth)
are computed on a worker thread while step k + 1 runs, once the estimates of
step k + 1 are relayed.
"""
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
import json
import math
import os
import sys
import threading
import time

import rclpy
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock

from uav_search_agent.agent import AgentParams
from uav_search_agent.markers import world_markers
from uav_search_agent.msg_conversions import (MessageError, SetDecoder, estimate_from_msg, metrics_msg,
                                              observation_msg, plan_from_msg, state_msg)
from uav_search_agent.params_io import build, flatten
from uav_search_agent.ros_main import run
from uav_search_agent.seeker import ConeGeometry
from uav_search_agent.tiles import Tiling
from uav_search_msgs.msg import (CommunicationGraph, ControlCommand, GroundTruth, MissionMetrics, Observation,
                                 Obstacle, PlannedInputs, SharedEstimate, TargetTruth)
from visualization_msgs.msg import MarkerArray

from .scenario import Scenario, ScenarioParams, generate
from .truth import step_metrics, summarize
from .world import World, WorldParams, footprint_polygon

QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
MODES = ("lockstep", "realtime")


class WorldNode(Node):
    def __init__(self, **kwargs):
        super().__init__("world", **kwargs)
        p = {n: self.declare_parameter(n, d).value for n, d in (
            ("seed", 1), ("scenario_file", ""), ("duration", 600.0), ("mode", "lockstep"),
            ("control_timeout", 5.0), ("start_timeout", 60.0), ("output_dir", ""), ("publish_truth", True),
            ("extra_subscribers", 0))}
        scen_vals = {n: self.declare_parameter("scenario." + n, d).value
                     for n, d in flatten(ScenarioParams()).items()}
        world_vals = {n: self.declare_parameter("world." + n, d).value for n, d in flatten(WorldParams()).items()}
        agent_vals = {n: self.declare_parameter(n, d).value for n, d in flatten(AgentParams()).items()
                      if n.split(".")[0] in ("seeker", "dynamics", "estimator")}
        if not isinstance(p["extra_subscribers"], int) or p["extra_subscribers"] < 0:
            raise ValueError(f"extra_subscribers must be an integer >= 0, got {p['extra_subscribers']!r}")
        if p["mode"] not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {p['mode']!r}")
        for name in ("duration", "control_timeout", "start_timeout"):
            if not (isinstance(p[name], float) and p[name] > 0):
                raise ValueError(f"{name} must be a number > 0, got {p[name]!r}")
        scen_params = build(ScenarioParams(), scen_vals, "")
        self.wparams = build(WorldParams(), world_vals, "")
        agent = build(AgentParams(), agent_vals)
        self.scenario = Scenario.load(p["scenario_file"]) if p["scenario_file"] else generate(
            int(p["seed"]), scen_params, agent.seeker)
        self.agent_params = replace(agent, estimator=replace(
            agent.estimator, region=tuple(self.scenario.params.region), noise_bound=tuple(self.wparams.noise_bound)))
        self.world = World(self.scenario, self.wparams, agent.seeker, agent.dynamics)
        self.mode, self.p = p["mode"], p
        self.period = agent.dynamics.period
        self.steps = int(round(p["duration"] / self.period))
        self.ids = self.world.uav_ids
        self.tiling = Tiling(self.agent_params.estimator.region, self.agent_params.estimator.tile_size)
        self.decoder = SetDecoder(self.agent_params.estimator.region, self.tiling)
        self.cone_count = len(ConeGeometry().cones)
        self.records, self.rejections, self.missed_controls = [], {}, 0
        self.step_phases = []
        self.estimate_bytes = []
        self.relay_latency = {}
        self.metrics_worker = ThreadPoolExecutor(max_workers=1)   # FIFO: records stay in step order
        self.lock = threading.Lock()
        self.controls, self.estimates, self.plans, self.links = {}, {}, {}, []
        self.union_caches = {i: {} for i in self.ids}
        self.pending_metrics = None
        self.started = self.finished = self.failed = False
        self.t_first_step = None
        self.t_start = time.monotonic()
        self._make_topics()
        self.timer = self.create_timer(self.period if self.mode == "realtime" else 0.02, self.tick)
        self.get_logger().info(f"world: seed {self.scenario.seed}, UAVs {self.ids}, {len(self.scenario.targets)} "
                               f"targets, {self.steps} steps, {self.mode}")

    def _make_topics(self):
        self.pub_obs, self.pub_inbox_e, self.pub_inbox_p = {}, {}, {}
        for i in self.ids:
            self.pub_obs[i] = self.create_publisher(Observation, f"/uav{i}/observation", QOS)
            self.pub_inbox_e[i] = self.create_publisher(SharedEstimate, f"/uav{i}/inbox/estimate", QOS)
            self.pub_inbox_p[i] = self.create_publisher(PlannedInputs, f"/uav{i}/inbox/plan", QOS)
            self.create_subscription(ControlCommand, f"/uav{i}/control", lambda m, i=i: self.on_control(i, m), QOS)
            # the relay takes and forwards the serialized bytes: no conversion per receiver
            self.create_subscription(SharedEstimate, f"/uav{i}/outbox/estimate",
                                     lambda raw, info, i=i: self.on_estimate(i, raw, info), QOS, raw=True)
            self.create_subscription(PlannedInputs, f"/uav{i}/outbox/plan",
                                     lambda raw, info, i=i: self.on_plan(i, raw, info), QOS, raw=True)
        self.pub_graph = self.create_publisher(CommunicationGraph, "/world/communication_graph", QOS)
        self.pub_truth = self.create_publisher(GroundTruth, "/world/ground_truth", QOS)
        self.pub_metrics = self.create_publisher(MissionMetrics, "/world/metrics", QOS)
        self.pub_clock = self.create_publisher(Clock, "/clock", QOS)
        self.pub_markers = self.create_publisher(MarkerArray, "/world/markers", QOS)

    def reject(self, kind, reason):
        with self.lock:                  # also called from the metrics thread
            self.rejections[kind] = self.rejections.get(kind, 0) + 1
        self.get_logger().warning(f"rejected {kind}: {reason}")

    # --- start-up: every agent on the graph ----------------------------------------
    def agents_ready(self):
        """Every agent on the graph, and every subscriber expected on every topic
        (``extra_subscribers``: e.g. 1 for a recorder, which must miss nothing)."""
        extra = self.p["extra_subscribers"]
        monitors = [self.pub_graph, self.pub_truth, self.pub_metrics, self.pub_clock] if extra else []
        if any(p.get_subscription_count() < extra for p in monitors):
            return False
        for i in self.ids:
            if (self.pub_obs[i].get_subscription_count() < 1 + extra
                    or self.pub_inbox_e[i].get_subscription_count() < 1 + extra
                    or self.pub_inbox_p[i].get_subscription_count() < 1 + extra
                    or self.count_publishers(f"/uav{i}/control") < 1
                    or self.count_publishers(f"/uav{i}/outbox/estimate") < 1
                    or self.count_publishers(f"/uav{i}/outbox/plan") < 1):
                return False
        return True

    # --- the step loop --------------------------------------------------------------
    def tick(self):
        if self.finished:
            return
        if not self.started:
            if self.agents_ready():
                self.started = True
                self.t_first_step = time.monotonic()
                self.begin_step()
            elif time.monotonic() - self.t_start > self.p["start_timeout"]:
                self.get_logger().error("agents did not come up within start_timeout")
                self.finish(failed=True)
            return
        k = self.world.step_index
        late = [i for i in self.ids if i not in self.controls or i not in self.plans or i not in self.estimates]
        if self.mode == "realtime" and (k > 0 or not late):    # step 0 is the start-up handshake
            self.missed_controls += len([i for i in self.ids if i not in self.controls])
            self.end_step()
        elif not late:
            self.end_step()
        elif time.monotonic() > self.deadline:
            self.get_logger().warning(f"step {k}: UAV(s) {late} late (control, plan or estimate) after "
                                      f"{self.p['control_timeout']} s; a missing control keeps the previous input")
            self.end_step()

    def begin_step(self):
        w, k = self.world, self.world.step_index
        stamp = self.sim_time(k)
        self.pub_clock.publish(Clock(clock=stamp))
        self.links = w.links()
        nb = w.neighbours(self.links)
        self.publish_graph(k, stamp)
        if self.p["publish_truth"]:
            self.publish_truth(k, stamp)
        self.controls, self.estimates, self.plans = {}, {}, {}
        self.t_step = time.monotonic()
        self.phase = {}
        self.deadline = time.monotonic() + self.p["control_timeout"]
        footprints = {}
        for i in self.ids:
            obs = w.observe(i)
            footprints[i] = footprint_polygon(obs)
            self.pub_obs[i].publish(observation_msg(obs, nb[i], footprints[i], self.wparams.noise_bound, stamp))
        if self.pub_markers.get_subscription_count() > 0:          # RViz, only while someone looks
            self.pub_markers.publish(world_markers(
                self.scenario.obstacles, [(t.target_id, t.x, t.y) for t in self.scenario.targets],
                dict(w.states), footprints, stamp))

    def mark(self, name):
        """Wall time since the step's observations left, for the step-timing figures."""
        self.phase.setdefault(name, time.monotonic() - self.t_step)

    def end_step(self):
        """Advance, send the next observations, then measure the step just ended:
        the metrics are off the critical path, computed while the agents work."""
        k = self.world.step_index
        self.mark("all_in")
        self.step_phases.append(self.phase)
        self.submit_metrics()                  # the step before, if not yet
        self.pending_metrics = (k, self.estimates, dict(self.world.states))
        self.world.advance({i: u for i, u in self.controls.items()})
        last = self.world.step_index >= self.steps
        if not last:
            self.begin_step()
        if last:
            self.finish()

    def submit_metrics(self):
        """Hand the last step's metrics to the worker thread. Called once this
        step's estimates are relayed, so that it does not compete with the relay."""
        if self.pending_metrics is not None:
            self.metrics_worker.submit(self.publish_metrics, *self.pending_metrics)
            self.pending_metrics = None

    def sim_time(self, k):
        t = k * self.period
        return rclpy.time.Time(seconds=int(t), nanoseconds=int(round((t - int(t)) * 1e9))).to_msg()

    # --- incoming ----------------------------------------------------------------------
    def on_control(self, i, m):
        k = self.world.step_index
        if self.finished:
            return
        if m.uav_id != i:
            return self.reject("control", f"on /uav{i}/control but uav_id is {m.uav_id}")
        if not self.started or m.step != k:
            return self.reject("control", f"UAV {i} control for step {m.step}, world at step {k}")
        if not math.isfinite(m.input):
            return self.reject("control", f"UAV {i} non-finite input")
        self.controls[i] = float(m.input)
        if len(self.controls) == len(self.ids):
            self.mark("controls")
        if self.mode == "lockstep":
            self.tick()

    def _deserialize(self, raw, cls, kind, i):
        try:
            return deserialize_message(raw, cls)
        except Exception as exc:  # a payload that is not a valid CDR message of this type
            self.reject(kind, f"UAV {i}: undeserializable message: {exc}")
            return None

    def _receivers(self, i, kind, step):
        """In-range UAVs of sender i at the current step, or None (rejected) for another step."""
        k = self.world.step_index
        if not self.started or step != k:
            self.reject(kind, f"UAV {i} {kind} for step {step}, world at step {k}")
            return None
        return [b if a == i else a for a, b, _ in self.links if i in (a, b)]

    def relayed(self, kind, info):
        """Relay latency: from the sender's publish (DDS source timestamp) to the
        copies handed to DDS for every receiver, and the first hop alone, in ms."""
        now = time.time_ns()
        self.relay_latency.setdefault(kind, []).append(
            ((now - info["source_timestamp"]) / 1e6, (info["received_timestamp"] - info["source_timestamp"]) / 1e6))

    def on_estimate(self, i, raw, info=None):
        """Relay UAV i's estimate (serialized) to its neighbours at this step (eq. 6).
        The relay checks who sent it and when; the receivers check the content
        themselves, and the world decodes it for the metrics off the critical path."""
        m = self._deserialize(raw, SharedEstimate, "estimate", i)
        if m is None:
            return
        self.estimate_bytes.append(len(raw))
        if m.sender_id != i:
            return self.reject("estimate", f"on /uav{i}/outbox/estimate but sender_id is {m.sender_id}")
        receivers = self._receivers(i, "estimate", m.step)
        if receivers is None:
            return
        for r in receivers:
            self.pub_inbox_e[r].publish(raw)
        if receivers and info:
            self.relayed("estimate", info)
        self.mark(f"estimate_{i}")
        self.estimates[i] = m             # decoded for the metrics once the next step is under way
        if len(self.estimates) == len(self.ids):
            self.submit_metrics()
        if self.mode == "lockstep":
            self.tick()

    def on_plan(self, i, raw, info=None):
        """Relay UAV i's plan (serialized) to its neighbours at this step, after checking it."""
        m = self._deserialize(raw, PlannedInputs, "plan", i)
        if m is None:
            return
        if m.uav_id != i:
            return self.reject("plan", f"on /uav{i}/outbox/plan but uav_id is {m.uav_id}")
        receivers = self._receivers(i, "plan", m.step)
        if receivers is None:
            return
        self.mark(f"plan_{i}")
        try:
            self.plans[i] = plan_from_msg(m)
        except MessageError as exc:
            return self.reject("plan", f"UAV {i}: {exc}")
        for r in receivers:
            self.pub_inbox_p[r].publish(raw)
        if receivers and info:
            self.relayed("plan", info)
        if self.mode == "lockstep":
            self.tick()

    # --- monitors ------------------------------------------------------------------------
    def publish_graph(self, k, stamp):
        g = CommunicationGraph(step=k, uav_ids=list(self.ids), edge_a=[a for a, _, _ in self.links],
                               edge_b=[b for _, b, _ in self.links], distance=[d for _, _, d in self.links])
        g.header.stamp, g.header.frame_id = stamp, "map"
        self.pub_graph.publish(g)

    def publish_truth(self, k, stamp):
        m = GroundTruth(step=k, region=[float(v) for v in self.scenario.params.region])
        m.header.stamp, m.header.frame_id = stamp, "map"
        for row in self.scenario.obstacles:
            m.obstacles.append(Obstacle(footprint=[float(v) for v in row[:4]], height=float(row[4])))
        for t in self.scenario.targets:
            tt = TargetTruth(target_id=t.target_id, detectable_cones=[bool(b) for b in t.detectable_cones])
            tt.position.x, tt.position.y = t.x, t.y
            m.targets.append(tt)
        m.uavs = [state_msg(i, k, self.world.states[i], stamp) for i in self.ids]
        self.pub_truth.publish(m)

    def publish_metrics(self, k, messages, states):
        """Fig. 5 metrics from the estimates relayed at step k (pre-fusion, as the runner).
        Runs on the metrics worker thread, one step after another."""
        decoded = {}
        for i, m in sorted(messages.items()):
            try:
                decoded[i] = estimate_from_msg(m, self.tiling, self.cone_count, self.decoder)
            except MessageError as exc:
                self.reject("estimate", f"UAV {i}: {exc}")
        ids = sorted(decoded)
        if not ids:
            return
        rec = step_metrics(k, self.period, [decoded[i] for i in ids], ids, self.scenario.targets,
                           True, [self.union_caches[i] for i in ids], states)
        self.records.append(rec)
        self.pub_metrics.publish(metrics_msg(rec, self.sim_time(k)))

    def bytes_figures(self):
        """Sizes of the serialized estimates the relay received."""
        if not self.estimate_bytes:
            return {}
        b = sorted(self.estimate_bytes)
        sim = max(1e-9, len(self.records) * self.period)
        return {"median": b[len(b) // 2], "max": b[-1],
                "per_uav_per_second": round(sum(b) / len(self.ids) / sim, 1)}

    def latency_figures(self):
        """Median and p99 of the relay latency and of its first hop, per kind, ms."""
        out = {}
        for kind, samples in sorted(self.relay_latency.items()):
            total, hop = (sorted(v) for v in zip(*samples))
            out[kind] = {"median": round(total[len(total) // 2], 3), "p99": round(total[int(0.99 * (len(total) - 1))], 3),
                         "first_hop_median": round(hop[len(hop) // 2], 3)}
        return out

    def phase_medians(self):
        """Median over steps of when each event happened after the observations left, ms."""
        names = sorted({n for p in self.step_phases for n in p})
        return {n: round(1e3 * sorted(p[n] for p in self.step_phases if n in p)[
            len([p for p in self.step_phases if n in p]) // 2], 2) for n in names}

    def finish(self, failed=False):
        self.submit_metrics()
        self.metrics_worker.shutdown(wait=True)       # every step's metrics are in
        self.finished, self.failed = True, failed
        wall = time.monotonic() - (self.t_first_step or self.t_start)
        summary = summarize(self.records, self.scenario, wall, self.period)
        summary.update({"mode": self.mode, "missed_controls": self.missed_controls,
                        "step_timing_ms_median": self.phase_medians(),
                        "estimate_bytes": self.bytes_figures(),
                        "relay_latency_ms": self.latency_figures(),
                        "rejections": dict(self.rejections), "failed": failed})
        out = self.p["output_dir"]
        if out:
            os.makedirs(out, exist_ok=True)
            self.scenario.save(os.path.join(out, "scenario.yaml"))
            with open(os.path.join(out, "metrics.jsonl"), "w") as f:
                for r in self.records:
                    f.write(json.dumps(r) + "\n")
            with open(os.path.join(out, "summary.json"), "w") as f:
                json.dump(summary, f, indent=2)
        self.summary = summary
        self.get_logger().info(f"mission finished: {json.dumps(summary)}")


def spin_until_finished(node, executor):
    """Spin until the mission ends, and until every subscriber (a recorder) has
    acknowledged the last messages; exit code 1 if the mission failed."""
    while rclpy.ok() and not node.finished:
        executor.spin_once(timeout_sec=0.1)
    for pub in node.publishers:
        pub.wait_for_all_acked(Duration(seconds=2.0))
    return 1 if node.failed else 0


def main(args=None):
    return run(WorldNode, "uav_search_world", spin=spin_until_finished, args=args)


if __name__ == "__main__":
    sys.exit(main())
