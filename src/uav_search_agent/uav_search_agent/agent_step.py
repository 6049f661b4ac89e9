"""One UAV's step protocol, ROS-free: when it fuses and when it plans (the agent's
counterpart of the world's StepLoop). The node, the in-process runner and the
tests all drive it.

Per step k (Sec. V): observe -> share the estimate -> fuse the estimates of the
neighbours named in the observation -> wait for the plans of the lower-id
neighbours (eq. 24) -> plan. The task claims in every plan (of any neighbour,
any step) are handed to the agent as they arrive (planning/tasks.py). The caller reports arrivals (``observe``,
``receive_estimate``, ``receive_plan``) and then ``poll``s: the step fuses and
plans as far as its arrivals allow, and without what is missing once the
deadline has passed (``wait_timeout`` after the observation; in realtime mode at
most 0.6 T) or the caller ``expire``s the wait.

- Early: an estimate or plan of a step whose observation has not come yet is
  kept for that step.
- Late: an estimate of an earlier step, or of this step once fused, is fused
  when it arrives: a valid over-approximation, so intersecting with it keeps the
  guarantee (docs/model.md). A late plan is of no use and dropped.
- The estimates held when the step fuses are fused in (step, sender) order:
  every copy that came, each sender's in the order they came; an early one is
  fused then (it is valid) and again at its own step.

With f = estimator.byzantine_tolerance >= 1 the UAV also shares its own-only
record right after its estimate (``share_record(step, delta)``), and the records
of other authors (``receive_record``, relayed to the whole connected component)
are fused when the step fuses, in (step, author) order, late ones when they
arrive. The step never waits for a record, so the timing is the same.

Outputs go to the caller's callbacks: ``share(step, delta)`` the EstimateDelta
to broadcast, ``planned(step, state, inputs)`` the plan, whose first input is the
control (the claims sent with it: ``agent.claims()``). ``clock()`` (seconds)
times the deadline and the step phases; without one there is no deadline, and
the caller ends each wait with ``expire``.
"""
import time

from uav_search_agent.percentiles import figures_ms
from uav_search_agent.usage import process_usage

PHASES = ("estimate_out", "fused", "planned")     # ms after the observation arrived


