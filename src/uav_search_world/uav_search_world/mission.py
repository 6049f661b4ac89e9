"""The world's side of a mission, ROS-free: the World (dynamics, detections,
eq. 6) stepped by the StepLoop, fed by the UAVs' accepted inputs (inputs.py),
their estimates and plans relayed to the neighbours in range (Relay), each step
measured off the critical path (MetricsWorker) and the summary written at the
end (results.py).

The node is its adapter: it turns messages into calls (``admits``, then
``control``, ``estimate``, ``plan``; ``tick`` on its timer) and the calls to
its ``port`` into messages:
  port.agents_ready() -> bool            every agent on the graph
  port.missing_agents() -> [uav id]      those not on it (named when the start times out)
  port.step_began(StepStart)             /clock, the graph, the truth, the observations
  port.relay([(receiver, (kind, raw))])  copies for the UAVs' inboxes (kind: estimate, plan, record)
  port.notify([relay.Notice])            lockstep: what will not reach a UAV this step (the relay knows)
  port.publish_metrics(record)           a step's metrics (from the metrics thread)
  port.mission_ended(summary)            the last MissionState
  port.get_logger()                      .warning(line), .error(line)
"""
from dataclasses import dataclass
import time

from uav_search_agent.protocol.rejections import RejectionLog
from uav_search_agent.usage import process_usage

from .inputs import StepInputs
from .metrics_worker import MetricsWorker
from .mission_stats import MissionStats
from .relay import Relay, addressees
from .results import ResultsWriter, mission_summary
from .step_loop import StepLoop
from .world import footprint_polygon


def never_up(missing):
    """The abort reason's tail: which UAVs never published, and where to look."""
    if not missing:
        return "every agent publishes, but not every world topic has its subscriber yet"
    return (f"UAV(s) {', '.join(map(str, missing))} never published; see their agents' logs (an agent exits 2 "
            f"with one line when its set-up differs from the world's, e.g. estimator.byzantine_tolerance)")


@dataclass
class StepStart:
    """What the UAVs are told as step k begins: the links of G_k (eq. 6), each
    UAV's neighbours (the lost-link left out: nobody waits for the silent), its
    observation (eqs. 4-5) and footprint F_i, and the true states."""
    step: int
    links: list
    neighbours: dict
    observations: dict
    footprints: dict
    states: dict


class WorldMission:
    def __init__(self, setup, measurer, port, mission_id, clock=time.monotonic):
        """setup: a world_setup.WorldSetup; measurer: its call(job) is MetricsWorker's measure,
        closed at the end (in the node: the metrics child, child_process.Child)."""
        p, self.p, self.scenario, self.world = setup.p, setup.p, setup.scenario, setup.world
        self.relay = Relay(setup.link_faults, tells=p.mode == "lockstep")
        self.writer = ResultsWriter(p.output_dir, setup.scenario)
        self.port, self.mission_id, self.clock = port, mission_id, clock
        self.ids, self.period = self.world.uav_ids, self.world.dynamics.period
        self.steps = int(round(p.duration / self.period))
        self.measurer = measurer
        self.metrics = MetricsWorker(self.steps, self.writer, measurer.call, port.publish_metrics, self.reject_estimate,
                                     p.sets_steps, fleet=self.ids)
        self.loop = StepLoop(self.ids, p.mode, p.control_timeout, p.start_timeout, clock())
        self.inputs, self.stats = StepInputs(self.ids), MissionStats(clock)
        self.log = port.get_logger()
        self.rejections = RejectionLog(self.log.warning)
        self.links, self.finished, self.summary, self.t_first_step = [], False, None, None

    @property
    def records(self):
        return self.metrics.records

    @property
    def controls(self):
        return self.inputs.controls

    @property
    def estimates(self):
        return self.inputs.estimates

    def reject(self, kind, reason, sender=None):
        self.rejections.reject(kind, reason, sender)    # also called from the metrics thread

    def reject_estimate(self, uav, reason):
        self.reject("estimate", f"UAV {uav}: {reason}")

    # --- the step loop --------------------------------------------------------------
    def tick(self):
        if self.finished:
            return
        if self.writer.failure:
            self.log.error(f"mission aborted: {self.writer.failure}")
            return self.finish("aborted", self.writer.failure)
        now = self.clock()
        if not self.loop.started:
            action = self.loop.poll_start(now, self.port.agents_ready())
            if action == "start":
                self.t_first_step = now
                self.begin_step()
            elif action == "abort":
                reason = (f"agents did not come up within start_timeout ({self.p.start_timeout} s): "
                          f"{never_up(self.port.missing_agents())}")
                self.log.error(reason)
                self.finish("aborted", reason)
            return
        end = self.loop.poll(now, period_elapsed=self.p.mode == "realtime")
        if end is not None:
            self.end_step(end)

    def begin_step(self):
        w, k = self.world, self.world.step_index
        self.links = w.links()
        nb = {i: n - self.loop.lost for i, n in w.neighbours(self.links).items()}
        self.inputs.begin(k)
        self.loop.begin(k, self.clock())
        self.stats.step_began()
        obs = {i: w.observe(i) for i in self.ids}
        self.port.step_began(StepStart(k, self.links, nb, obs, {i: footprint_polygon(o) for i, o in obs.items()},
                                       dict(w.states)))
        self.port.relay(self.relay.due(k))       # what the faulty links delayed to this step

    def end_step(self, end):
        """Advance and begin the next step, then measure the step just ended:
        the metrics are off the critical path, computed while the agents work.
        With ``stop_when_certified`` each step is measured before the next begins,
        so the mission ends at its first certified step, as the in-process runner's:
        the first step at which every UAV not lost-link was measured and certified."""
        if end.timed_out and end.late:
            self.log.warning(f"step {end.step}: UAV(s) {end.late} late (control, plan or estimate) after "
                              f"{self.p.control_timeout} s; a missing control keeps the previous input")
        if end.newly_lost:
            self.log.warning(f"UAV(s) {end.newly_lost} lost-link: flown on their last input and no longer "
                              "waited for until they send again")
        self.stats.mark("all_in")
        self.metrics.fleet = set(self.loop.ids) - self.loop.lost      # the certificate is the flying fleet's
        self.metrics.hold(end.step, self.inputs.estimates, self.world.states)   # measured once k + 1's are in
        if self.p.stop_when_certified:
            self.metrics.settle(self.p.metrics_wait)
        self.world.advance(dict(self.inputs.controls))
        if self.world.step_index >= self.steps:
            self.finish("completed", f"duration reached ({self.steps} steps)")
        elif self.p.stop_when_certified and self.metrics.certified_step is not None:
            self.finish("completed", f"certified at {self.metrics.certified_step * self.period:g} s "
                                     "(stop_when_certified)")
        else:
            self.begin_step()

    # --- the UAVs' inputs -------------------------------------------------------------
    def admits(self, kind, uav, step, claimed):
        """Whether UAV ``uav``'s ``kind`` for ``step`` naming ``claimed`` is for now; else rejected."""
        reason = self.inputs.refusal(kind, uav, step, claimed)
        if reason is not None:
            self.reject(kind, reason, uav)
        return reason is None

    def control(self, uav, u):
        if self.inputs.control(uav, u):
            self.stats.mark("controls")
        self._arrived("control", uav)

    def estimate(self, uav, step, raw, t_received):
        """Relay UAV ``uav``'s signed estimate to its neighbours, late ones too; the
        receivers check its content, the metrics decode it off the critical path."""
        self.stats.estimate_bytes.append(len(raw))          # what the relay carried, not what it refused
        self._forward("estimate", uav, raw, t_received, step)
        if self.inputs.is_late(step):
            return
        self.stats.mark(f"estimate_{uav}")
        if self.inputs.estimate(uav, raw):
            self.metrics.release()
        self._arrived("estimate", uav)

    def plan(self, uav, raw, t_received):
        """Relay UAV ``uav``'s signed plan (its bounds checked) to its neighbours."""
        self.stats.mark(f"plan_{uav}")
        self.stats.plan_bytes.append(len(raw))
        self._forward("plan", uav, raw, t_received)
        self._arrived("plan", uav)

    def record(self, uav, raw, t_received):
        """Relay UAV ``uav``'s signed record (its own clears: estimator.byzantine_tolerance >= 1) unchanged
        to its connected component; no step waits for a record and the metrics never read one."""
        self.stats.record_bytes.append(len(raw))
        self._forward("record", uav, raw, t_received)

    def _forward(self, kind, uav, raw, t_received, step=None):
        """``step``: the message's own (None: the current step's; a late one's copies are told of never)."""
        self.port.relay(self.relay.send(self.world.step_index, kind, uav, raw, self.links, of_step=step))
        if notices := self.relay.notices():
            self.port.notify(notices)
        if addressees(kind, self.links, uav):
            self.stats.relayed(kind, t_received)

    def _arrived(self, kind, uav):
        if self.loop.arrive(kind, uav):
            self.log.warning(f"UAV {uav} back from lost-link (its {kind} for step {self.loop.step} arrived): "
                             "awaited again")
        if self.p.mode == "lockstep":
            self.tick()

    # --- the end ----------------------------------------------------------------------
    def finish(self, status, reason="", metrics_wait=None):
        """End the mission: every step's metrics (waiting ``metrics_wait`` s at most,
        the parameter's by default), then summary.json with its status and reason."""
        if self.finished:
            return
        self.finished = True
        self.inputs.close(self.world.step_index)
        records = self.metrics.close(self.p.metrics_wait if metrics_wait is None else metrics_wait)
        self.measurer.close()
        wall = self.clock() - (self.t_first_step or self.loop.t_created)
        summary = mission_summary(status, records, self.scenario, self.period, wall, self.loop, self.metrics.errors,
                                  unmeasured=self.metrics.unmeasured_steps(), flown=len(self.metrics.flown),
                                  reason=reason, relay_faults=self.relay.counts, mission_id=self.mission_id,
                                  unmeasured_estimates=self.metrics.unmeasured,
                                  **self.stats.figures(len(records) * self.period, len(self.ids)),
                                  rejections=self.rejections.summary(), usage=process_usage())
        self.summary = self.writer.finish(summary)
        self.port.mission_ended(self.summary)