class AgentStep:
    def __init__(self, agent, fleet, share, planned, wait_timeout=1.0, clock=None, warn=None, share_record=None):
        """``agent``: the Agent it drives; ``fleet``: every UAV id; ``share``, ``planned``,
        ``share_record``: the output callbacks; ``warn(line)``: where a wait that timed out is told."""
        self.agent, self.uav_id, self.fleet = agent, agent.uav_id, frozenset(fleet)
        self.share, self.planned_out, self.share_record = share, planned, share_record
        self.wait_timeout, self.clock = wait_timeout, clock
        self.warn = warn or (lambda line: None)
        self.evidence = agent.evidence           # evidence.py: lies named, counted per UAV
        self.evidence.tell = self.warn
        self.period = None                # realtime mode: the period T, which bounds the wait
        self.step, self.neighbours = None, ()
        self.fused = self.planned = False
        self.estimates, self.plans = {}, {}    # (step, sender) -> (estimate, ...) / the sender's plan
        self.records = {}                 # (step, author) -> (record delta, ...) held until the step fuses
        self.records_fused = 0
        self.deadline = self.t_observed = None
        self.late_fused = 0
        self.waits_timed_out = 0          # steps planned after the wait without every neighbour's input
        self.phases = {name: [] for name in PHASES}
        self.busy = {"estimator": 0.0, "planner": 0.0}   # seconds of work in the current step (perf_counter)

    # --- checks of what arrives ------------------------------------------------------
    def observation_problem(self, uav_id, step):
        """Why an observation is refused (another UAV's, or not a new step), or None."""
        if uav_id != self.uav_id:
            return f"observation for UAV {uav_id}, this is UAV {self.uav_id}"
        if self.step is not None and step <= self.step:
            return f"observation for step {step}, already at step {self.step}"
        return None

    def sender_problem(self, kind, sender, step, held_step=None):
        """Why a neighbour's ``kind`` is refused (own id, not in the fleet, a future
        step), or None. ``held_step``: the step of an observation held, not yet taken."""
        if sender == self.uav_id:
            return f"{kind} from this UAV's own id {sender}"
        if sender not in self.fleet:
            return f"{kind} from UAV {sender}, not in the fleet"
        current = max((s for s in (self.step, held_step) if s is not None), default=None)
        if current is not None and step > current + 1:      # None: the current step is not known yet
            return f"{kind} for step {step}, a future step (current step is {current})"
        return None

    # --- arrivals --------------------------------------------------------------------
    def observe(self, step, state, detections, neighbours):
        """Step ``step`` begins: own measurement, then the estimate is shared."""
        self.estimates = {key: e for key, e in self.estimates.items() if key[0] == step}
        self.plans = {key: p for key, p in self.plans.items() if key[0] == step and key[1] in neighbours}
        self.step, self.neighbours = step, tuple(neighbours)
        self.fused = self.planned = False
        self.busy = dict.fromkeys(self.busy, 0.0)
        self.t_observed = self.clock() if self.clock else None
        self._work("estimator", self.agent.observe, state, detections)
        self.agent.in_range(step, self.neighbours)
        self.share(step, self._work("estimator", self.agent.share, step, self.neighbours))
        self._mark("estimate_out")
        if self.share_record is not None:
            record = self._work("estimator", self.agent.share_record, step, self.neighbours)
            if record is not None:
                self.share_record(step, record)
        self._work("planner", self.agent.prepare)       # what waits for no neighbour
        self.deadline = None if self.clock is None else self.clock() + self.timeout()

    def receive_estimate(self, sender, step, delta):
        """A neighbour's EstimateDelta for ``step``: fused now if late, else held."""
        estimate = self._work("estimator", self.agent.receive, sender, delta)
        if self.step is not None and (step < self.step or (step == self.step and self.fused)):
            self._work("estimator", self.agent.fuse, estimate)   # late, or not waited for: still sound
            self.late_fused += 1
        else:
            self.estimates[(step, sender)] = self.estimates.get((step, sender), ()) + (estimate,)

    def receive_record(self, author, step, delta):
        """Author ``author``'s record delta for ``step``: fused now if late, else held."""
        if self.step is not None and (step < self.step or (step == self.step and self.fused)):
            self._fuse_record(author, delta)
        else:
            self.records[(step, author)] = self.records.get((step, author), ()) + (delta,)

    def _fuse_record(self, author, delta):
        self._work("estimator", self.agent.receive_record, author, delta)
        self.records_fused += 1

    def receive_plan(self, sender, step, plan):
        """A neighbour's plan (start_state, inputs, claims) for ``step``: its claims
        are heard whatever its step and sender; (start_state, inputs) is kept for
        the step's plan if it is a lower id's and not late."""
        start, inputs, claims = plan
        self.evidence.plan(sender, step, start, inputs)
        self.agent.hear(sender, step, claims)
        if sender > self.uav_id or (self.step is not None and step < self.step):
            return          # a broadcast this UAV never uses (Sec. V: only lower ids plan first), or too late
        self.plans[(step, sender)] = (start, inputs)

    # --- progress ----------------------------------------------------------------------
    def timeout(self):
        """How long a step waits for its neighbours: wait_timeout, and in realtime
        mode at most 0.6 T, so that a control leaves every period."""
        return self.wait_timeout if self.period is None else min(self.wait_timeout, 0.6 * self.period)

    def poll(self):
        """Fuse and plan as far as the arrivals allow (past the deadline, without
        what is missing); True if the step was planned now."""
        return self._progress(self.deadline is not None and self.clock() > self.deadline)

    def expire(self):
        """End the wait now: fuse and plan without what is missing; True if planned now."""
        return self._progress(True)

    def _progress(self, timed_out):
        if self.step is None or self.planned:
            return False
        k, gave_up = self.step, False
        if not self.fused:
            missing = self._missing("estimate", self.estimates, self.neighbours, timed_out)
            if missing and not timed_out:
                return False
            for _, copies in sorted(self.estimates.items()):
                for estimate in copies:
                    self._work("estimator", self.agent.fuse, estimate)
            self._fuse_records(k)
            self._work("estimator", self.evidence.records, k, self.agent)
            self.fused, gave_up = True, bool(missing)
            self._mark("fused")
        lower = [n for n in self.neighbours if n < self.uav_id]
        missing = self._missing("plan", self.plans, lower, timed_out)
        if missing and not timed_out:
            return False
        if gave_up or missing:
            self.waits_timed_out += 1
        inputs = self._work("planner", self.agent.plan, [self.plans[(k, n)] for n in lower if (k, n) in self.plans])
        self.planned_out(k, self.agent.state, inputs)
        self.planned = True
        self._mark("planned")
        self.estimates = {key: v for key, v in self.estimates.items() if key[0] > k}
        self.plans = {key: v for key, v in self.plans.items() if key[0] > k}
        return True

    def _fuse_records(self, k):
        """The records held of steps up to k, in (step, author) order; later ones stay held."""
        for key in sorted(key for key in self.records if key[0] <= k):
            for delta in self.records.pop(key):
                self._fuse_record(key[1], delta)

    def _missing(self, kind, held, senders, timed_out):
        """The senders whose ``kind`` for this step is not held; warned of once the wait is over."""
        missing = [n for n in senders if (self.step, n) not in held]
        if missing and timed_out:
            self.warn(f"step {self.step}: no {kind} from UAV(s) {missing} within {self.timeout():g} s")
        return missing

    # --- bookkeeping -------------------------------------------------------------------
    def _work(self, kind, work, *args):
        t0 = time.perf_counter()
        out = work(*args)
        self.busy[kind] += time.perf_counter() - t0
        return out

    def _mark(self, phase):
        if self.clock is not None:
            self.phases[phase].append(1e3 * (self.clock() - self.t_observed))

    def stats(self, rejections):
        """What the agent records at exit; ``rejections``: RejectionLog.summary()."""
        return {"uav": self.uav_id, "last_step": self.step, "late_fused": self.late_fused,
                "records_fused": self.records_fused,
                "waits_timed_out": self.waits_timed_out, "estimate_gaps": self.agent.stream.gaps,
                "step_phases_ms": {name: figures_ms(v) for name, v in self.phases.items()},
                "rejections": rejections, "accused": self.evidence.summary(), "usage": process_usage()}

    def save_stats(self, file, rejections):
        """``stats`` as JSON into ``file`` (durable_files.ReservedFile: its space taken at
        the start, replaced at once: a reader never sees half a file)."""
        file.write_json(self.stats(rejections))
